"""Conversions between the contact_estimator's messages and the ROS-free estimator core.

No node, no spinning: these functions turn a ``gripper_msgs/SensorReadings`` into the arrays
:meth:`ContactEstimator.update` takes, and a :class:`ContactResult` into
``gripper_msgs/ContactEstimate`` and ``geometry_msgs/WrenchStamped`` messages.

Finger frames (one per finger, ``finger1_frame_id`` / ``finger2_frame_id``), origin at the
centre of the finger face: z normal to the face, pointing from the face into the object (so
F_z is the holding force); y along the beam, from the face centre towards the tip; x
completes a right-handed frame. Forces in N, locations in m on the face (z = 0). The wrench
is the contact force and its moment about the face centre, torque = r x F with
r = (x, y, 0) the contact location.
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Header

from gripper_description.description import BridgeParams
from gripper_estimation.estimator import ContactResult, FingerResult
from gripper_msgs.msg import ContactEstimate, FingerContact, SensorReadings


def saturation_flags(bridge: BridgeParams, bridge_voltage_v) -> np.ndarray:
    """Per gauge: True where the bridge voltage sits at the strain A/D's limit code."""
    voltage = np.asarray(bridge_voltage_v, dtype=float).reshape(-1)
    finite = np.isfinite(voltage)
    codes = bridge.codes_from_voltage(np.where(finite, voltage, 0.0))
    code_min, code_max = bridge.code_limits()
    return finite & ((codes <= code_min) | (codes >= code_max))


def sample_inputs(
    message: SensorReadings, bridge: BridgeParams
) -> tuple[np.ndarray, float | None, np.ndarray | None]:
    """(strain, opening_m or None, saturation flags or None) of one sensor sample.

    The strain array is passed on as received: the core validates length and finiteness and
    says why a sample is unusable. A non-finite opening is dropped (the opening is evidence for
    the grasp check only); saturation flags need all eight bridge voltages.
    """
    strain = np.asarray(message.strain, dtype=float).reshape(-1)
    opening_m = float(message.opening) if math.isfinite(message.opening) else None
    voltage = np.asarray(message.bridge_voltage, dtype=float).reshape(-1)
    saturated = saturation_flags(bridge, voltage) if voltage.shape == (8,) else None
    return strain, opening_m, saturated


def _fill_finger(message: FingerContact, finger: FingerResult) -> None:
    message.in_contact = bool(finger.in_contact)
    message.tangential_valid = bool(finger.tangential_valid)
    message.location_valid = bool(finger.location_valid)
    message.force.x, message.force.y, message.force.z = (float(v) for v in finger.force_n)
    message.force_stddev.x, message.force_stddev.y, message.force_stddev.z = (
        float(v) for v in finger.force_stddev_n)
    message.location.x, message.location.y = (float(v) for v in finger.location_m)
    message.location_stddev.x, message.location_stddev.y = (
        float(v) for v in finger.location_stddev_m)


def empty_estimate() -> ContactEstimate:
    """A ContactEstimate with its two fingers, for :func:`estimate_message` to fill."""
    return ContactEstimate(fingers=[FingerContact(), FingerContact()])


def estimate_message(result: ContactResult, header: Header,
                     into: ContactEstimate | None = None) -> ContactEstimate:
    """The core's result as a ContactEstimate stamped like the sensor sample it is from.

    ``into``: a ContactEstimate (with two fingers) to fill instead of a new one. A node that
    publishes one per sample keeps one: constructing it costs ~10x filling it (the generated
    constructor and sequence setter check every element), measured in README, Load and soak.
    """
    message = into if into is not None else empty_estimate()
    message.header.stamp = header.stamp
    message.header.frame_id = header.frame_id
    for finger_message, finger in zip(message.fingers, result.fingers, strict=True):
        _fill_finger(finger_message, finger)
    message.holding_force = float(result.holding_force_n)
    message.holding_force_stddev = float(result.holding_force_stddev_n)
    message.grasp = int(result.grasp)
    message.grasp_detail = result.grasp_detail
    message.method = result.method
    message.valid = bool(result.valid)
    message.invalid_reason = result.invalid_reason
    message.residual = float(result.residual)
    slip = result.slip
    message.face_load = slip.face_load_n
    message.face_load_stddev = slip.face_load_stddev_n
    message.friction_use = slip.friction_use
    message.slip = slip.slipping
    message.slip_probability = slip.probability
    return message


def invalid_estimate(header: Header, reason: str, method: str,
                     previous: ContactEstimate | None) -> ContactEstimate:
    """An estimate for a sample the core was not given (the driver flagged it faulty).

    Values are NaN; the contact flags and the grasp class are those of the previous estimate,
    as the core does for readings it refuses.
    """
    nan = math.nan
    fingers = []
    for i in range(2):
        finger = FingerContact(
            in_contact=bool(previous.fingers[i].in_contact) if previous is not None else False)
        finger.force.x = finger.force.y = finger.force.z = nan
        finger.force_stddev.x = finger.force_stddev.y = finger.force_stddev.z = nan
        finger.location.x = finger.location.y = nan
        finger.location_stddev.x = finger.location_stddev.y = nan
        fingers.append(finger)
    return ContactEstimate(
        header=Header(stamp=header.stamp, frame_id=header.frame_id),
        fingers=fingers,
        holding_force=nan,
        holding_force_stddev=nan,
        grasp=previous.grasp if previous is not None else ContactEstimate.NO_CONTACT,
        grasp_detail=f'readings invalid: {reason}',
        method=method,
        valid=False,
        invalid_reason=reason,
        residual=nan,
        face_load=nan,
        face_load_stddev=nan,
        friction_use=nan,
        slip=False,
        slip_probability=0.0,
    )


def finger_wrench(finger: FingerResult) -> tuple[np.ndarray, np.ndarray]:
    """(force, torque about the face centre) of one finger; zero out of contact.

    torque = r x F, r = (x, y, 0): (y F_z, -x F_z, x F_y - y F_x). Components the gauges do
    not determine are reported as 0 by the core and stay 0 here.
    """
    if not finger.in_contact:
        return np.zeros(3), np.zeros(3)
    force = np.nan_to_num(np.asarray(finger.force_n, dtype=float), nan=0.0, posinf=0.0,
                          neginf=0.0)
    location = np.nan_to_num(np.asarray(finger.location_m, dtype=float), nan=0.0, posinf=0.0,
                             neginf=0.0)
    r = np.array([location[0], location[1], 0.0])
    return force, np.cross(r, force)


def wrench_messages(result: ContactResult, stamp: TimeMsg, frame_ids: tuple[str, str],
                    into: list[WrenchStamped] | None = None) -> list[WrenchStamped]:
    """One WrenchStamped per finger, in that finger's frame (``into``: two to fill)."""
    messages = into if into is not None else [WrenchStamped(), WrenchStamped()]
    for message, finger, frame_id in zip(messages, result.fingers, frame_ids, strict=True):
        force, torque = finger_wrench(finger)
        message.header.stamp = stamp
        message.header.frame_id = frame_id
        message.wrench.force.x, message.wrench.force.y, message.wrench.force.z = (
            float(v) for v in force)
        message.wrench.torque.x, message.wrench.torque.y, message.wrench.torque.z = (
            float(v) for v in torque)
    return messages
