"""Slip: what the estimator's warning and the controller's reflex do for a pulled object.

The chain in simulated time, ROS-free (tests/support/closed_loop.py with an estimator): the
simulator's object with friction and an outside load along the faces (gripper_sim.slip), every
sample through the driver's calibration, the contact estimator (its slip report) and the
controller, told the report as the controller node is by ``contact``. Each case runs with the
reflex on and, as the baseline in the same process, off:

- the issue's case (scenario ``pulled``): a 5 N grasp, friction 0.4, a load ramping at 1 N/s
  to 8 N from 20 s; a faster ramp (4 N/s); a jerk below the friction limit (3 N of 4 N) and
  one above it (6 N), over ``--seeds`` seeds;
- a still hold, reflex armed, for ``--hold-s`` (default 600 s): slip reports and reflex steps,
  the false alarms.

Prints, per case and reflex: slid (mm), kept or lost, the true grip at the end, the steps, and
how long before the slide of the baseline run the first slip report came.

    .venv/bin/python bench/bench_slip.py [--seeds 5] [--hold-s 600] [--quick]
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import time

import common  # noqa: F401  (puts tests/ on the path)

from gripper_control.controller import GripperController
from gripper_control.modes import Mode
from gripper_control.slip_reflex import REFLEX_OFF, REFLEX_ON
from gripper_description.description import GripperDescription
from gripper_estimation.estimator import ContactEstimator
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from gripper_sim.slip import FaceLoad
from support.closed_loop import ClosedLoop

GRASP_N = 5.0
LOAD_START_S = 20.0
CASES = {
    'ramp 1 N/s to 8 N (pulled)': (FaceLoad('ramp', 8.0, 1.0, LOAD_START_S), 16.0),
    'ramp 4 N/s to 8 N': (FaceLoad('ramp', 8.0, 4.0, LOAD_START_S), 10.0),
    'jerk 3 N (limit 4 N)': (FaceLoad('jerk', 3.0, 1.0, LOAD_START_S), 8.0),
    'jerk 6 N (limit 4 N)': (FaceLoad('jerk', 6.0, 1.0, LOAD_START_S), 8.0),
}


@dataclasses.dataclass
class Outcome:
    slid_mm: float
    lost: bool
    grip_n: float
    steps: int
    first_slip_s: float       # sample time of the first slip report (inf: none)
    slide_start_s: float      # first sample with the object moving (inf: never)
    slip_samples: int
    max_probability: float
    mode: Mode


def run(description, load: FaceLoad, reflex: int, seed: int, duration_s: float) -> Outcome:
    scenario = load_scenario('pulled')
    scenario = dataclasses.replace(scenario,
                                   object=dataclasses.replace(scenario.object, face_load=load))
    sim = Simulator(description, scenario, seed=seed)
    loop = ClosedLoop(sim, GripperController(description), record=False,
                      estimator=ContactEstimator(description=description))
    loop.run(0.02)
    assert loop.controller.set_force(GRASP_N, expected_width_m=0.03, slip_reflex=reflex).success
    first_slip = slide_start = math.inf
    slip_samples, max_probability = 0, 0.0
    state = None
    for _ in range(round(duration_s / loop.period_s)):
        state = loop.step().state
        report = loop.contact.slip
        if report.slipping:
            slip_samples += 1
            first_slip = min(first_slip, sim.time_s)
        max_probability = max(max_probability, report.probability)
        if sim.contact.slider.slide_m != 0.0:
            slide_start = min(slide_start, sim.time_s)
    slider = sim.contact.slider
    return Outcome(abs(slider.slide_m) * 1e3, slider.lost, float(sim.truth.force_n[0, 2]),
                   state.slip_reflex_steps, first_slip, slide_start, slip_samples,
                   max_probability, state.mode)


def describe(outcome: Outcome) -> str:
    kept = 'LOST' if outcome.lost else 'kept'
    return (f'slid {outcome.slid_mm:6.2f} mm, {kept}, grip {outcome.grip_n:5.1f} N, '
            f'{outcome.steps:2d} steps')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seeds', type=int, default=5)
    parser.add_argument('--hold-s', type=float, default=600.0)
    parser.add_argument('--quick', action='store_true', help='2 seeds, a 120 s hold')
    args = parser.parse_args()
    seeds = 2 if args.quick else args.seeds
    hold_s = 120.0 if args.quick else args.hold_s
    description = GripperDescription.default()
    started = time.monotonic()
    print(f'slip bench: grasp {GRASP_N:.0f} N, friction 0.4, object 0.1 kg, load from '
          f'{LOAD_START_S:.0f} s; seeds 0-{seeds - 1}; simulated time')
    summary = []
    for name, (load, after_s) in CASES.items():
        print(f'\n{name}')
        kept = slid = 0
        for seed in range(seeds):
            duration = LOAD_START_S + after_s
            on = run(description, load, REFLEX_ON, seed, duration)
            off = run(description, load, REFLEX_OFF, seed, duration)
            lead = off.slide_start_s - on.first_slip_s
            lead_text = (f'first slip report {lead:5.2f} s before the baseline slid'
                         if math.isfinite(lead) else
                         'baseline never slid' if math.isinf(off.slide_start_s)
                         else 'no slip report')
            print(f'  seed {seed}  reflex on : {describe(on)}; {lead_text}')
            print(f'          reflex off: {describe(off)}')
            kept += not on.lost
            slid = max(slid, on.slid_mm)
        summary.append((name, kept, seeds, slid))
    print(f'\nstill hold, reflex armed, {hold_s:.0f} s (seed 0)')
    still = run(description, FaceLoad('ramp', 0.0, 1.0, 0.0), REFLEX_ON, 0, 15.0 + hold_s)
    print(f'  slip reports {still.slip_samples} samples, reflex steps {still.steps}, largest '
          f'slip probability {still.max_probability:.3g}, final mode {still.mode.name}, '
          f'slid {still.slid_mm:.2f} mm')
    print('\nsummary (reflex on)')
    for name, kept, total, slid in summary:
        print(f'  {name:28s} kept {kept}/{total}, slid at most {slid:.2f} mm')
    print(f'  still hold {hold_s:.0f} s: false alarms {still.steps} steps '
          f'({still.slip_samples} slip samples)')
    print(f'\n{time.monotonic() - started:.0f} s of wall time')


if __name__ == '__main__':
    main()
