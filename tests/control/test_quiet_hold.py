"""Issue 18, the hold: a held grasp is left alone, and free fingers read no force.

On the simulator (gripper_sim, default noise and gauge drift) in simulated time, through the
ROS-free closed loop (support/closed_loop.py). At 0 V the self-locking screw holds a bolted
object's force exactly (the true force does not move), so every re-regulation of a held grasp
is the controller chasing the estimator's noise or the gauges' zero drift (~0.02 N/sqrt(s) on
the mean of the fingers, 0.4 N RMS after 10 min, more than the 0.36 N band at 12 N): each one
adds what it chased to the true force, and logs two mode changes.
"""
from __future__ import annotations

import numpy as np
import pytest

from gripper_control.controller import GripperController
from gripper_control.modes import LEVEL_MEDIUM, Mode
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from support.closed_loop import ClosedLoop

TARGET_N = 12.0
GOAL_N = max(0.03 * TARGET_N, 0.3)      # the grasp goal, max(3 %, 0.3 N): the hold band at 12 N
HOLD_S = 600.0
# The hold is stepped at a tenth of the driver's 500 Hz: a loaded controller's rate, so its
# averages see fewer samples (more noise), and 10 min take a minute of CPU, not eight.
HOLD_RATE_HZ = 50.0
# Free fingers: the reported force's noise at the default 0.2 ue (0.44 N per finger and
# sample, averaged over force.hold_average_s) is ~0.03 N; this bound is 5 of those plus the
# zero's own error.
FREE_BOUND_N = 0.15


def _loop(description, seed: int) -> ClosedLoop:
    sim = Simulator(description, load_scenario('centred'), seed=seed)
    return ClosedLoop(sim, GripperController(description), record=False)


# Seed 0: the old hold (no hysteresis) left HOLDING on noise after 37 s; seed 1: the gauges
# drift 0.4 N low by the end, beyond the band (the old hold left it after 86 s).
@pytest.mark.parametrize('seed', [0, 1])
def test_a_ten_minute_hold_is_left_alone(description, seed):
    loop = _loop(description, seed=seed)
    controller, sim = loop.controller, loop.sim
    loop.run(1.0)
    assert controller.set_force(level=LEVEL_MEDIUM, expected_width_m=0.03).success
    result = loop.run_until_mode((Mode.HOLDING,), 30.0)
    assert result.state.mode == Mode.HOLDING, result.state.detail
    loop.set_sample_rate(HOLD_RATE_HZ)
    true_n, measured_n, changes = [], [], []
    previous = Mode.HOLDING
    for _ in range(int(HOLD_S * HOLD_RATE_HZ)):
        state = loop.step().state
        truth = sim.truth.holding_force_n
        true_n.append(truth)
        measured_n.append(state.holding_force_n)
        if state.mode != previous:
            changes.append(f'{sim.time_s:.1f} s {previous.name} -> {state.mode.name} at true '
                           f'{truth:.3f} N, read {state.holding_force_n:.3f} N: {state.detail}')
            previous = state.mode
    true_n, measured_n = np.asarray(true_n), np.asarray(measured_n)
    in_band = np.all(np.abs(true_n - TARGET_N) <= GOAL_N)
    # No re-regulation while the true force stays inside the band (it did, below).
    assert not (in_band and changes), 'left HOLDING with the true force in the band: ' + \
        '; '.join(changes[:4])
    worst = true_n[np.argmax(np.abs(true_n - TARGET_N))]
    assert abs(worst - TARGET_N) <= GOAL_N, f'true force {worst:.3f} N held for {TARGET_N} N'
    # The test means something only if the gauges did drift while it held.
    drift_n = abs(float(np.mean(measured_n[-int(HOLD_RATE_HZ):])) - true_n[-1])
    print(f'true {true_n.min():.3f}-{true_n.max():.3f} N; read {measured_n.min():.3f}-'
          f'{measured_n.max():.3f} N; drift at the end {drift_n:.3f} N')


def test_free_fingers_read_no_holding_force(description):
    """The controller's holding force (GripperState, shown by `gripper status` beside the
    estimator's, gripper_bringup/force_reading.py): with the fingers open and free, after the
    start-up zero, it reads ~0 N at every step."""
    loop = _loop(description, seed=3)
    controller = loop.controller
    loop.run(1.5)
    assert controller.force_zero.startup_done, controller.force_zero.reference
    readings = [loop.step().state.holding_force_n for _ in range(2500)]
    assert controller.state.mode == Mode.IDLE
    worst = max(readings, key=abs)
    assert abs(worst) <= FREE_BOUND_N, f'free fingers read {worst:.3f} N'
    # And after a move to a free opening (POSITIONING at its target: only the slow drift
    # tracking of the zero runs).
    assert controller.set_opening(0.06).success
    loop.run(4.0)
    readings = [loop.step().state.holding_force_n for _ in range(2500)]
    worst = max(readings, key=abs)
    assert abs(worst) <= FREE_BOUND_N, f'free fingers at 60 mm read {worst:.3f} N'
