"""The grasp a new user tried on `gripper up`, on the serial path, judged on the device's truth.

virtual_device (the bolted 3 cm object, fingers at 36 mm) + serial driver + estimator +
controller as processes. The sequence: set_opening(0.03) onto the object, then set_force at
MEDIUM (12 N) with the width 0.03, then a hold; twice. The true finger force comes from the
virtual device's status, never from the controller's own estimate: within max(0.3 N, 3 %) of
12 N for the whole hold, with the controller HOLDING throughout.
"""
from __future__ import annotations

import time

import pytest

from gripper_msgs.msg import GripperState
from gripper_msgs.srv import SetForce
from support.processes import wait_until
from support.reliability import watched_serial_suite
from support.suite import VirtualDevice

pytestmark = pytest.mark.system

TARGET_N = 12.0
GOAL_N = max(0.3, 0.03 * TARGET_N)
HOLD_S = 10.0
# A grasp from touching may re-grasp (open until free, close at contact speed: up to ~10 s);
# the controller's own grasp timeout is 30 s.
GRASP_TIMEOUT_S = 40.0


@pytest.fixture
def serial_suite(ros, launch, safety_monitor):
    device, _, gripper = watched_serial_suite(ros, launch, safety_monitor, '--scenario',
                                              'centred', '--initial-opening', '0.036')
    return device, gripper


def _hold_true_forces(device: VirtualDevice, seconds: float) -> list[float]:
    forces, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        forces.append(device.status()['finger_force_n'])
        time.sleep(0.1)
    return forces


def test_set_opening_onto_the_object_then_set_force_twice(serial_suite):
    device, gripper = serial_suite
    for attempt in (1, 2):
        reply = gripper.set_opening(0.03)
        assert reply.success, reply.message
        wait_until(lambda: gripper.mode() != GripperState.POSITIONING or
                   gripper.state.latest().at_target, 10.0,
                   f'the move onto the object to end ({gripper.describe()})')
        time.sleep(0.5)
        # set_force MEDIUM with the width 0.03 until HOLDING; asked again if a stale-data
        # FAULT ended it (seen with one core busy: the serial stream paused 0.5 s)
        gripper.grasp(device, SetForce.Request.MEDIUM, timeout_s=GRASP_TIMEOUT_S)
        gripper.state.clear()
        held = _hold_true_forces(device, HOLD_S)
        modes = {message.mode for message in gripper.state.snapshot()}
        assert modes == {GripperState.HOLDING}, f'attempt {attempt}: left HOLDING during the ' \
            f'hold: {sorted(modes)} ({gripper.describe()})'
        worst = max(held, key=lambda force: abs(force - TARGET_N))
        assert abs(worst - TARGET_N) <= GOAL_N, f'attempt {attempt}: true force {worst:.2f} N ' \
            f'during the hold (goal {TARGET_N} +/- {GOAL_N:.2f} N)'
        reply = gripper.set_opening(0.036)
        assert reply.success, reply.message
        gripper.move_to(device, 0.036, tolerance_m=1e-3)
