"""Report Fig. 1: |P(jw)/E(jw)| of the model against the simulated gripper, 0.1-10 Hz.

Theory (eq. 2.16 with L_a = 0): |P/E| = c1 / (w sqrt(w^2 + c2^2)). Simulation: a sine voltage
of zero mean (a cosine, so the opening swings about mid-stroke) drives the default plant
(friction, backlash) and, as a check, the ideal plant; after the transient the true opening
is fitted by least squares with a sine and cosine at the drive frequency plus an offset and a
drift, and the amplitude ratio is the simulated magnitude. Prints the table and writes a PNG.

    (after make setup) .venv/bin/python \
        bench/figure_bode.py --out out/figures/bode.png
"""
from __future__ import annotations

import argparse
import math
import pathlib

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gripper_description.description import GripperDescription  # noqa: E402
from gripper_sim.scenario import load_scenario  # noqa: E402
from gripper_sim.simulator import Simulator  # noqa: E402


def theory_m_per_v(description: GripperDescription, frequency_hz):
    """|P(jw)/E(jw)| = c1 / (w sqrt(w^2 + c2^2)) (eq. 2.16, L_a = 0)."""
    w = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    return description.c1_m_per_v_s2 / (w * np.sqrt(w ** 2 + description.c2_per_s ** 2))


def simulated_m_per_v(description: GripperDescription, frequency_hz: float, amplitude_v: float,
                      ideal: bool) -> float:
    """Amplitude of the opening at the drive frequency per volt, by a least-squares sine fit."""
    sim = Simulator(description, load_scenario('none'), ideal=ideal)
    stroke = description.stroke
    sim.reset(0.5 * (stroke.min_opening_m + stroke.max_opening_m))
    period_s = 1.0 / frequency_hz
    settle_s = max(0.5, period_s)          # >5 mechanical time constants, and a whole period
    measure_s = max(2.0 * period_s, 1.0)
    dt = min(period_s / 40.0, 0.01)
    steps = int(round((settle_s + measure_s) / dt))
    w = 2.0 * math.pi * frequency_hz
    times, openings = [], []
    for k in range(steps):
        t = k * dt
        sim.advance(amplitude_v * math.cos(w * (t + 0.5 * dt)), dt)
        if t + dt >= settle_s:
            times.append(sim.time_s)
            openings.append(sim.truth.opening_m)
    t = np.array(times)
    design = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t), t - t.mean()])
    coefficients, *_ = np.linalg.lstsq(design, np.array(openings), rcond=None)
    return float(np.hypot(coefficients[0], coefficients[1])) / amplitude_v


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=pathlib.Path, default=pathlib.Path('out/figures/bode.png'))
    parser.add_argument('--amplitude-v', type=float, default=12.0,
                        help='sine amplitude (V); 12 V keeps 0.1 Hz within +/-7 mm of mid-stroke')
    parser.add_argument('--points', type=int, default=13, help='frequencies from 0.1 to 10 Hz')
    args = parser.parse_args(argv)
    description = GripperDescription.default()
    frequencies = np.logspace(-1.0, 1.0, args.points)
    theory = theory_m_per_v(description, frequencies)
    ideal = [simulated_m_per_v(description, f, args.amplitude_v, True) for f in frequencies]
    default = [simulated_m_per_v(description, f, args.amplitude_v, False) for f in frequencies]
    print(f'|P/E| in m/V, sine amplitude {args.amplitude_v:g} V; '
          'default plant = friction + backlash (PlantConfig())')
    print(f'{"f [Hz]":>8}{"theory":>12}{"ideal sim":>12}{"default sim":>13}{"default/theory":>16}')
    for f, th, ide, dfl in zip(frequencies, theory, ideal, default, strict=True):
        print(f'{f:>8.3f}{th:>12.3e}{ide:>12.3e}{dfl:>13.3e}{dfl / th:>16.3f}')
    dense = np.logspace(-1.0, 1.0, 200)
    figure, axes = plt.subplots(figsize=(6.4, 4.4))
    axes.loglog(dense, theory_m_per_v(description, dense), 'k-',
                label=r'model $c_1/(\omega\sqrt{\omega^2+c_2^2})$')
    # Backlash swallows the whole response at the top frequencies: show those at the floor.
    floor = theory.min() / 20.0
    default = np.array(default)
    lost = default < floor
    axes.loglog(frequencies[~lost], default[~lost], 'o', label='simulated, friction + backlash')
    if lost.any():
        axes.loglog(frequencies[lost], np.full(lost.sum(), floor), 'v', color='C0',
                    label='no response (inside the backlash)')
    axes.loglog(frequencies, ideal, 'x', label='simulated, ideal plant')
    axes.set_ylim(bottom=0.7 * floor)
    axes.axvline(description.c2_per_s / (2.0 * math.pi), color='0.7', lw=0.8, ls='--')
    axes.set_xlabel('frequency [Hz]')
    axes.set_ylabel('|P(jw) / E(jw)|  [m/V]')
    axes.set_title('Opening per armature volt (report Fig. 1)')
    axes.grid(True, which='both', lw=0.3)
    axes.legend(fontsize='small')
    figure.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(args.out, dpi=120)
    print(f'wrote {args.out}')


if __name__ == '__main__':
    main()
