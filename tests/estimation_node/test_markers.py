"""gripper_estimation.markers: a contact estimate to RViz markers, without a node.

Spheres at the contact locations, arrows along the forces at 1 cm per N, in the finger frames;
DELETE for a finger out of contact, for undetermined or non-finite numbers, and for an invalid
estimate.
"""
from __future__ import annotations

import math

import pytest
from builtin_interfaces.msg import Time
from visualization_msgs.msg import Marker

from gripper_estimation.markers import (
    ARROW_M_PER_N,
    FORCE_NS,
    LOCATION_NS,
    StampRateLimiter,
    contact_markers,
    deleted_markers,
    finger_geometry,
)
from gripper_msgs.msg import ContactEstimate, FingerContact

FRAMES = ('left_gripper_finger1', 'left_gripper_finger2')
STAMP = Time(sec=12, nanosec=345)


def finger(force=(0.0, 0.0, 0.0), location=(0.0, 0.0), *, in_contact=True,
           tangential_valid=True, location_valid=True) -> FingerContact:
    message = FingerContact(in_contact=in_contact, tangential_valid=tangential_valid,
                            location_valid=location_valid)
    message.force.x, message.force.y, message.force.z = force
    message.location.x, message.location.y = location
    return message


def estimate(*fingers: FingerContact, valid: bool = True) -> ContactEstimate:
    message = ContactEstimate(fingers=list(fingers), valid=valid)
    message.header.stamp = STAMP
    return message


def by_key(array) -> dict[tuple[str, int], Marker]:
    markers = {(m.ns, m.id): m for m in array.markers}
    assert len(markers) == len(array.markers) == 4, 'always the same four markers'
    return markers


def length(marker: Marker) -> float:
    start, end = marker.points
    return math.dist((start.x, start.y, start.z), (end.x, end.y, end.z))


@pytest.mark.parametrize('force, expected_m', [
    ((0.0, 0.0, 12.0), 0.12),
    ((0.0, 0.0, 1.0), 0.01),
    ((3.0, -4.0, 12.0), 0.13),
    ((0.0, 0.0, 40.0), 0.40),
])
def test_arrow_length_is_one_centimetre_per_newton(force, expected_m):
    geometry = finger_geometry(in_contact=True, force_n=force, location_m=(0.002, -0.003),
                               tangential_valid=True, location_valid=True)
    assert geometry.arrow_length_m == pytest.approx(expected_m)
    assert ARROW_M_PER_N == 0.01
    assert geometry.arrow_start_m == (0.002, -0.003, 0.0)
    end = [s + ARROW_M_PER_N * f for s, f in zip(geometry.arrow_start_m, force, strict=True)]
    assert geometry.arrow_end_m == pytest.approx(end)


def test_undetermined_parts_are_not_drawn():
    """Tangential force not determined: the arrow is F_z only; location not determined: no
    sphere, the arrow from the face centre (the core reports undetermined values as 0)."""
    geometry = finger_geometry(in_contact=True, force_n=(5.0, 5.0, 8.0), location_m=(0.0, 0.0),
                               tangential_valid=False, location_valid=False)
    assert geometry.location_m is None
    assert geometry.arrow_start_m == (0.0, 0.0, 0.0)
    assert geometry.arrow_end_m == pytest.approx((0.0, 0.0, 0.08))


@pytest.mark.parametrize('kwargs', [
    {'in_contact': False},
    {'force_n': (math.nan, 0.0, 12.0)},
    {'location_m': (0.0, math.inf)},
], ids=['no_contact', 'nan_force', 'inf_location'])
def test_nothing_to_draw(kwargs):
    arguments = {'in_contact': True, 'force_n': (0.0, 0.0, 12.0), 'location_m': (0.0, 0.0),
                 'tangential_valid': True, 'location_valid': True} | kwargs
    assert finger_geometry(**arguments) is None


def test_markers_of_a_two_finger_grasp():
    array = contact_markers(estimate(finger((1.0, 2.0, 12.0), (0.001, 0.004)),
                                     finger((1.0, -2.0, 12.0), (-0.002, 0.0))), FRAMES,
                            lifetime_s=0.3)
    markers = by_key(array)
    for index, frame in enumerate(FRAMES, start=1):
        sphere, arrow = markers[(LOCATION_NS, index)], markers[(FORCE_NS, index)]
        for marker in (sphere, arrow):
            assert marker.header.frame_id == frame
            assert marker.header.stamp == STAMP
            assert marker.action == Marker.ADD
            assert marker.lifetime.sec == 0 and marker.lifetime.nanosec == 300_000_000
            assert marker.color.a == 1.0
        assert sphere.type == Marker.SPHERE and sphere.scale.x > 0.0
        assert arrow.type == Marker.ARROW and arrow.scale.x > 0.0 and arrow.scale.y > 0.0
        assert sphere.pose.orientation.w == arrow.pose.orientation.w == 1.0
        assert (arrow.points[0].x, arrow.points[0].y) == (sphere.pose.position.x,
                                                          sphere.pose.position.y)
        assert length(arrow) == pytest.approx(0.01 * math.sqrt(1 + 4 + 144))
    assert markers[(LOCATION_NS, 1)].pose.position.y == pytest.approx(0.004)
    assert markers[(FORCE_NS, 2)].points[1].y == pytest.approx(-0.02)


def test_one_finger_and_no_contact():
    """Finger 2 free: its markers are DELETE (a display removes what it showed)."""
    markers = by_key(contact_markers(
        estimate(finger((0.0, 0.0, 8.0), location_valid=False, tangential_valid=False),
                 finger(in_contact=False)), FRAMES))
    assert markers[(FORCE_NS, 1)].action == Marker.ADD
    assert length(markers[(FORCE_NS, 1)]) == pytest.approx(0.08)
    assert markers[(LOCATION_NS, 1)].action == Marker.DELETE
    assert markers[(LOCATION_NS, 2)].action == markers[(FORCE_NS, 2)].action == Marker.DELETE
    assert markers[(LOCATION_NS, 2)].header.frame_id == FRAMES[1]


def test_invalid_estimate_deletes_everything():
    nan = (math.nan, math.nan, math.nan)
    for array in (contact_markers(estimate(finger((0.0, 0.0, 12.0)), finger((0.0, 0.0, 12.0)),
                                           valid=False), FRAMES),
                  contact_markers(estimate(finger(nan, (math.nan, math.nan)),
                                           finger(nan, (math.nan, math.nan))), FRAMES),
                  deleted_markers(STAMP, FRAMES)):
        assert all(m.action == Marker.DELETE for m in by_key(array).values())


def test_rate_limiter_on_stamps():
    limiter = StampRateLimiter()
    stamps = [i * 0.004 for i in range(100)]          # 250 Hz for 0.4 s
    due = [s for s in stamps if limiter.due(s, 10.0)]
    assert due == pytest.approx([0.0, 0.1, 0.2, 0.3], abs=0.0041)   # one sample late at most
    assert all(b - a >= 0.1 - 1e-9 for a, b in zip(due, due[1:], strict=False))
    assert limiter.due(0.05, 10.0), 'a stamp that goes back restarts the limiter'
    assert not limiter.due(0.06, 10.0)
    limiter.reset()
    assert limiter.due(0.06, 10.0)
