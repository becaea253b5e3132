"""Real-time factor of the Simulator (simulated seconds per wall second), printed, not asserted.

Runs, in one process pinned to one core: free motion (a +/-24 V square wave between mid-stroke
points) and a grasp (close on the centred bolted object at -6 V, hold at 0 V, open, repeat),
each with the physics alone (advance in 0.1 s chunks) and as a driver uses it (advance 2 ms,
then sample(), i.e. 500 Hz). Then the same at a step 10x finer, as a baseline.

    (after make setup) .venv/bin/python \
        bench/bench_sim_realtime.py
"""
from __future__ import annotations

import argparse
import os
import time

from gripper_description.description import GripperDescription
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import DEFAULT_STEP_S, Simulator

SAMPLE_PERIOD_S = 0.002


def free_motion(sim: Simulator, duration_s: float, chunk_s: float, sample: bool) -> None:
    sim.reset(0.035)
    elapsed = 0.0
    while elapsed < duration_s:
        voltage_v = 24.0 if (elapsed % 2.0) < 1.0 else -24.0
        sim.advance(voltage_v, chunk_s)
        if sample:
            sim.sample()
        elapsed += chunk_s


def grasp(sim: Simulator, duration_s: float, chunk_s: float, sample: bool) -> None:
    sim.reset(0.034)
    elapsed = 0.0
    while elapsed < duration_s:
        phase = elapsed % 5.0
        voltage_v = -6.0 if phase < 3.0 else (0.0 if phase < 4.0 else 6.0)
        sim.advance(voltage_v, chunk_s)
        if sample:
            sim.sample()
        elapsed += chunk_s


def real_time_factor(run, sim: Simulator, duration_s: float, sample: bool) -> float:
    chunk_s = SAMPLE_PERIOD_S if sample else 0.1
    start = time.perf_counter()
    run(sim, duration_s, chunk_s, sample)
    return duration_s / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration-s', type=float, default=20.0,
                        help='simulated seconds per run at the default step')
    args = parser.parse_args(argv)
    if hasattr(os, 'sched_setaffinity'):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    description = GripperDescription.default()
    print(f'default step {DEFAULT_STEP_S * 1e3:.3f} ms; baseline step '
          f'{DEFAULT_STEP_S / 10 * 1e3:.4f} ms; one core; sampling at {1 / SAMPLE_PERIOD_S:.0f} Hz')
    print(f'{"run":<42}{"step [ms]":>10}{"real-time factor":>18}')
    for step_s, duration_s in ((DEFAULT_STEP_S, args.duration_s),
                               (DEFAULT_STEP_S / 10, args.duration_s / 10)):
        for label, run, scenario in (('free motion', free_motion, 'none'),
                                     ('grasp', grasp, 'centred')):
            for sample in (False, True):
                sim = Simulator(description, load_scenario(scenario), step_s=step_s)
                factor = real_time_factor(run, sim, duration_s, sample)
                name = f'{label}, ' + ('physics + 500 Hz sample()' if sample else 'physics only')
                print(f'{name:<42}{step_s * 1e3:>10.4f}{factor:>17.0f}x')


if __name__ == '__main__':
    main()
