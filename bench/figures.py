"""The report's figures, reproduced on the simulator (matplotlib, Agg); prints the numbers.

    (after make setup)
        .venv/bin/python bench/figures.py --out out/figures [--quick]

Writes into ``--out``:

1. step_responses.png - time-optimal positioning, closing moves of 0.5, 1, 2, 5, 7 cm from the
   open end stop (bench_positioning.run_move) on the default plant (solid) and the ideal plant
   (dashed), opening against t / T*, with the ideal time-optimal trajectory of eqs 3.22-3.23
   (+U until the switch, -U until v = 0) overlaid; settle / T* per move in the legend.
2. force_responses.png - true holding force (ground truth, mean of the two fingers' F_z) after
   SetForce at 5, 12, 25 N on the centred bolted object (contact stiffness 1e6 N/m) and one
   case on the loose off-centre object (bench_force.run_controller), with the dead band.
3. positioning_accuracy.png - final opening error (truth, 1.4 T* + 0.6 s after the command)
   against the target across the stroke, from the open end stop, the closed end stop and a
   random opening (report Fig. 6), with the report's +/-2.5 mm and this project's +/-0.5 mm.
4. estimator_accuracy.png - estimated against true holding force and contact location (d_y,
   d_x, face-centred) on proper simulator grasps at the default noise
   (bench_estimation.run_scenario), methods 'model' and 'decoupled' (report Fig. 5).
5. bode.png - bench/figure_bode.py (report Fig. 1).

--quick: fewer moves, targets and grasps (about a quarter of the full run's time).
"""
from __future__ import annotations

import argparse
import contextlib
import math
import pathlib
import sys
import time
from dataclasses import replace

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

import bench_estimation  # noqa: E402
import bench_force  # noqa: E402
import bench_positioning  # noqa: E402
import figure_bode  # noqa: E402

from gripper_control.controller import GripperController  # noqa: E402
from gripper_control.time_optimal import (  # noqa: E402
    PlantModel,
    constant_voltage_state,
    minimum_time_s,
)
from gripper_description.description import GripperDescription  # noqa: E402
from gripper_estimation.estimator import ContactEstimator, ContactEstimatorConfig  # noqa: E402
from gripper_estimation.inverse import FaceExtent  # noqa: E402
from gripper_sim.scenario import ObjectSpec, Scenario  # noqa: E402
from gripper_sim.sensors import SensorConfig  # noqa: E402
from gripper_sim.simulator import Simulator  # noqa: E402
from support.closed_loop import ClosedLoop  # noqa: E402

MOVES_M = (0.005, 0.01, 0.02, 0.05, 0.07)
FORCE_TARGETS_N = (5.0, 12.0, 25.0)
OFF_CENTRE_TARGET_N = 12.0
STIFFNESS_N_PER_M = 1.0e6    # the scenarios' default contact stiffness
REPORT_BAND_M = 2.5e-3       # the report's +/-0.25 cm (SPEC §1)
GOAL_BAND_M = 0.5e-3         # this project's positioning tolerance
ESTIMATOR_METHODS = ('model', 'decoupled')
DPI = 120


@contextlib.contextmanager
def captured_loops(module):
    """Record the ClosedLoop instances a bench function builds (they keep their trace), so the
    figures plot exactly the runs whose figures the bench scripts compute."""
    loops: list[ClosedLoop] = []
    original = module.ClosedLoop

    class Recording(original):
        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            loops.append(self)

    module.ClosedLoop = Recording
    try:
        yield loops
    finally:
        module.ClosedLoop = original


def print_table(title: str, header: list[str], rows: list[list]) -> None:
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(header)]
    print(f'\n{title}')
    print('  '.join(f'{h:>{w}}' for h, w in zip(header, widths, strict=True)))
    print('  '.join('-' * w for w in widths))
    for row in rows:
        print('  '.join(f'{str(c):>{w}}' for c, w in zip(row, widths, strict=True)))


# 1. Step responses ------------------------------------------------------------------------------

def ideal_trajectory(model: PlantModel, start_m: float, distance_m: float, t_star_s: float,
                     times_s: np.ndarray) -> np.ndarray:
    """Opening of the time-optimal move (eqs 3.22-3.23): +U for t1, then -U until v = 0.

    With a = c1 U / c2 the distance is D = a (t1 - t2) and T* = t1 + t2, so
    t1 = (T* + D / a) / 2.
    """
    direction = -1.0 if distance_m < 0.0 else 1.0
    u = direction * model.max_voltage_v
    t1 = 0.5 * (t_star_s + abs(distance_m) / model.free_speed_m_per_s())
    x1, v1 = constant_voltage_state(model, start_m, 0.0, u, t1)
    out = []
    for t in times_s:
        if t <= t1:
            out.append(constant_voltage_state(model, start_m, 0.0, u, t)[0])
        else:
            out.append(constant_voltage_state(model, x1, v1, -u, min(t, t_star_s) - t1)[0])
    return np.array(out)


def step_responses(out: pathlib.Path, moves: tuple[float, ...]) -> None:
    description = GripperDescription.default()
    model = PlantModel.from_description(description)
    figure, (axes, zoom) = plt.subplots(1, 2, figsize=(11.0, 4.6),
                                        gridspec_kw={'width_ratios': [1.5, 1.0]})
    rows = []
    for index, distance in enumerate(moves):
        colour = f'C{index}'
        results = {}
        for plant in ('default', 'ideal'):
            with captured_loops(bench_positioning) as loops:
                r = bench_positioning.run_move(bench_positioning.time_optimal, distance,
                                               ideal=plant == 'ideal')
            loop = loops[-1]
            a = loop.trace.arrays()
            t = a['time_s'] - (a['time_s'][0] - loop.period_s)
            t = np.concatenate([[0.0], t])
            x = np.concatenate([[a['opening_m'][0]], a['opening_m']])
            results[plant] = (r, t, x)
        r_def, t_def, x_def = results['default']
        r_ide, t_ide, x_ide = results['ideal']
        t_star = r_def['t_star']
        start = float(x_def[0])
        target = start - distance
        label = (f'{distance * 100:g} cm: T* {t_star:.2f} s, settle {r_def["ratio"]:.3f} T* '
                 f'(ideal {r_ide["ratio"]:.3f})')
        axes.plot(t_def / t_star, x_def * 100, color=colour, lw=1.6, label=label)
        axes.plot(t_ide / t_star, x_ide * 100, color=colour, lw=1.2, ls='--')
        tau = np.linspace(0.0, 1.0, 400) * t_star
        ideal = ideal_trajectory(model, start, -distance, t_star, tau)
        axes.plot(tau / t_star, ideal * 100, color='k', lw=0.8, ls=':')
        # Zoom: remaining distance to the target near the end (mm, positive = short of it).
        zoom.plot(t_def / t_star, (x_def - target) * 1e3, color=colour, lw=1.6)
        zoom.plot(t_ide / t_star, (x_ide - target) * 1e3, color=colour, lw=1.2, ls='--')
        zoom.plot(tau / t_star, (ideal - target) * 1e3, color='k', lw=0.8, ls=':')
        for plant, (r, _t, _x) in results.items():
            rows.append([plant, f'{distance * 100:g}', f'{t_star:.2f}', f'{r["settle"]:.3f}',
                         f'{r["ratio"]:.3f}', f'{r["overshoot"] * 1e3:.3f}',
                         f'{r["final"] * 1e3:.3f}'])
    axes.plot([], [], color='0.4', lw=1.6, label='default plant (friction, backlash)')
    axes.plot([], [], color='0.4', lw=1.2, ls='--', label='ideal plant')
    axes.plot([], [], color='k', lw=0.8, ls=':', label='time-optimal trajectory, eqs 3.22-3.23')
    axes.set_xlim(0.0, 1.3)
    axes.set_xlabel('t / T*')
    axes.set_ylabel('opening [cm] (truth)')
    axes.set_title('Time-optimal positioning, closing from the open end stop')
    axes.grid(True, lw=0.3)
    axes.legend(fontsize='x-small', loc='lower left')
    zoom.axhspan(-GOAL_BAND_M * 1e3, GOAL_BAND_M * 1e3, color='C2', alpha=0.12,
                 label='±0.5 mm tolerance')
    zoom.axhline(0.0, color='k', lw=0.6)
    zoom.axvline(1.0, color='0.5', lw=0.6, ls='--')
    zoom.set_xlim(0.8, 1.3)
    zoom.set_ylim(-0.3, 1.5)
    zoom.set_xlabel('t / T*')
    zoom.set_ylabel('opening - target [mm]')
    zoom.set_title('End of the move (zoom)')
    zoom.grid(True, lw=0.3)
    zoom.legend(fontsize='x-small', loc='upper right')
    figure.tight_layout()
    figure.savefig(out / 'step_responses.png', dpi=DPI)
    plt.close(figure)
    print_table('step_responses.png: time-optimal moves (bench_positioning.run_move, truth)',
                ['plant', 'move cm', 'T* s', 'settle s', 'settle/T*', 'overshoot mm',
                 'final err mm'], rows)


# 2. Force responses -----------------------------------------------------------------------------

def force_responses(out: pathlib.Path, targets: tuple[float, ...]) -> None:
    description = GripperDescription.default()
    cases = [('centred', t) for t in targets] + [('off_centre', OFF_CENTRE_TARGET_N)]
    figure, (axes, near) = plt.subplots(1, 2, figsize=(11.5, 4.6),
                                        gridspec_kw={'width_ratios': [1.2, 1.0]})
    rows = []
    for index, (scenario, target) in enumerate(cases):
        with captured_loops(bench_force) as loops:
            r = bench_force.run_controller(description, scenario, STIFFNESS_N_PER_M, target)
        loop = loops[-1]
        a = loop.trace.arrays()
        t = a['time_s'] - (a['time_s'][0] - loop.period_s)
        force = a['force_n'].mean(axis=1)
        band = loop.controller.supervisor.regulator.band_n(target)
        colour = f'C{index}'
        settle = 'never' if math.isinf(r['settle']) else f'{r["settle"]:.2f} s'
        name = 'centred' if scenario == 'centred' else 'loose, 5 mm off centre'
        label = (f'{target:g} N {name}: overshoot {100 * r["overshoot"]:.1f} %, '
                 f'settle {settle}, final error {r["error"]:.2f} N')
        ls = '-' if scenario == 'centred' else '-.'
        both = np.flatnonzero(a['force_n'].min(axis=1) > 0.0)
        t_both = float(t[both[0]]) if both.size else math.nan
        axes.axhspan(target - band, target + band, color=colour, alpha=0.3, lw=0)
        axes.plot(t, force, color=colour, ls=ls, lw=1.4, label=label)
        near.fill_between(t, -band, band, color=colour, alpha=0.15, lw=0)
        near.plot(t, force - target, color=colour, ls=ls, lw=1.4)
        rows.append([scenario, f'{target:g}', f'{band:.2f}', f'{t_both:.2f}',
                     f'{float(force.max()):.2f}', f'{100 * r["overshoot"]:.1f}', settle,
                     f'{float(force[-1]):.2f}', f'{r["error"]:.2f}', r['crossings'], r['mode']])
    axes.fill_between([], [], color='0.5', alpha=0.3, label='dead band (0 V inside)')
    axes.set_xlabel('time since SetForce [s] (start 6 mm open of the 3 cm object)')
    axes.set_ylabel('true holding force [N]')
    axes.set_title(f'Force control (SetForce), contact stiffness '
                   f'{STIFFNESS_N_PER_M:.0e}'.replace('e+0', 'e') + ' N/m')
    axes.set_ylim(-0.5, 1.1 * max(max(targets), OFF_CENTRE_TARGET_N))
    axes.grid(True, lw=0.3)
    axes.legend(fontsize='x-small', loc='center left', bbox_to_anchor=(0.0, 0.6))
    near.axhline(0.0, color='k', lw=0.6)
    near.set_xlim(left=0.5 * near.get_xlim()[1])
    near.set_ylim(-1.5, 0.75)
    near.set_xlabel('time since SetForce [s]')
    near.set_ylabel('true holding force - target [N]')
    near.set_title('Near the target (zoom); shaded: the dead bands')
    near.grid(True, lw=0.3)
    figure.tight_layout()
    figure.savefig(out / 'force_responses.png', dpi=DPI)
    plt.close(figure)
    print_table('force_responses.png: SetForce (bench_force.run_controller, k = 1e6 N/m, truth)',
                ['scenario', 'F* N', 'dead band ±N', 'both touch s', 'peak N', 'overshoot %',
                 'settle', 'final N', 'error N', 'crossings', 'end mode'], rows)


# 3. Positioning accuracy ------------------------------------------------------------------------

def positioning_error_m(description: GripperDescription, start_m: float, target_m: float,
                        seed: int) -> float:
    """True final opening minus target, 1.4 T* + 0.6 s after SetOpening (as run_move)."""
    sim = Simulator(description, Scenario('free', object=None, initial_opening_m=start_m),
                    seed=seed)
    loop = ClosedLoop(sim, GripperController(description), record=False)
    for _ in range(10):
        loop.step()
    start = sim.truth.opening_m
    assert loop.controller.set_opening(target_m).success
    loop.run(1.4 * minimum_time_s(abs(target_m - start), description) + 0.6)
    return sim.truth.opening_m - target_m


def positioning_accuracy(out: pathlib.Path, n_targets: int) -> None:
    description = GripperDescription.default()
    stroke = description.stroke
    targets = np.linspace(0.005, 0.07, n_targets)
    rng = np.random.default_rng(6)

    def random_start(target: float) -> float:
        # Anywhere on the stroke at least 3 mm from the target.
        while True:
            start = float(rng.uniform(stroke.min_opening_m, stroke.max_opening_m))
            if abs(start - target) >= 3e-3:
                return start

    starts = {
        'open': ('from the open end stop', lambda t: stroke.max_opening_m),
        'closed': ('from the closed end stop', lambda t: stroke.min_opening_m),
        'random': ('from a random opening', random_start),
    }
    count_m = description.potentiometer.metres_per_count
    figure, (axes, zoom) = plt.subplots(1, 2, figsize=(12.0, 4.6))
    axes.axhspan(-REPORT_BAND_M * 1e3, REPORT_BAND_M * 1e3, color='0.85',
                 label='report: ±2.5 mm (±0.25 cm)')
    axes.axhspan(-GOAL_BAND_M * 1e3, GOAL_BAND_M * 1e3, color='C2', alpha=0.25,
                 label='this project: ±0.5 mm')
    zoom.axhspan(-0.5 * count_m * 1e3, 0.5 * count_m * 1e3, color='0.85',
                 label=f'± half a potentiometer count ({0.5 * count_m * 1e3:.3f} mm)')
    rows, errors = [], {}
    seed = 0
    for index, (key, (name, start_of)) in enumerate(starts.items()):
        values = []
        for target in targets:
            start = start_of(target)
            error = positioning_error_m(description, start, float(target), seed)
            seed += 1
            values.append(error)
            rows.append([key, f'{start * 100:.2f}', f'{target * 100:.2f}',
                         f'{error * 1e3:+.3f}'])
        errors[name] = np.array(values)
        for ax in (axes, zoom):
            ax.plot(targets * 100, errors[name] * 1e3, 'ov^'[index], ms=5, mfc='none',
                    color=f'C{index}', label=name if ax is axes else None)
    for ax in (axes, zoom):
        ax.axhline(0.0, color='k', lw=0.6)
        ax.set_xlabel('target opening [cm]')
        ax.grid(True, lw=0.3)
    axes.set_ylabel('final opening error [mm] (truth - target)')
    axes.set_ylim(-3.2, 3.2)
    axes.set_title(f'Positioning accuracy, default plant ({n_targets} targets x 3 starts)')
    axes.legend(fontsize='small', loc='lower right')
    every = np.concatenate(list(errors.values()))
    limit = max(0.12, 1.15 * float(np.max(np.abs(every))) * 1e3)
    zoom.set_ylim(-limit, limit)
    zoom.set_ylabel('final opening error [mm]')
    zoom.set_title('The same, zoomed (the whole panel is inside ±0.5 mm)')
    zoom.legend(fontsize='small', loc='lower right')
    figure.tight_layout()
    figure.savefig(out / 'positioning_accuracy.png', dpi=DPI)
    plt.close(figure)
    print_table('positioning_accuracy.png: final error per move (truth)',
                ['start', 'start cm', 'target cm', 'error mm'], rows)
    summary = [[name, f'{np.sqrt(np.mean(e ** 2)) * 1e3:.3f}', f'{np.max(np.abs(e)) * 1e3:.3f}',
                f'{np.mean(np.abs(e) <= GOAL_BAND_M) * 100:.0f}']
               for name, e in errors.items()]
    summary.append(['all', f'{np.sqrt(np.mean(every ** 2)) * 1e3:.3f}',
                    f'{np.max(np.abs(every)) * 1e3:.3f}',
                    f'{np.mean(np.abs(every) <= GOAL_BAND_M) * 100:.0f}'])
    print_table('positioning_accuracy.png: summary', ['start', 'RMS mm', 'max |err| mm',
                                                       'within 0.5 mm %'], summary)


# 4. Estimator accuracy --------------------------------------------------------------------------

def proper_grasps(count: int, face: FaceExtent, seed: int = 11) -> list[tuple[float, ObjectSpec]]:
    """Holding forces spread over 1-25 N, contact points drawn on both faces at least 3.5 mm
    (d_x) and 5 mm (d_y) from the edges, no tangential force: proper grasps."""
    rng = np.random.default_rng(seed)
    forces = np.linspace(1.0, 25.0, count)
    half_x = 0.5 * face.width_m - 3.5e-3
    half_y = 0.5 * face.length_m - 5.0e-3
    out = []
    for force in forces:
        points = tuple((float(rng.uniform(-half_x, half_x)), float(rng.uniform(-half_y, half_y)))
                       for _ in range(2))
        out.append((float(force), ObjectSpec(width_m=bench_estimation.WIDTH_M,
                                             contact_stiffness_n_per_m=bench_estimation.STIFFNESS,
                                             contact_offset_m=points)))
    return out


def estimator_accuracy(out: pathlib.Path, count: int) -> None:
    description = GripperDescription.default()
    face = FaceExtent.from_params(description.beam)
    noise = SensorConfig().strain_noise
    config = ContactEstimatorConfig(strain_sigma=noise)
    data = {m: {'force': [], 'dy': [], 'dx': []} for m in ESTIMATOR_METHODS}
    invalid = dict.fromkeys(ESTIMATOR_METHODS, 0)
    for index, (force, spec) in enumerate(proper_grasps(count, face)):
        estimators = {m: ContactEstimator(replace(config, method=m), description)
                      for m in ESTIMATOR_METHODS}
        for truth, results in bench_estimation.run_scenario(description, spec, force, noise,
                                                            estimators, seed=index):
            for method, result in results.items():
                d = data[method]
                d['force'].append((truth.holding_force_n, result.holding_force_n))
                for i in range(2):
                    finger = result.fingers[i]
                    if not finger.location_valid:
                        invalid[method] += 1
                        continue
                    true_x, true_y = truth.location_m[i] - (0.0, face.centre_y_m)
                    d['dy'].append((true_y, finger.location_m[1]))
                    d['dx'].append((true_x, finger.location_m[0]))
    figure, axes = plt.subplots(1, 3, figsize=(13.0, 4.8))
    panels = (('force', 'holding force F_z', 'N', 1.0),
              ('dy', 'contact location d_y (from face centre)', 'mm', 1e3),
              ('dx', 'contact location d_x (from face centre)', 'mm', 1e3))
    styles = {'model': dict(marker='o', ms=3.5, mfc='none', alpha=0.6, color='C0'),
              'decoupled': dict(marker='x', ms=3.5, alpha=0.5, color='C3')}
    rows = []
    for ax, (key, title, unit, scale) in zip(axes, panels, strict=True):
        lo, hi = math.inf, -math.inf
        for method in ESTIMATOR_METHODS:
            pairs = np.array(data[method][key]) * scale
            err = pairs[:, 1] - pairs[:, 0]
            rms, bias = float(np.sqrt(np.mean(err ** 2))), float(np.mean(err))
            ax.plot(pairs[:, 0], pairs[:, 1], ls='none', label=f'{method}: RMS {rms:.2f} {unit}',
                    **styles[method])
            lo, hi = min(lo, pairs.min()), max(hi, pairs.max())
            rows.append([key, method, len(pairs), f'{rms:.3f} {unit}', f'{bias:+.3f} {unit}',
                         f'{np.max(np.abs(err)):.3f} {unit}'])
        pad = 0.05 * (hi - lo)
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], 'k-', lw=0.8, label='identity')
        ax.set_xlim(lo - pad, hi + pad)
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_aspect('equal')
        ax.set_xlabel(f'true [{unit}]')
        ax.set_ylabel(f'estimated [{unit}]')
        ax.set_title(title, fontsize='medium')
        ax.grid(True, lw=0.3)
        ax.legend(fontsize='x-small', loc='upper left')
    figure.suptitle(f'Contact estimator on {count} proper simulator grasps, 1-25 N, default '
                    f'noise ({noise * 1e6:.2g} microstrain/sample); both fingers, every 10th '
                    'sample from 0.7 s after contact', fontsize='small')
    figure.tight_layout(rect=(0.0, 0.0, 1.0, 0.96))
    figure.savefig(out / 'estimator_accuracy.png', dpi=DPI)
    plt.close(figure)
    print_table('estimator_accuracy.png: estimated - true (bench_estimation.run_scenario)',
                ['quantity', 'method', 'points', 'RMS', 'bias', 'max |err|'], rows)
    difference = np.abs(np.array(data['model']['force'])[:, 1]
                        - np.array(data['decoupled']['force'])[:, 1])
    print(f'holding force, |model - decoupled|: max {difference.max():.2e} N (no tangential '
          'force: the model solution reduces to eq. 4.45)')
    print('locations reported not valid (left out): '
          + ', '.join(f'{m} {n}' for m, n in invalid.items()))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=pathlib.Path, default=pathlib.Path('out/figures'))
    parser.add_argument('--quick', action='store_true', help='fewer moves, targets and grasps')
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    wall = time.time()
    jobs = (
        ('step_responses', lambda: step_responses(
            args.out, (0.005, 0.02, 0.07) if args.quick else MOVES_M)),
        ('force_responses', lambda: force_responses(
            args.out, (5.0, 25.0) if args.quick else FORCE_TARGETS_N)),
        ('positioning_accuracy', lambda: positioning_accuracy(args.out, 6 if args.quick else 15)),
        ('estimator_accuracy', lambda: estimator_accuracy(args.out, 8 if args.quick else 30)),
        ('bode', lambda: figure_bode.main(
            ['--out', str(args.out / 'bode.png')])),
    )
    for name, job in jobs:
        started = time.time()
        job()
        print(f'[{name}: {time.time() - started:.1f} s]')
    print(f'\nwrote {", ".join(f"{n}.png" for n, _ in jobs)} to {args.out}; '
          f'wall time {time.time() - wall:.1f} s')


if __name__ == '__main__':
    main()
