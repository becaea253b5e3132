"""The slip reflex on the running suite: set_force with slip_reflex ON over the service.

virtual_device (scenario ``pulled``: a centred 3 cm object, friction 0.4, pulled along the
faces from 20 s of the device's time by a load ramping at 1 N/s to 8 N) + serial driver +
estimator + controller as processes. A 5 N grasp carries 4 N: without a firmer grip the object
slides out at about 24 s. Judged on the device's truth (its status: the slide, the load, the
object lost or not) and on what the suite says on ``state`` and ``contact``.
"""
from __future__ import annotations

import pytest

from gripper_msgs.msg import ContactEstimate, GripperState
from gripper_msgs.srv import SetForce
from support.processes import wait_until
from support.reliability import watched_serial_suite

pytestmark = pytest.mark.system

LOAD_FULL_S = 28.0 + 2.0      # the device's time by which the load is 8 N, and a margin


def test_a_pulled_object_is_kept_by_the_reflex(ros, launch, safety_monitor):
    device, _, gripper = watched_serial_suite(ros, launch, safety_monitor, '--scenario',
                                              'pulled', '--initial-opening', '0.036')
    contact = ros.subscribe(ContactEstimate, '/contact')
    reply = ros.call(SetForce, '/set_force', SetForce.Request(
        force=5.0, level=SetForce.Request.CUSTOM, expected_width=0.03,
        slip_reflex=SetForce.Request.REFLEX_ON))
    assert reply.success and 'slip reflex on' in reply.message, reply.message
    wait_until(lambda: device.status()['time_s'] > LOAD_FULL_S, 60.0,
               f'the device past {LOAD_FULL_S} s ({gripper.describe()})')
    status = device.status()
    assert status['face_load_n'] == pytest.approx(8.0)
    assert status['object_lost'] == 0.0, f'lost the object ({gripper.describe()})'
    assert abs(status['slide_m']) < 2e-3, f"slid {status['slide_m'] * 1e3:.2f} mm"
    assert status['finger_force_n'] > 10.0, 'held 8 N of load with more than 8 / 0.8 N'
    state = gripper.state.latest()
    assert state.slip_reflex and state.slip_reflex_steps >= 1, gripper.describe()
    assert state.target_force <= 40.0
    assert state.mode in (GripperState.HOLDING, GripperState.FORCE_CONTROL)
    assert 'slip reflex step' in state.detail
    assert any(m.slip for m in contact.snapshot()), 'the estimator reported slip'
