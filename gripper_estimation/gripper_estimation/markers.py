"""RViz / Foxglove markers of a contact estimate: a sphere at each contact, an arrow per force.

Two layers, as in :mod:`gripper_estimation.messages`:

- :func:`finger_geometry` is pure: from one finger's numbers (contact flag, force, location and
  their validity flags) to what to draw, or None when nothing is to be drawn;
- :func:`contact_markers` is the thin builder: a ``gripper_msgs/ContactEstimate`` to a
  ``visualization_msgs/MarkerArray`` of four markers, always the same four (namespace, id), each
  ADD or DELETE, so a display never keeps a marker of a contact that ended.

Everything is drawn in the finger frames (``finger1_frame_id`` / ``finger2_frame_id`` of the
estimator, the URDF's ``<prefix>gripper_finger1/2``): origin at the face centre, z normal to
the face into the object, y along the beam towards the tip (README "Interfaces").

- Namespace ``contact_location``, id 1 / 2: a sphere of diameter
  :data:`CONTACT_SPHERE_DIAMETER_M` at the finger's contact location (x, y, 0), drawn only when
  the finger is in contact and the gauges determine the location (``location_valid``).
- Namespace ``contact_force``, id 1 / 2: an arrow from the contact location (the face centre
  when the location is not determined) along the finger's force as reported on
  ``finger{1,2}/wrench``, with length ``|F| * ARROW_M_PER_N``, i.e. **1 cm per newton**
  (12 N of holding force is a 12 cm arrow into the object). Tangential components the gauges
  do not determine (``tangential_valid`` false) are drawn as 0. Drawn only in contact.

A marker whose numbers are not finite (an invalid estimate carries NaN) is deleted, and so are
all four for an estimate that is not ``valid``. Markers carry a ``lifetime`` so that a display
drops them by itself if the estimator stops publishing.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from gripper_msgs.msg import ContactEstimate, FingerContact

ARROW_M_PER_N = 0.01               # arrow length per newton of force: 1 cm / N
CONTACT_SPHERE_DIAMETER_M = 0.004
ARROW_SHAFT_DIAMETER_M = 0.002
ARROW_HEAD_DIAMETER_M = 0.004
LOCATION_NS = 'contact_location'
FORCE_NS = 'contact_force'
LOCATION_COLOUR = (0.1, 0.6, 1.0, 1.0)   # RGBA
FORCE_COLOUR = (1.0, 0.35, 0.0, 1.0)


@dataclass(frozen=True)
class FingerGeometry:
    """What to draw for one finger, in its frame (m): the contact point and the force arrow."""

    location_m: tuple[float, float, float] | None   # None: the location is not determined
    arrow_start_m: tuple[float, float, float]
    arrow_end_m: tuple[float, float, float]

    @property
    def arrow_length_m(self) -> float:
        return math.dist(self.arrow_start_m, self.arrow_end_m)


def finger_geometry(*, in_contact: bool, force_n: Sequence[float], location_m: Sequence[float],
                    tangential_valid: bool, location_valid: bool,
                    m_per_n: float = ARROW_M_PER_N) -> FingerGeometry | None:
    """The sphere position and the arrow of one finger, or None when nothing is to be drawn.

    ``force_n`` = (F_x, F_y, F_z) in N and ``location_m`` = (x, y) in m, both in the finger's
    frame. The arrow runs from the contact point p = (x, y, 0) (the face centre when the
    location is not determined) to p + m_per_n * F, F with its tangential components zeroed
    when they are not determined. Not in contact, or any used number not finite: None.
    """
    if not in_contact:
        return None
    fx, fy, fz = (float(v) for v in force_n)
    if not tangential_valid:
        fx = fy = 0.0
    x, y = (float(v) for v in location_m[:2]) if location_valid else (0.0, 0.0)
    if not all(math.isfinite(v) for v in (fx, fy, fz, x, y)):
        return None
    start = (x, y, 0.0)
    end = (x + m_per_n * fx, y + m_per_n * fy, m_per_n * fz)
    return FingerGeometry(location_m=start if location_valid else None, arrow_start_m=start,
                          arrow_end_m=end)


def _colour(rgba: tuple[float, float, float, float]) -> ColorRGBA:
    return ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _duration(seconds: float) -> Duration:
    whole = math.floor(seconds)
    return Duration(sec=int(whole), nanosec=int(round((seconds - whole) * 1e9)) % 10**9)


def _marker(namespace: str, finger: int, stamp: Time, frame_id: str) -> Marker:
    return Marker(header=Header(stamp=stamp, frame_id=frame_id), ns=namespace, id=finger,
                  action=Marker.DELETE)


def finger_markers(finger: FingerContact, index: int, stamp: Time, frame_id: str, *,
                   valid: bool = True, lifetime_s: float = 1.0,
                   m_per_n: float = ARROW_M_PER_N) -> tuple[Marker, Marker]:
    """(sphere, arrow) of finger ``index`` (1 or 2), each ADD or DELETE."""
    sphere = _marker(LOCATION_NS, index, stamp, frame_id)
    arrow = _marker(FORCE_NS, index, stamp, frame_id)
    geometry = finger_geometry(
        in_contact=finger.in_contact,
        force_n=(finger.force.x, finger.force.y, finger.force.z),
        location_m=(finger.location.x, finger.location.y),
        tangential_valid=finger.tangential_valid, location_valid=finger.location_valid,
        m_per_n=m_per_n) if valid else None
    if geometry is None:
        return sphere, arrow
    lifetime = _duration(lifetime_s)
    if geometry.location_m is not None:
        sphere.action, sphere.type, sphere.lifetime = Marker.ADD, Marker.SPHERE, lifetime
        sphere.pose.position = Point(x=geometry.location_m[0], y=geometry.location_m[1], z=0.0)
        sphere.pose.orientation.w = 1.0
        sphere.scale.x = sphere.scale.y = sphere.scale.z = CONTACT_SPHERE_DIAMETER_M
        sphere.color = _colour(LOCATION_COLOUR)
    arrow.action, arrow.type, arrow.lifetime = Marker.ADD, Marker.ARROW, lifetime
    arrow.pose.orientation.w = 1.0
    # With two points an ARROW's scale is (shaft diameter, head diameter, head length; 0 =
    # RViz's default), and it runs from points[0] to points[1].
    arrow.points = [Point(x=v[0], y=v[1], z=v[2])
                    for v in (geometry.arrow_start_m, geometry.arrow_end_m)]
    arrow.scale.x, arrow.scale.y, arrow.scale.z = (ARROW_SHAFT_DIAMETER_M,
                                                   ARROW_HEAD_DIAMETER_M, 0.0)
    arrow.color = _colour(FORCE_COLOUR)
    return sphere, arrow


def contact_markers(estimate: ContactEstimate, frame_ids: tuple[str, str], *,
                    lifetime_s: float = 1.0, m_per_n: float = ARROW_M_PER_N) -> MarkerArray:
    """The four markers of ``estimate`` (sphere and arrow per finger), stamped like it."""
    markers = []
    for index, (finger, frame_id) in enumerate(zip(estimate.fingers, frame_ids, strict=True),
                                               start=1):
        markers.extend(finger_markers(finger, index, estimate.header.stamp, frame_id,
                                      valid=estimate.valid, lifetime_s=lifetime_s,
                                      m_per_n=m_per_n))
    return MarkerArray(markers=markers)


def deleted_markers(stamp: Time, frame_ids: tuple[str, str]) -> MarkerArray:
    """The same four markers, all DELETE (markers turned off)."""
    return MarkerArray(markers=[_marker(namespace, index, stamp, frame_id)
                                for index, frame_id in enumerate(frame_ids, start=1)
                                for namespace in (LOCATION_NS, FORCE_NS)])


class StampRateLimiter:
    """At most ``rate_hz`` on the samples' own stamps: :meth:`due` says whether to publish.

    Judged on stamps, not on the wall clock, so a loaded machine that delivers samples late
    does not change which ones are drawn. A stamp that goes back (a restarted driver) restarts
    the limiter.
    """

    def __init__(self) -> None:
        self._last_s: float | None = None

    def due(self, stamp_s: float, rate_hz: float) -> bool:
        """True (and the period restarts) when ``stamp_s`` is 1 / rate_hz past the last one."""
        last_s = self._last_s
        if last_s is not None and last_s <= stamp_s < last_s + 1.0 / rate_hz:
            return False
        self._last_s = stamp_s
        return True

    def reset(self) -> None:
        self._last_s = None
