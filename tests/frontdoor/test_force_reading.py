"""The ``holding force`` line of ``gripper status`` (gripper_bringup.force_reading)."""
from __future__ import annotations

import math

from gripper_bringup.force_reading import holding_force_line
from gripper_msgs.msg import ContactEstimate, GripperState


def _contact(forces_n, stddevs_n, in_contact=(False, False), holding_n=0.0,
             holding_stddev_n=0.0, valid=True, reason=''):
    message = ContactEstimate(valid=valid, invalid_reason=reason, holding_force=holding_n,
                              holding_force_stddev=holding_stddev_n)
    for finger, force, stddev, touching in zip(message.fingers, forces_n, stddevs_n,
                                               in_contact, strict=True):
        finger.force.z, finger.force_stddev.z, finger.in_contact = force, stddev, touching
    return message


def _state(holding_n=0.55, target_n=math.nan):
    return GripperState(mode=GripperState.IDLE, holding_force=holding_n, target_force=target_n)


def test_free_fingers_within_two_sigma_read_zero():
    line = holding_force_line([_contact((0.03, -0.05), (0.04, 0.05))], _state(),
                              'tared at t=12.000 s')
    assert line.startswith('holding force: none, fingers free (')
    assert 'f1 +0.03 +/- 0.08 N, f2 -0.05 +/- 0.10 N: zero within 2 sigma' in line
    assert 'tared at t=12.000 s' in line and 'controller reads 0.55 N' in line


def test_a_free_finger_beyond_two_sigma_says_why_and_what_to_do():
    line = holding_force_line([_contact((0.03, 0.55), (0.04, 0.05))], _state(),
                              'not tared')
    assert 'f2 read beyond 2 sigma of zero with no contact' in line
    assert 'f1 read' not in line and 'not tared' in line and '`gripper tare`' in line


def test_in_contact_the_estimators_holding_force_with_two_sigma():
    line = holding_force_line([_contact((12.1, 11.9), (0.1, 0.1), (True, True), 12.0, 0.07)],
                              _state(11.98, 12.0), None)
    assert line == ('holding force: 12.00 +/- 0.14 N (2 sigma, estimator); controller reads '
                    '11.98 N, target 12.00 N')


def test_an_invalid_estimate_or_none_falls_back_and_says_so():
    invalid = holding_force_line([_contact((0, 0), (0, 0), valid=False, reason='gauge 3 open')],
                                 _state(), None)
    assert invalid.startswith('holding force: no valid estimate (gauge 3 open)')
    assert holding_force_line([], _state(0.55), None) == \
        "holding force: 0.55 N (the controller's; no estimate on contact)"
    assert holding_force_line([], None, None).startswith('holding force: unknown')


def test_free_fingers_are_judged_on_the_mean_of_the_readings():
    """One noisy reading beyond 2 sigma does not call a zero off; a steady offset does."""
    noisy = [_contact((0.12 * (-1) ** k, 0.0), (0.05, 0.05)) for k in range(20)]
    assert 'zero within 2 sigma' in holding_force_line(noisy, _state(), None)
    offset = [_contact((0.12, 0.0), (0.05, 0.05)) for _ in range(20)]
    assert 'f1 read beyond 2 sigma' in holding_force_line(offset, _state(), None)
