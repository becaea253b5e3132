"""Closing-goal and loop-delay benchmark (printed, not asserted), on the ROS-free closed loop.

1. Closing goals (GripperCommand-style: an opening and a force limit) from 6 cm open onto the
   centred 3 cm object at 1e6 N/m: the peak of the true holding force (mean of the fingers'
   F_z), with the default ``approach_gap_m`` (3.1 mm: the last leg at most at the search
   speed) and with the baseline ``approach_gap_m = 0`` (the goal at travelling speed), in the
   same process. Goals 2 mm inside the object (MoveIt's grasp) and 10 mm inside (a blind close).
2. Loop delay: a move 34 -> 36 mm and a 12 N grasp (expected width 3 cm) with each sample
   handed to the controller 0, 20, 50 or 100 ms late (ClosedLoop.delay_samples): the move's
   end, the grasp's time to HOLDING, its re-grasps, the held and the peak true force. 0 ms is
   the baseline.

Run: (after make setup)
     .venv/bin/python bench/bench_goal_close.py
"""
from __future__ import annotations

import dataclasses

import numpy as np
from common import REPO  # noqa: F401 (puts tests/ on sys.path, for support.closed_loop)

from gripper_control.controller import GripperController
from gripper_control.modes import ControllerConfig, Mode
from gripper_description.description import GripperDescription
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from support.closed_loop import ClosedLoop

STIFFNESS_N_PER_M = 1e6


def make_loop(description, initial_opening_m: float, config: ControllerConfig | None = None,
              delay_samples: int = 0) -> ClosedLoop:
    scenario = load_scenario('centred')
    scenario = dataclasses.replace(
        scenario, initial_opening_m=initial_opening_m,
        object=dataclasses.replace(scenario.object,
                                   contact_stiffness_n_per_m=STIFFNESS_N_PER_M))
    controller = GripperController(description, config) if config else None
    loop = ClosedLoop(Simulator(description, scenario, seed=0), controller,
                      delay_samples=delay_samples)
    loop.run(0.05)
    return loop


def peak_of_goal(description, goal_m: float, max_force_n: float, gap_m: float | None) -> str:
    config = None if gap_m is None else dataclasses.replace(ControllerConfig(),
                                                            approach_gap_m=gap_m)
    loop = make_loop(description, 0.06, config)
    loop.trace = type(loop.trace)()
    assert loop.controller.command_gripper(goal_m, max_force_n).success
    loop.run(40.0, until=lambda r: loop.controller.goal_status().done, settle_s=0.5)
    peak_n = float(np.asarray(loop.trace.force_n).mean(axis=1).max())
    took_s = loop.trace.time_s[-1] - loop.trace.time_s[0]
    return f'{peak_n:8.1f} N peak {peak_n / max_force_n:5.2f}x  {took_s:5.1f} s'


def delayed_grasp(description, delay_s: float) -> str:
    loop = make_loop(description, 0.034)
    loop.delay_samples = round(delay_s / loop.period_s)
    assert loop.controller.set_opening(0.036).success
    loop.run(10.0, until=lambda r: r.state.at_target or r.state.mode != Mode.POSITIONING,
             settle_s=0.05)
    move = f'{Mode(loop.last.state.mode).name} {loop.sim.truth.opening_m * 1e3:.2f} mm'
    doublings = loop.controller.supervisor.positioner.delay_doublings
    loop.controller.stop()
    loop.run(0.2)
    loop.trace = type(loop.trace)()
    assert loop.controller.set_force(12.0, expected_width_m=0.03).success
    loop.run(60.0, until=lambda r: r.state.mode == Mode.HOLDING, settle_s=0.5)
    regulator = loop.controller.supervisor.regulator
    held = loop.last.state.mode == Mode.HOLDING
    took_s = loop.trace.time_s[-1] - loop.trace.time_s[0] - (0.5 if held else 0.0)
    peak_n = float(np.asarray(loop.trace.force_n).mean(axis=1).max())
    return (f'{delay_s * 1e3:5.0f} ms | move: {move:28s} doublings {doublings} | grasp: '
            f'{"HOLDING" if held else Mode(loop.last.state.mode).name} after {took_s:5.1f} s, '
            f're-grasps {regulator.regrasps}, held {loop.sim.truth.holding_force_n:5.2f} N, '
            f'peak {peak_n:5.2f} N, learnt lead {regulator.learnt_lead_s * 1e3:4.0f} ms')


def main() -> None:
    description = GripperDescription.default()
    print(f'closing goals from 60 mm on the centred 3 cm object at {STIFFNESS_N_PER_M:.0e} N/m')
    for goal_m, max_force_n, what in ((0.028, 10.0, '2 mm inside (MoveIt grasp)'),
                                      (0.028, 25.0, '2 mm inside (MoveIt grasp)'),
                                      (0.020, 10.0, '10 mm inside (blind close)')):
        ours = peak_of_goal(description, goal_m, max_force_n, None)
        base = peak_of_goal(description, goal_m, max_force_n, 0.0)
        print(f'  goal {goal_m * 1e3:4.1f} mm {what:27s} limit {max_force_n:4.1f} N | '
              f'approach_gap 3.1 mm: {ours} | baseline gap 0: {base}')
    print('\nloop delay: a 34 -> 36 mm move, then a 12 N grasp (band +/- 0.36 N)')
    for delay_s in (0.0, 0.02, 0.05, 0.1):
        print('  ' + delayed_grasp(description, delay_s))


if __name__ == '__main__':
    main()
