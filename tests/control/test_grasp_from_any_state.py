"""A set_force from any starting state holds the right *true* force (serial path timing).

`gripper up` on the virtual device, `set-opening 0.03` onto the bolted 3 cm object, then
`set-force --level medium --width 0.03` held 10.57 N, 11.4-11.9 N in cycles, or 15.76 N.
Three causes, each reproduced here on the closed loop with the serial path's latency, loss and
bursts (support/serial_path.py), in simulated time:

- the force loop integrated and predicted on the node's wall-clock step intervals, so a burst
  of samples read together looked like a force rising at hundreds of N/s and stopped the
  loop short (the 10.57 N hold); the laws now run on the samples' stamps;
- a move that ends on the object leaves it pressed by an impact of anything from 0 to 30 N,
  with the motor on the opening side of the gear backlash: the force loop started from there
  and could neither shed an excess (it never opened) nor close without slamming across the
  backlash; it now judges the held force first and re-grasps when closing cannot correct it;
- HOLDING was left and re-entered on a band of 0.24 N, inside the gauges' drift: corrections
  cycled every second and each added force (the 15.76 N); HOLDING is now the goal band
  (max(0.3 N, 3 %)), and a reading that rises at 0 V is not acted on.
"""
from __future__ import annotations

import dataclasses

import pytest

from gripper_control.controller import GripperController
from gripper_control.modes import Mode
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from support.serial_path import SerialPathLoop

MEDIUM_N, HIGH_N, LOW_N = 12.0, 25.0, 5.0
HOLD_CHECK_S = 15.0      # the hold is watched this long once HOLDING


def _loop(description, seed: int, initial_opening_m: float = 0.036) -> SerialPathLoop:
    scenario = dataclasses.replace(load_scenario('centred'), initial_opening_m=initial_opening_m)
    sim = Simulator(description, scenario, seed=seed)
    loop = SerialPathLoop(sim, GripperController(description), seed=seed)
    loop.run(0.3)
    return loop


def _goal_n(target_n: float) -> float:
    return max(0.03 * target_n, 0.3)


def _grasp(loop: SerialPathLoop, level: str, target_n: float, timeout_s: float = 40.0):
    """set_force(level, width 3 cm); run until HOLDING (judged on the state) and then for
    HOLD_CHECK_S. Returns (largest true force after the request, the force the request found,
    true forces while held, modes while held). The force found is the largest in the first
    0.3 s, while the controller still holds 0 V (it judges the held force first): an impact
    still under way when the request came is the move's, not the force loop's."""
    assert loop.controller.set_force(level=level, expected_width_m=0.03).success
    found = {'n': loop.true_force_n()}

    def impact(lp):
        found['n'] = max(found['n'], lp.true_force_n())
    loop.run(0.3, impact)
    start_n = found['n']
    peak = {'n': start_n}

    def track(lp):
        peak['n'] = max(peak['n'], lp.true_force_n())
    for _ in range(int(timeout_s / 0.1)):
        loop.run(0.1, track)
        if loop.controller.state.mode == Mode.HOLDING:
            break
    state = loop.controller.state
    assert state.mode == Mode.HOLDING, f'not holding after {timeout_s} s: {state.detail}'
    held, modes = [], set()

    def watch(lp):
        track(lp)
        held.append(lp.true_force_n())
        modes.add(lp.controller.state.mode)
    loop.run(HOLD_CHECK_S, watch)
    return peak['n'], start_n, held, modes


def _judge(target_n: float, result) -> None:
    peak_n, start_n, held, modes = result
    goal = _goal_n(target_n)
    assert modes == {Mode.HOLDING}, f'left HOLDING while holding: {sorted(m.name for m in modes)}'
    worst = max(held, key=lambda f: abs(f - target_n))
    assert abs(worst - target_n) <= goal, f'true force {worst:.2f} N held for {target_n} N'
    assert peak_n <= max(1.1 * target_n, start_n + 0.05), \
        f'overshoot: {peak_n:.2f} N for {target_n} N (from {start_n:.2f} N)'


SEEDS = (0, 1, 2)


@pytest.mark.parametrize('seed', SEEDS)
def test_from_free_fingers(description, seed):
    loop = _loop(description, seed)
    _judge(MEDIUM_N, _grasp(loop, 'MEDIUM', MEDIUM_N))


@pytest.mark.parametrize('seed', SEEDS)
@pytest.mark.parametrize('opening_m', [0.030, 0.0298], ids=['onto', 'into'])
def test_after_a_move_that_ends_on_the_object(description, seed, opening_m):
    """The user's sequence: set_opening onto (or just into) the object, then set_force. The
    move ends touching, pressing after an impact, or stopped on contact."""
    loop = _loop(description, seed)
    assert loop.controller.set_opening(opening_m).success
    loop.run(3.0)
    _judge(MEDIUM_N, _grasp(loop, 'MEDIUM', MEDIUM_N))


@pytest.mark.parametrize('seed', SEEDS)
def test_right_after_stalling_on_the_object(description, seed):
    """A move aimed 5 mm inside the object stops on contact; set_force follows at once."""
    loop = _loop(description, seed)
    assert loop.controller.set_opening(0.025).success
    for _ in range(100):
        loop.run(0.05)
        if loop.controller.state.mode == Mode.STOPPED_ON_CONTACT:
            break
    assert loop.controller.state.mode == Mode.STOPPED_ON_CONTACT, loop.controller.state.detail
    _judge(MEDIUM_N, _grasp(loop, 'MEDIUM', MEDIUM_N))


@pytest.mark.parametrize('seed', SEEDS)
@pytest.mark.parametrize('first', ['HIGH', 'LOW'])
def test_while_holding_another_force(description, seed, first):
    """Holding 25 N (or 5 N), the user asks for 12 N."""
    loop = _loop(description, seed)
    first_n = {'HIGH': HIGH_N, 'LOW': LOW_N}[first]
    _judge(first_n, _grasp(loop, first, first_n))
    _judge(MEDIUM_N, _grasp(loop, 'MEDIUM', MEDIUM_N))
