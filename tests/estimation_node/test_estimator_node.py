"""System tests of the contact_estimator node: real processes over real DDS.

Sensor samples are computed independently of the estimator, from the forward beam model
(gripper_estimation.beam.gripper_strains) with known forces and locations, and published on
``sensors`` from the test process at about 400 Hz; the estimator runs as the installed
``estimator`` executable. Every test uses its own namespace so processes never see each other.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from gripper_common.reasons import parse_coded
from gripper_description.description import GripperDescription
from gripper_estimation.beam import BeamSections, gripper_strains
from gripper_estimation.tare import TareEvidence, TareRefusal
from gripper_msgs.msg import ContactEstimate, SensorReadings
from support.processes import ManagedProcess, executable, wait_until

pytestmark = pytest.mark.system

DESCRIPTION = GripperDescription.default()
SECTIONS = BeamSections.from_params(DESCRIPTION.beam)
CENTRE_Y_M = DESCRIPTION.beam.face_centre_y_m
NOISE = 0.05e-6  # gauge noise of the published samples, a quarter of the estimator's 0.2e-6
RATE_HZ = 250.0
RELIABLE = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
RNG = np.random.default_rng(20240607)


def contact_case(force1, loc1, force2=None, loc2=None, touching=(True, True)):
    """Forces (own finger frames) and beam locations (d_x, d_y) of both fingers.

    With both fingers on a held object finger 2 sees (F_x, -F_y, F_z) of finger 1 (SPEC §6).
    """
    force1 = np.asarray(force1, dtype=float)
    force2 = np.array([force1[0], -force1[1], force1[2]]) if force2 is None else force2
    loc2 = loc1 if loc2 is None else loc2
    forces = np.array([force1 if touching[0] else np.zeros(3),
                       np.asarray(force2, dtype=float) if touching[1] else np.zeros(3)])
    return forces, np.array([loc1, loc2], dtype=float), tuple(touching)


CASES = {
    'proper_centred_12N': (contact_case((0.0, 0.0, 12.0), (0.0, CENTRE_Y_M)),
                           ContactEstimate.PROPER, ''),
    'off_centre_near_top_edge': (
        contact_case((0.0, 0.0, 20.0), (0.002, CENTRE_Y_M + 0.014), loc2=(-0.001, 0.030)),
        ContactEstimate.IMPROPER, 'top edge'),
    'one_finger': (contact_case((0.0, 0.0, 8.0), (0.0, CENTRE_Y_M), touching=(True, False)),
                   ContactEstimate.ONE_FINGER, 'only finger 1'),
    'no_contact': (contact_case((0.0, 0.0, 0.0), (0.0, CENTRE_Y_M), touching=(False, False)),
                   ContactEstimate.NO_CONTACT, ''),
    'tilted_object': (contact_case((2.0, 2.5, 14.0), (0.001, 0.027), loc2=(0.0, 0.022)),
                      ContactEstimate.IMPROPER, 'tilted'),
}


def strains_of(case, offsets=None) -> np.ndarray:
    forces, locations, _ = case
    strain = gripper_strains(SECTIONS, forces, locations)
    return strain if offsets is None else strain + offsets


class Stream:
    """Publishes SensorReadings on one namespace's ``sensors``, each with a unique stamp."""

    def __init__(self, ros, namespace: str) -> None:
        self.publisher = ros.publisher(SensorReadings, f'{namespace}/sensors',
                                       qos_profile_sensor_data)
        self._stamp_ns = time.time_ns()
        self._sequence = 0

    def wait_matched(self, timeout_s: float = 15.0) -> None:
        wait_until(lambda: self.publisher.get_subscription_count() > 0, timeout_s,
                   'the estimator to subscribe to sensors')

    def send(self, strain, count: int, noise: float = NOISE, fault: bool = False,
             fault_reason: str = '', opening_m: float = 0.04) -> list[int]:
        """Publish ``count`` samples at RATE_HZ; return their stamps (ns)."""
        stamps = []
        period_s = 1.0 / RATE_HZ
        next_s = time.monotonic()
        for _ in range(count):
            self._stamp_ns += int(period_s * 1e9)
            message = SensorReadings(opening=opening_m, fault=fault, fault_reason=fault_reason,
                                     sequence=self._sequence)
            message.header.frame_id = 'gripper'
            message.header.stamp = TimeMsg(sec=self._stamp_ns // 10**9,
                                           nanosec=self._stamp_ns % 10**9)
            sample = np.asarray(strain, dtype=float)
            if noise > 0.0:
                sample = sample + RNG.normal(0.0, noise, 8)
            message.strain = [float(v) for v in sample]
            self.publisher.publish(message)
            stamps.append(self._stamp_ns)
            self._sequence += 1
            next_s += period_s
            time.sleep(max(0.0, next_s - time.monotonic()))
        return stamps


def call_tare(ros, stream, service: str, strain, opening_m: float = 0.04, attempts: int = 5):
    """Call ``service`` as a client would: on ``too_few_readings`` ("retry shortly": readings
    lost on a loaded machine) send 100 more of ``strain`` and call again."""
    for _ in range(attempts):
        reply = ros.call(Trigger, service, Trigger.Request())
        code = parse_coded(reply.message, TareEvidence, TareRefusal)[0]
        if reply.success or code is not TareRefusal.TOO_FEW_READINGS:
            return reply
        stream.send(strain, 100, opening_m=opening_m)
    return reply


def stamp_ns(message) -> int:
    return message.header.stamp.sec * 10**9 + message.header.stamp.nanosec


def estimates_for(collector, stamps, timeout_s: float = 10.0, minimum: int = 1) -> list:
    """The estimates stamped with ``stamps`` (waits until at least ``minimum`` arrived)."""
    wanted = set(stamps)

    def found():
        hits = [m for m in collector.snapshot() if stamp_ns(m) in wanted]
        return hits if len(hits) >= minimum else None
    return wait_until(found, timeout_s, f'{minimum} contact estimates of the published samples')


def last_estimate_for(collector, stamps, timeout_s: float = 10.0):
    """The estimate of the last published sample (reliable: it arrives)."""
    return estimates_for(collector, stamps[-1:], timeout_s)[-1]


def within(value, expected, stddev, slack):
    return abs(value - expected) <= 4.0 * stddev + slack


def check_estimate(estimate, case, grasp, detail) -> None:
    forces, locations, touching = case
    assert estimate.valid, estimate.invalid_reason
    assert estimate.grasp == grasp, estimate.grasp_detail
    assert detail in estimate.grasp_detail
    assert estimate.method == 'model'
    for i, finger in enumerate(estimate.fingers):
        assert finger.in_contact == touching[i], f'finger {i + 1}: {estimate.grasp_detail}'
        if not touching[i]:
            continue
        force, sd = finger.force, finger.force_stddev
        assert within(force.z, forces[i][2], sd.z, 0.05), (i, force, sd)
        if all(touching):
            assert finger.tangential_valid and finger.location_valid, f'finger {i + 1}'
        if finger.tangential_valid:
            assert within(force.x, forces[i][0], sd.x, 0.05), (i, force, sd)
            assert within(force.y, forces[i][1], sd.y, 0.05), (i, force, sd)
        if finger.location_valid:
            location, lsd = finger.location, finger.location_stddev
            assert within(location.x, locations[i][0], lsd.x, 2e-4), (i, location, lsd)
            assert within(location.y, locations[i][1] - CENTRE_Y_M, lsd.y, 2e-4), (i, location,
                                                                                 lsd)
    touching_fz = [forces[i][2] for i in range(2) if touching[i]]
    if touching_fz:
        assert within(estimate.holding_force, float(np.mean(touching_fz)),
                      estimate.holding_force_stddev, 0.05)


def start_estimator(launch, ros, namespace: str, *parameters: str):
    args = ['--ros-args', '-r', f'__ns:={namespace}']
    for parameter in parameters:
        args += ['-p', parameter]
    process = launch('estimator', *args, label=f'estimator{namespace.replace("/", "_")}')
    ros.wait_ready(process, nodes=[f'{namespace}/contact_estimator'],
                   topics=[f'{namespace}/contact'], services=[f'{namespace}/tare'])
    return process


# A shared estimator for the tests that leave no lasting state behind -------------------------
SHARED_NS = '/est_shared'


@pytest.fixture(scope='module')
def shared(ros, tmp_path_factory):
    process = ManagedProcess(
        'estimator_shared', [executable('estimator'), '--ros-args', '-r', f'__ns:={SHARED_NS}'],
        log_dir=tmp_path_factory.mktemp('estimator_shared'))
    try:
        ros.wait_ready(process, nodes=[f'{SHARED_NS}/contact_estimator'],
                       topics=[f'{SHARED_NS}/contact'])
        stream = Stream(ros, SHARED_NS)
        stream.wait_matched()
        contact = ros.subscribe(ContactEstimate, f'{SHARED_NS}/contact', RELIABLE)
        wait_until(lambda: ros.node.count_publishers(f'{SHARED_NS}/contact') > 0, 10.0,
                   'the contact publisher')
        yield process, stream, contact
    finally:
        process.stop()


@pytest.fixture
def shared_estimator(shared, request):
    process, stream, contact = shared
    request.node.gripper_processes = [process]  # its log goes into a failing test's report
    assert process.alive(), process.log()[-3000:]
    # Open the gripper between tests: the core averages the location over the whole contact,
    # so a new contact must start from no contact (a contact that moves is smeared).
    released = last_estimate_for(contact, stream.send(np.zeros(8), 30))
    assert not any(f.in_contact for f in released.fingers), released.grasp_detail
    return stream, contact


@pytest.mark.parametrize('name', list(CASES))
def test_contact_from_forward_model(shared_estimator, name):
    stream, contact = shared_estimator
    case, grasp, detail = CASES[name]
    stamps = stream.send(strains_of(case), 160)
    estimates = estimates_for(contact, stamps, minimum=40)
    assert all(e.header.frame_id == 'gripper' for e in estimates)
    settled = [e for e in estimates if stamp_ns(e) >= stamps[60]]
    assert settled, 'no estimate of the settled part of the stream'
    for estimate in settled[-20:]:
        check_estimate(estimate, case, grasp, detail)


def test_invalid_samples_reported_and_recovered(shared_estimator, ros):
    stream, contact = shared_estimator
    diagnostics = ros.subscribe(DiagnosticArray, '/diagnostics', RELIABLE)
    case, grasp, detail = CASES['proper_centred_12N']
    good = strains_of(case)
    check_estimate(last_estimate_for(contact, stream.send(good, 80)), case, grasp, detail)

    nan_strain = good.copy()
    nan_strain[2] = math.nan
    for estimate in estimates_for(contact, stream.send(nan_strain, 20, noise=0.0), minimum=5):
        assert not estimate.valid and 'gauge 3 reads nan' in estimate.invalid_reason
        assert math.isnan(estimate.holding_force)
    inf_strain = good.copy()
    inf_strain[6] = math.inf
    estimate = last_estimate_for(contact, stream.send(inf_strain, 5, noise=0.0))
    assert not estimate.valid and 'gauge 7' in estimate.invalid_reason

    faulty = stream.send(good, 20, fault=True, fault_reason='link lost: test unplugged')
    for estimate in estimates_for(contact, faulty, minimum=5):
        assert not estimate.valid
        assert 'link lost: test unplugged' in estimate.invalid_reason
        assert estimate.grasp == grasp  # the last known grasp, as the core does

    check_estimate(last_estimate_for(contact, stream.send(good, 60)), case, grasp, detail)

    name = f'{SHARED_NS}/contact_estimator: estimator'

    def report():
        for array in reversed(diagnostics.snapshot()):
            for status in array.status:
                values = {kv.key: kv.value for kv in status.values}
                if status.name == name and int(values.get('invalid_count', 0)) >= 10 and \
                        'link lost' in values.get('last_invalid_reason', ''):
                    return values
        return None
    values = wait_until(report, 5.0, f'a diagnostics status {name!r} counting the invalid data')
    assert 'link lost' in values['last_invalid_reason']
    for key in ('input_rate_hz', 'estimate_rate_hz', 'residual', 'tare_state', 'drift_gauge_1',
                'drift_gauge_8'):
        assert key in values, key


def test_wrench_topics_carry_finger_forces(shared_estimator, ros):
    stream, contact = shared_estimator
    wrenches = [ros.subscribe(WrenchStamped, f'{SHARED_NS}/finger{i}/wrench') for i in (1, 2)]
    wait_until(lambda: all(ros.node.count_publishers(f'{SHARED_NS}/finger{i}/wrench')
                           for i in (1, 2)), 10.0, 'the wrench publishers')
    case, grasp, detail = CASES['tilted_object']
    stamps = stream.send(strains_of(case), 160)
    estimate = last_estimate_for(contact, stamps)
    check_estimate(estimate, case, grasp, detail)
    settled = set(stamps[60:])
    forces, _, _ = case
    for i, collector in enumerate(wrenches):
        message = collector.wait_for(lambda m: stamp_ns(m) in settled, 5.0,
                                     f'finger{i + 1}/wrench of the stream')
        assert message.header.frame_id == f'gripper_finger{i + 1}'
        finger = estimate.fingers[i]
        force = message.wrench.force
        for axis, sd in zip('xyz', (finger.force_stddev.x, finger.force_stddev.y,
                                    finger.force_stddev.z), strict=True):
            assert within(getattr(force, axis), forces[i]['xyz'.index(axis)], sd, 0.05), axis
        # torque = r x F about the face centre, r on the face (z = 0)
        r = np.array([finger.location.x, finger.location.y, 0.0])
        expected = np.cross(r, [force.x, force.y, force.z])
        torque = message.wrench.torque
        np.testing.assert_allclose([torque.x, torque.y, torque.z], expected, atol=0.01)
        assert torque.x == pytest.approx(finger.location.y * force.z, abs=0.01)


def _markers_by_key(array: MarkerArray) -> dict[tuple[str, int], Marker]:
    return {(m.ns, m.id): m for m in array.markers}


def _arrow_length_m(marker: Marker) -> float:
    start, end = marker.points
    return math.dist((start.x, start.y, start.z), (end.x, end.y, end.z))


def _marker_arrays_of(collector, stamps, what: str, timeout_s: float = 10.0):
    """The contact_markers arrays stamped with one of ``stamps`` (waits for one)."""
    wanted = set(stamps)

    def found():
        hits = [a for a in collector.snapshot() if a.markers and
                stamp_ns(a.markers[0]) in wanted]
        return hits or None
    return wait_until(found, timeout_s, what)


def _check_marker_spacing(collector, min_period_s: float) -> None:
    """Judged on the stamps: no two arrays closer than the marker period."""
    stamps = sorted({stamp_ns(a.markers[0]) for a in collector.snapshot() if a.markers})
    assert len(stamps) >= 2, stamps
    gaps_s = [(b - a) * 1e-9 for a, b in zip(stamps, stamps[1:], strict=False)]
    assert min(gaps_s) >= min_period_s - 1e-6, gaps_s


def test_contact_markers_follow_the_force(shared_estimator, ros):
    """contact_markers: a sphere at each contact and an arrow 1 cm per N along each force,
    in the finger frames, at most 10 per second on the stamps; all DELETE once released."""
    stream, contact = shared_estimator
    markers = ros.subscribe(MarkerArray, f'{SHARED_NS}/contact_markers', RELIABLE)
    wait_until(lambda: ros.node.count_publishers(f'{SHARED_NS}/contact_markers') > 0, 10.0,
               'the contact_markers publisher')
    lengths_m = {}
    for force_n in (6.0, 18.0):
        case = contact_case((0.0, 0.0, force_n), (0.0005, CENTRE_Y_M + 0.003))
        stamps = stream.send(strains_of(case), 160)
        last_estimate_for(contact, stamps)
        array = _marker_arrays_of(markers, stamps[80:], f'markers of the {force_n} N grasp')[-1]
        by_key = _markers_by_key(array)
        assert len(by_key) == 4, array
        for index in (1, 2):
            sphere, arrow = by_key[('contact_location', index)], by_key[('contact_force', index)]
            for marker in (sphere, arrow):
                assert marker.header.frame_id == f'gripper_finger{index}'
                assert marker.action == Marker.ADD, marker
            assert sphere.type == Marker.SPHERE and arrow.type == Marker.ARROW
            assert sphere.pose.position.x == pytest.approx(0.0005, abs=5e-4)
            assert sphere.pose.position.y == pytest.approx(0.003, abs=5e-4)
            assert arrow.points[1].z - arrow.points[0].z == pytest.approx(0.01 * force_n,
                                                                          abs=0.002)
            lengths_m[(force_n, index)] = _arrow_length_m(arrow)
    for index in (1, 2):
        assert lengths_m[(18.0, index)] / lengths_m[(6.0, index)] == pytest.approx(3.0,
                                                                                   rel=0.05)
    _check_marker_spacing(markers, 0.1)

    stamps = stream.send(np.zeros(8), 60)
    released = last_estimate_for(contact, stamps)
    assert not any(f.in_contact for f in released.fingers), released.grasp_detail
    array = _marker_arrays_of(markers, stamps[30:], 'markers after the release')[-1]
    assert [m.action for m in array.markers] == [Marker.DELETE] * 4, array


def test_contact_markers_prefixed_frames_rate_and_switch(launch, ros):
    """The URDF prefix on the frames (as gripper.launch.py prefix:=left_ sets them), the
    marker rate, refusing a rate out of range, and markers_enabled:=false deleting them."""
    namespace = '/est_markers'
    start_estimator(launch, ros, namespace, 'finger1_frame_id:=left_gripper_finger1',
                    'finger2_frame_id:=left_gripper_finger2', 'marker_rate_hz:=2.0')
    stream = Stream(ros, namespace)
    stream.wait_matched()
    contact = ros.subscribe(ContactEstimate, f'{namespace}/contact', RELIABLE)
    markers = ros.subscribe(MarkerArray, f'{namespace}/contact_markers', RELIABLE)
    wait_until(lambda: ros.node.count_publishers(f'{namespace}/contact_markers') > 0, 10.0,
               'the contact_markers publisher')
    stream.send(np.zeros(8), 100, opening_m=0.06)   # the start-up zero, fingers free
    case, _, _ = CASES['proper_centred_12N']
    stamps = stream.send(strains_of(case), 400)     # 1.6 s of samples: 3-4 arrays at 2 Hz
    last_estimate_for(contact, stamps)
    array = _marker_arrays_of(markers, stamps[200:], 'markers of the grasp')[-1]
    for marker in array.markers:
        assert marker.header.frame_id == f'left_gripper_finger{marker.id}', marker
        assert marker.action == Marker.ADD, marker
    _check_marker_spacing(markers, 0.5)

    (result,) = _set_parameters(ros, namespace, marker_rate_hz=500.0)
    assert not result.successful
    assert 'marker_rate_hz' in result.reason and '100.0' in result.reason, result.reason

    (result,) = _set_parameters(ros, namespace, markers_enabled=False)
    assert result.successful, result.reason
    stamps = stream.send(strains_of(case), 200)
    last_estimate_for(contact, stamps)
    (deleted,) = _marker_arrays_of(markers, stamps, 'the markers deleted when turned off')
    assert [m.action for m in deleted.markers] == [Marker.DELETE] * 4, deleted
    assert {m.header.frame_id for m in deleted.markers} == {'left_gripper_finger1',
                                                            'left_gripper_finger2'}
    assert stamp_ns(deleted.markers[0]) == stamps[0], 'deleted on the first sample after'


# Tests that need an estimator of their own ---------------------------------------------------
def test_tare_refused_in_contact_accepted_without(launch, ros):
    namespace = '/est_tare'
    diagnostics = ros.subscribe(DiagnosticArray, '/diagnostics', RELIABLE)
    start_estimator(launch, ros, namespace)
    stream = Stream(ros, namespace)
    stream.wait_matched()
    contact = ros.subscribe(ContactEstimate, f'{namespace}/contact', RELIABLE)
    wait_until(lambda: ros.node.count_publishers(f'{namespace}/contact') > 0, 10.0,
               'the contact publisher')
    # Untared gauges: with nothing held each finger reads about 0.4 N of holding force. The
    # gripper starts open (the start-up zero takes the free reference), then grasps.
    offsets = np.array([1.0, 1.25, -0.5, 0.8, -0.6, -0.35, 0.3, 0.2]) * 1e-6
    case, grasp, detail = CASES['proper_centred_12N']
    free = strains_of(CASES['no_contact'][0], offsets)
    stream.send(free, 100, opening_m=0.06)
    in_contact = last_estimate_for(contact, stream.send(strains_of(case, offsets), 80))
    assert all(f.in_contact for f in in_contact.fingers)

    reply = call_tare(ros, stream, f'{namespace}/tare', strains_of(case, offsets))
    assert not reply.success
    assert parse_coded(reply.message, TareRefusal)[0] is TareRefusal.IN_CONTACT, reply.message
    assert 'in contact' in reply.message and 'finger' in reply.message, reply.message

    released = last_estimate_for(contact, stream.send(free, 320))
    assert released.grasp == ContactEstimate.NO_CONTACT, released.grasp_detail
    reply = call_tare(ros, stream, f'{namespace}/tare', free)
    assert reply.success, reply.message

    # After the tare the offsets are gone: the estimate matches the true forces again (an
    # untared estimate would be 0.4 N off).
    estimate = last_estimate_for(contact, stream.send(strains_of(case, offsets), 80))
    check_estimate(estimate, case, grasp, detail)
    assert estimate.holding_force == pytest.approx(12.0, abs=0.15)
    name = f'{namespace}/contact_estimator: estimator'

    def tared():
        for array in reversed(diagnostics.snapshot()):
            for status in array.status:
                values = {kv.key: kv.value for kv in status.values}
                if status.name == name and values.get('tare_state', '').startswith('tared'):
                    return values
        return None
    values = wait_until(tared, 5.0, f'a diagnostics status {name!r} after the tare')
    measured = [float(values[f'offset_gauge_{i + 1}']) for i in range(8)]
    np.testing.assert_allclose(measured, offsets, atol=5e-8)

    # A runtime change rebuilds the core; the tare survives it.
    (result,) = _set_parameters(ros, namespace, residual_limit=30.0)
    assert result.successful, result.reason
    estimate = last_estimate_for(contact, stream.send(strains_of(case, offsets), 60))
    check_estimate(estimate, case, grasp, detail)
    assert estimate.holding_force == pytest.approx(12.0, abs=0.15)


# Issue 21: the offsets of a real unit must not read as contact -----------------------------
ISSUE_21_OFFSETS = np.array([-1.16, 0.29, 0.78, 0.54, -0.96, 1.07, 0.70, 0.70]) * 1e-6


def _own_estimator(launch, ros, namespace: str):
    process = start_estimator(launch, ros, namespace)
    ros.wait_ready(process, services=[f'{namespace}/tare_free'])
    stream = Stream(ros, namespace)
    stream.wait_matched()
    contact = ros.subscribe(ContactEstimate, f'{namespace}/contact', RELIABLE)
    wait_until(lambda: ros.node.count_publishers(f'{namespace}/contact') > 0, 10.0,
               'the contact publisher')
    return process, stream, contact


def test_issue_21_open_gripper_with_offsets_is_tared(launch, ros):
    """The issue as reported: the estimator alone, ``sensors`` carrying the opening 6 cm and
    eight constant strains with offsets of about 1 microstrain, no load; then ``tare``."""
    _, stream, contact = _own_estimator(launch, ros, '/est_issue21')
    stamps = stream.send(ISSUE_21_OFFSETS, 300, noise=0.0, opening_m=0.06)
    for estimate in estimates_for(contact, stamps, minimum=100):
        assert not any(f.in_contact for f in estimate.fingers), estimate.grasp_detail
        assert estimate.grasp == ContactEstimate.NO_CONTACT, estimate.grasp_detail

    reply = call_tare(ros, stream, '/est_issue21/tare', ISSUE_21_OFFSETS, opening_m=0.06)
    assert reply.success, reply.message
    code, text = parse_coded(reply.message, TareEvidence, TareRefusal)
    assert code is TareEvidence.FREE_BY_OPENING, reply.message
    assert 'fingers free by the opening (60.0 mm' in text, reply.message

    # Then loaded: the holding force carries no offset.
    case, grasp, detail = CASES['proper_centred_12N']
    estimate = last_estimate_for(contact, stream.send(strains_of(case, ISSUE_21_OFFSETS), 80))
    check_estimate(estimate, case, grasp, detail)
    assert estimate.holding_force == pytest.approx(12.0, abs=0.15)


def test_tare_free_on_the_users_word(launch, ros):
    """Offsets of up to 20 microstrain, the gripper still at 4 cm from the start: no evidence
    that the fingers are free, so ``tare`` is refused; ``tare_free`` tares on the user's word
    (logged as such), after which the fingers read free and a grasp reads right."""
    namespace = '/est_tare_free'
    process, stream, contact = _own_estimator(launch, ros, namespace)
    offsets = np.random.default_rng(21).uniform(-20e-6, 20e-6, 8)
    free = strains_of(CASES['no_contact'][0], offsets)
    last_estimate_for(contact, stream.send(free, 260))

    reply = call_tare(ros, stream, f'{namespace}/tare', free)
    assert not reply.success
    assert parse_coded(reply.message, TareRefusal)[0] is TareRefusal.NO_EVIDENCE, reply.message
    assert 'tare_free' in reply.message, reply.message

    reply = ros.call(Trigger, f'{namespace}/tare_free', Trigger.Request())
    assert reply.success, reply.message
    assert parse_coded(reply.message, TareEvidence)[0] is TareEvidence.FREE_BY_USER, \
        reply.message
    wait_until(lambda: "tare_free: zeroed on the user's word" in process.log(), 5.0,
               "the estimator's log of the user's word")

    released = last_estimate_for(contact, stream.send(free, 60))
    assert not any(f.in_contact for f in released.fingers), released.grasp_detail
    case, grasp, detail = CASES['proper_centred_12N']
    estimate = last_estimate_for(contact, stream.send(strains_of(case, offsets), 80))
    check_estimate(estimate, case, grasp, detail)
    assert estimate.holding_force == pytest.approx(12.0, abs=0.15)


@pytest.mark.parametrize('namespace,parameter,says', [
    ('/est_bad_method', 'method:=bogus', ('method', 'bogus')),
    ('/est_bad_rate', 'marker_rate_hz:=0.0', ('marker_rate_hz', '0.1')),
], ids=['method', 'marker_rate'])
def test_bad_parameter_at_start_up_exits_2(launch, namespace, parameter, says):
    process = launch('estimator', '--ros-args', '-r', f'__ns:={namespace}', '-p', parameter)
    assert process.wait(20.0) == 2, process.log()
    log = process.log()
    assert all(word in log for word in says), log


def test_missing_model_file_at_start_up_exits_2(launch, tmp_path):
    missing = tmp_path / 'no_such_network.npz'
    corrupt = tmp_path / 'corrupt_network.npz'
    corrupt.write_bytes(b'not a zip file')
    processes = [
        launch('estimator', '--ros-args', '-r', '__ns:=/est_no_model', '-p', 'method:=nn',
               '-p', f'model_file:={missing}'),
        launch('estimator', '--ros-args', '-r', '__ns:=/est_bad_model', '-p', 'method:=nn',
               '-p', f'model_file:={corrupt}'),
    ]
    for process, path in zip(processes, (missing, corrupt), strict=True):
        assert process.wait(20.0) == 2, process.log()
        assert str(path) in process.log(), process.log()


def _set_parameters(ros, namespace: str, **values):
    parameters = []
    for name, value in values.items():
        if isinstance(value, bool):
            parameter_value = ParameterValue(type=ParameterType.PARAMETER_BOOL,
                                             bool_value=value)
        elif isinstance(value, str):
            parameter_value = ParameterValue(type=ParameterType.PARAMETER_STRING,
                                             string_value=value)
        else:
            parameter_value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                             double_value=float(value))
        parameters.append(Parameter(name=name, value=parameter_value))
    reply = ros.call(SetParameters, f'{namespace}/contact_estimator/set_parameters',
                     SetParameters.Request(parameters=parameters))
    return reply.results


def test_runtime_parameter_changes(launch, ros):
    namespace = '/est_params'
    start_estimator(launch, ros, namespace)
    stream = Stream(ros, namespace)
    stream.wait_matched()
    contact = ros.subscribe(ContactEstimate, f'{namespace}/contact', RELIABLE)
    wait_until(lambda: ros.node.count_publishers(f'{namespace}/contact') > 0, 10.0,
               'the contact publisher')
    case, grasp, detail = CASES['proper_centred_12N']

    (result,) = _set_parameters(ros, namespace, method='bogus')
    assert not result.successful
    assert 'method' in result.reason and 'bogus' in result.reason, result.reason
    (result,) = _set_parameters(ros, namespace, contact_off_threshold_n=5.0)
    assert not result.successful and 'contact_on_threshold_n' in result.reason, result.reason
    (result,) = _set_parameters(ros, namespace, model_file='/nonexistent/net.npz')
    assert not result.successful and '/nonexistent/net.npz' in result.reason, result.reason
    check_estimate(last_estimate_for(contact, stream.send(strains_of(case), 80)), case, grasp,
                   detail)

    (result,) = _set_parameters(ros, namespace, method='decoupled')
    assert result.successful, result.reason
    estimate = last_estimate_for(contact, stream.send(strains_of(case), 80))
    assert estimate.valid and estimate.method == 'decoupled', estimate
    assert estimate.grasp == grasp, estimate.grasp_detail
    assert within(estimate.holding_force, 12.0, estimate.holding_force_stddev, 0.05)


def test_end_to_end_with_simulated_driver(launch, ros):
    namespace = '/est_e2e'
    driver = launch('driver', '--ros-args', '-r', f'__ns:={namespace}', '-p', 'backend:=sim',
                    label='driver')
    ros.wait_ready(driver, topics=[f'{namespace}/sensors'], timeout_s=30.0)
    contact = ros.subscribe(ContactEstimate, f'{namespace}/contact', RELIABLE)
    start_estimator(launch, ros, namespace)

    def settled():
        messages = contact.snapshot()
        return messages[-1] if len(messages) >= 200 else None
    estimate = wait_until(settled, 20.0, 'estimates of the simulated sensor stream')
    assert estimate.valid, estimate.invalid_reason
    assert estimate.grasp == ContactEstimate.NO_CONTACT, estimate.grasp_detail
    assert not any(f.in_contact for f in estimate.fingers)
    assert driver.alive(), driver.log()[-3000:]
