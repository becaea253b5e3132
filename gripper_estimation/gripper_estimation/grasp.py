"""Grasp classification (report Fig. 2B) with a detail a person can act on.

ROS-free. A *proper* grasp has both fingers in contact near the face centre with negligible
tangential force; improper grasps include contact near an edge or corner, a tilted object
(large F_x or F_y) and, as evidence, an opening that does not match the known object width.
Contact on one finger only is its own class. The numeric values match gripper_msgs/ContactEstimate.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from gripper_estimation.inverse import FaceExtent


class GraspClass(enum.IntEnum):
    NO_CONTACT = 0
    ONE_FINGER = 1
    PROPER = 2
    IMPROPER = 3


@dataclass(frozen=True)
class GraspConfig:
    """Thresholds of the grasp check.

    ``edge_margin_m``: a contact closer than this to a face edge is improper;
    ``tangential_fraction``: |(F_x, F_y)| above this fraction of F_z (and above
    ``min_tangential_n``) means a tilted object, provided the estimator found the tangential
    force significant (:class:`FingerContactView`); ``min_holding_force_n``: below it the grasp
    is not secure; ``object_width_m`` with ``opening_tolerance_m``: optional opening check;
    ``friction_coefficient``: a tangential force beyond the friction cone |F_t| <= mu F_z is
    implausible for a held object (it would slide, or a load the model lacks is read as one)
    and never PROPER, whatever its significance; ``location_confidence_k``: a location the
    estimator could not determine (its ``location_valid`` False) still counts as away from
    every edge when the box of this many of its standard deviations around it lies inside the
    face less the edge margin (:func:`confidently_inside`); otherwise it is "not determined".
    """

    edge_margin_m: float = 0.003
    tangential_fraction: float = 0.1
    min_tangential_n: float = 1.0
    min_holding_force_n: float = 1.0
    object_width_m: float | None = None
    opening_tolerance_m: float = 0.002
    friction_coefficient: float = 0.5
    location_confidence_k: float = 1.0

    def check(self) -> str | None:
        for name in (
            'edge_margin_m',
            'tangential_fraction',
            'min_tangential_n',
            'min_holding_force_n',
            'opening_tolerance_m',
            'friction_coefficient',
            'location_confidence_k',
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                return f'{name}={value} must be finite and >= 0'
        return None


@dataclass(frozen=True)
class FingerContactView:
    """What the grasp check needs of one finger. ``location_m`` is (x, y), (0, 0) = face centre.

    ``tangential_significant``: the estimator's significance test on the tangential force
    (its ML estimate differs from zero by more than k of its own standard deviations); False
    means any reported tangential force is within the noise and the object is not tilted;
    None: no test, the magnitude alone decides. ``location_stddev_m``: the location's (x, y)
    standard deviations, which let an undetermined location still place the contact away from
    the edges (None: an undetermined location decides nothing).
    """

    in_contact: bool
    force_n: np.ndarray
    location_m: np.ndarray
    location_valid: bool
    tangential_valid: bool
    tangential_significant: bool | None = None
    location_stddev_m: np.ndarray | None = None


def edge_report(face: FaceExtent, location_m) -> tuple[float, str]:
    """Distance (m, negative = beyond the edge) from a face-centred (x, y) to the nearest edge."""
    x, y = float(location_m[0]), float(location_m[1])
    edges = [
        (0.5 * face.length_m - y, 'top'),
        (0.5 * face.length_m + y, 'bottom'),
        (0.5 * face.width_m - x, '+x side'),
        (0.5 * face.width_m + x, '-x side'),
    ]
    return min(edges)


def confidently_inside(face: FaceExtent, location_m, stddev_m, margin_m: float,
                       k: float) -> bool:
    """Whether the box of ``k`` standard deviations ``stddev_m`` (x, y) around a face-centred
    ``location_m`` lies inside the face less ``margin_m`` on every side: the contact is then
    away from every edge, however undetermined its exact place."""
    if stddev_m is None:
        return False
    half = np.array([0.5 * face.width_m, 0.5 * face.length_m]) - margin_m
    reach = np.abs(np.asarray(location_m, dtype=float)) + k * np.asarray(stddev_m, dtype=float)
    return bool(np.all(reach <= half))


def friction_cone_problems(fingers, friction_coefficient: float) -> list[str]:
    """Each finger whose estimated tangential force lies outside its friction cone
    |(F_x, F_y)| <= mu F_z, with by how much (plausibility: a held object cannot carry it)."""
    problems = []
    for i, finger in enumerate(fingers):
        if not finger.tangential_valid:
            continue
        fx, fy, fz = (float(v) for v in finger.force_n)
        tangential_n, cone_n = math.hypot(fx, fy), friction_coefficient * max(fz, 0.0)
        if tangential_n > cone_n:
            problems.append(f'finger {i + 1} tangential force {tangential_n:.1f} N beyond its '
                            f'friction cone ({friction_coefficient:g} x {fz:.1f} N) by '
                            f'{tangential_n - cone_n:.1f} N')
    return problems


def classify_grasp(
    fingers: tuple[FingerContactView, FingerContactView],
    face: FaceExtent,
    config: GraspConfig,
    holding_force_n: float,
    opening_m: float | None = None,
) -> tuple[GraspClass, str]:
    """Grasp class and a detail string, e.g. "finger 2 contact 4 mm from the top edge"."""
    touching = [i for i in range(2) if fingers[i].in_contact]
    if not touching:
        return GraspClass.NO_CONTACT, 'no finger in contact'
    if len(touching) == 1:
        i = touching[0]
        return GraspClass.ONE_FINGER, (
            f'only finger {i + 1} in contact (F_z {fingers[i].force_n[2]:.1f} N): '
            'close further or re-centre the object'
        )
    problems: list[str] = []
    if holding_force_n < config.min_holding_force_n:
        problems.append(
            f'holding force {holding_force_n:.1f} N below {config.min_holding_force_n:.1f} N'
        )
    for i, finger in enumerate(fingers):
        if not finger.location_valid:
            if not confidently_inside(face, finger.location_m, finger.location_stddev_m,
                                      config.edge_margin_m, config.location_confidence_k):
                problems.append(f'finger {i + 1} contact location not determined')
            continue
        distance_m, edge = edge_report(face, finger.location_m)
        if distance_m < 0.0:
            problems.append(
                f'finger {i + 1} contact {-distance_m * 1e3:.0f} mm beyond the {edge} edge'
            )
        elif distance_m < config.edge_margin_m:
            problems.append(
                f'finger {i + 1} contact {distance_m * 1e3:.0f} mm from the {edge} edge'
            )
    problems += friction_cone_problems(fingers, config.friction_coefficient)
    force = fingers[0].force_n
    if fingers[0].tangential_valid and fingers[0].tangential_significant is not False:
        tangential_n = float(math.hypot(force[0], force[1]))
        limit_n = max(config.tangential_fraction * holding_force_n, config.min_tangential_n)
        if tangential_n > limit_n:
            problems.append(f'tangential force {tangential_n:.1f} N: object tilted')
    if config.object_width_m is not None and opening_m is not None and math.isfinite(opening_m):
        error_m = opening_m - config.object_width_m
        if abs(error_m) > config.opening_tolerance_m:
            problems.append(
                f'opening {opening_m * 1e3:.1f} mm differs from the object width '
                f'{config.object_width_m * 1e3:.1f} mm by {error_m * 1e3:+.1f} mm'
            )
    if problems:
        return GraspClass.IMPROPER, '; '.join(problems)
    return GraspClass.PROPER, f'both fingers near the face centre, holding {holding_force_n:.1f} N'
