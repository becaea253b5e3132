"""Property-based bad input (hypothesis) against one running suite per module.

The suite: virtual_device (no object, fingers at 50 mm) + serial driver + estimator +
controller, in the root namespace. The property of every test: a clear refusal
(success=False with a message, a rejected goal, a parameter refused with a reason) or a
counted drop; never a crash (every process stays alive); never motion (the device's true
opening does not change, its voltage stays 0) when the input was refused. Topics carrying
random sensor data go to an estimator and a controller started alone in their own namespace.
"""
from __future__ import annotations

import math
import time

import pytest
import serial
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import ListParameters, SetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from gripper_common.reasons import parse_coded
from gripper_control.modes import ControllerConfig, refusal_code
from gripper_description.description import GripperDescription
from gripper_estimation.tare import TareRefusal
from gripper_msgs.action import GripperCommand
from gripper_msgs.msg import ArmatureCommand, GripperState, SensorReadings
from gripper_msgs.srv import SetForce, SetOpening
from support.processes import wait_until
from support.reliability import DiagnosticsWatch, Gripper, start_serial_suite
from support.suite import COMMAND_QOS, VirtualDevice, start_controller, start_estimator

pytestmark = pytest.mark.system

FEW = settings(max_examples=12, deadline=None, derandomize=True,
               suppress_health_check=list(HealthCheck))
ANY_FLOAT = st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308,
                                       -1e308, 5e-324, 0.0037, 0.0745, 0.091, -0.01]),
                      st.floats(allow_nan=True, allow_infinity=True))
NODES = ('/gripper_driver', '/gripper_controller', '/contact_estimator')
# The limits the suite enforces: the stroke of the one description, the controller's force
# limit (suite_params.yaml sets the default).
STROKE = GripperDescription.default().stroke
MAX_FORCE_N = ControllerConfig().max_force_n


def _in_stroke(opening_m: float) -> bool:
    return math.isfinite(opening_m) and \
        STROKE.min_opening_m <= opening_m <= STROKE.max_opening_m


class Rig:
    def __init__(self, ros, launch) -> None:
        self.ros = ros
        self.device = VirtualDevice(launch, '--scenario', 'none', '--initial-opening', '0.05')
        self.processes = start_serial_suite(ros, launch, self.device)
        self.gripper = Gripper(ros)
        self.diagnostics = DiagnosticsWatch(ros)
        self.action = ros.action_client(GripperCommand, '/gripper_command')
        self.voltage = ros.publisher(ArmatureCommand, '/cmd/armature_voltage', COMMAND_QOS)
        wait_until(lambda: self.voltage.get_subscription_count() >= 1, 10.0,
                   'the driver subscribed to cmd/armature_voltage')
        self.gripper.wait_idle_with_data()

    def alive(self) -> None:
        for name, process in self.processes.items():
            assert process.alive(), f'{name} crashed:\n{process.log()[-3000:]}'

    def still(self) -> float:
        """Wait until the fingers are at rest at 0 V; return the true opening."""
        def resting():
            first = self.device.status()
            time.sleep(0.05)
            second = self.device.status()
            return first['voltage_v'] == 0.0 and second['voltage_v'] == 0.0 and \
                first['opening_m'] == second['opening_m']
        wait_until(resting, 5.0, 'the fingers at rest at 0 V', period_s=0.05)
        return self.device.status()['opening_m']

    def assert_no_motion(self, before_m: float, what: str) -> None:
        time.sleep(0.1)
        status = self.device.status()
        assert status['voltage_v'] == 0.0, f'{what}: {status["voltage_v"]} V applied'
        assert status['opening_m'] == pytest.approx(before_m, abs=2e-6), f'{what} moved'

    def halt(self) -> None:
        """After an accepted input: stop and let the fingers come to rest."""
        reply = self.gripper.stop()
        assert reply.success, reply.message
        self.still()


@pytest.fixture
def rig(ros, launch):
    """A suite for each test function (shared by its examples); TestRequests shares one."""
    return Rig(ros, launch)


@pytest.fixture
def suite(rig):
    time.sleep(0.3)   # the safety monitor's subscriptions are matched first
    rig.alive()
    if rig.gripper.mode() not in (GripperState.IDLE, None):
        rig.gripper.stop()
    rig.still()
    yield rig
    rig.alive()


def _refused(reply) -> bool:
    if reply.success:
        return False
    assert reply.message.strip(), 'a refusal carries a reason'
    assert refusal_code(reply.message), f'a refusal starts with its code: {reply.message!r}'
    return True


def _judge(suite, reply, bad: bool, before: float, request: str) -> None:
    """A bad request is refused and moves nothing; a good one that was taken is halted; the
    suite is alive either way."""
    if bad:
        assert _refused(reply), f'{request} accepted: {reply.message}'
        suite.assert_no_motion(before, request)
    elif not _refused(reply):
        suite.halt()
    suite.alive()


class TestRequests:
    """Service calls and action goals, bad and good, on one suite for the class (each test
    checks that a refusal moved nothing and halts what it did accept)."""

    @pytest.fixture(scope='class')
    def rig(self, ros, class_launch):
        with ros.scoped():
            yield Rig(ros, class_launch)

    # services --------------------------------------------------------------------------------

    @FEW
    @given(opening=ANY_FLOAT)
    def test_set_opening_refuses_bad_openings(self, suite, opening):
        before = suite.still()
        reply = suite.ros.call(SetOpening, '/set_opening', SetOpening.Request(opening=opening))
        _judge(suite, reply, not _in_stroke(opening), before, f'set_opening({opening!r})')

    @FEW
    @given(force=ANY_FLOAT, level=st.integers(0, 255), width=ANY_FLOAT,
           reflex=st.integers(0, 255))
    def test_set_force_refuses_bad_requests(self, suite, force, level, width, reflex):
        before = suite.still()
        reply = suite.ros.call(SetForce, '/set_force', SetForce.Request(
            force=force, level=level, expected_width=width, slip_reflex=reflex))
        bad = level > 3 or reflex > 2 or not math.isfinite(width) or (
            level == 0 and not (math.isfinite(force) and 0.0 < force <= MAX_FORCE_N)) or (
            width != 0.0 and not _in_stroke(width))
        _judge(suite, reply, bad, before,
               f'set_force({force!r}, {level}, {width!r}, slip_reflex={reflex})')

    @FEW
    @given(calls=st.lists(st.sampled_from(['/stop', '/tare']), min_size=1, max_size=6))
    def test_stop_and_tare_in_any_order(self, suite, calls):
        """stop always succeeds from IDLE and nothing moves; tare with nothing in contact
        succeeds, or is refused for want of evidence (the fingers rest short of the open quarter
        of the stroke: nothing tells them free, issue 21) or of readings (an estimator just
        started); either replies with a message."""
        before = suite.still()
        for name in calls:
            reply = suite.ros.call(Trigger, name, Trigger.Request())
            assert reply.message.strip()
            if name == '/tare' and not reply.success:
                assert parse_coded(reply.message, TareRefusal)[0] in (
                    TareRefusal.NO_EVIDENCE, TareRefusal.TOO_FEW_READINGS), reply.message
            else:
                assert reply.success, f'{name}: {reply.message}'
        suite.assert_no_motion(before, ' '.join(calls))
        suite.alive()

    # action ----------------------------------------------------------------------------------

    @FEW
    @given(opening=ANY_FLOAT, max_force=ANY_FLOAT)
    def test_action_goals_with_bad_numbers_are_rejected(self, suite, opening, max_force):
        before = suite.still()
        handle = suite.ros.send_goal(suite.action,
                                     GripperCommand.Goal(opening=opening, max_force=max_force))
        bad = not _in_stroke(opening) or \
            not (math.isfinite(max_force) and (max_force == 0.0 or 0.0 < max_force <= MAX_FORCE_N))
        if bad:
            assert not handle.accepted, f'goal ({opening!r}, {max_force!r}) accepted'
            suite.assert_no_motion(before, f'goal ({opening!r}, {max_force!r})')
        elif handle.accepted:
            suite.ros.cancel_goal(handle)
            suite.halt()
        suite.alive()


# parameters ----------------------------------------------------------------------------------

def _declared(ros, node: str) -> list[str]:
    reply = ros.call(ListParameters, f'{node}/list_parameters', ListParameters.Request())
    return sorted(reply.result.names)


@pytest.fixture
def declared(ros, rig):
    return {node: _declared(ros, node) for node in NODES}


PARAMETER_VALUES = st.one_of(
    st.builds(lambda v: ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=v),
              st.booleans()),
    st.builds(lambda v: ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=v),
              st.integers(-2**63, 2**63 - 1)),
    st.builds(lambda v: ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v),
              ANY_FLOAT),
    st.builds(lambda v: ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v),
              st.text(max_size=20)),
    st.builds(lambda v: ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                                       double_array_value=v), st.lists(ANY_FLOAT, max_size=9)),
    st.builds(lambda v: ParameterValue(type=ParameterType.PARAMETER_BYTE_ARRAY,
                                       byte_array_value=[bytes([b]) for b in v]),
              st.binary(max_size=4)),
)


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_parameters_with_random_values(suite, declared, data):
    """A declared parameter set to a random value of a random type: accepted, or refused with
    a reason; never a crash, never motion."""
    node = data.draw(st.sampled_from(NODES))
    name = data.draw(st.sampled_from(declared[node]))
    value = data.draw(PARAMETER_VALUES)
    if name in ('use_sim_time', 'autostart'):
        return
    before = suite.still()
    request = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
    reply = suite.ros.call(SetParameters, f'{node}/set_parameters', request)
    assert len(reply.results) == 1
    result = reply.results[0]
    if not result.successful:
        assert result.reason.strip(), f'{node} {name}: refused without a reason'
    suite.assert_no_motion(before, f'{node} {name}={value}')
    suite.alive()


# topics --------------------------------------------------------------------------------------

@FEW
@given(voltages=st.lists(st.sampled_from([math.nan, math.inf, -math.inf]) |
                         st.floats(allow_nan=True, allow_infinity=True).filter(
                             lambda v: not math.isfinite(v)), min_size=1, max_size=8))
def test_non_finite_voltage_commands_are_counted_and_dropped(suite, voltages):
    before = suite.still()
    publisher = suite.voltage
    wait_until(lambda: publisher.get_subscription_count() >= 1, 10.0,
               'the driver subscribed to cmd/armature_voltage')
    def refused_count(predicate=lambda count: True, timeout_s: float = 8.0) -> int | None:
        try:
            values = suite.diagnostics.fresh(
                'gripper_driver: driver',
                lambda v: predicate(int(v['guard_refused_non_finite'])), timeout_s)
        except TimeoutError:
            return None
        return int(values['guard_refused_non_finite'])

    refused = refused_count()
    sent, after = 0, None
    # The driver keeps only the newest command (depth 1) and the controller publishes at the
    # sample rate too, so a value may be overwritten before the driver's loop takes it: the
    # values are sent again (5 times each per round) until the driver has counted one.
    for _ in range(5):
        for voltage in voltages:
            for _ in range(5):
                message = ArmatureCommand(voltage=voltage)
                message.header.stamp = suite.ros.node.get_clock().now().to_msg()
                publisher.publish(message)
                sent += 1
                time.sleep(0.01)
        after = refused_count(lambda count: count > refused, timeout_s=2.5)
        if after is not None:
            break
    suite.assert_no_motion(before, f'voltages {voltages}')
    assert after is not None, f'the driver counted none of {sent} non-finite commands'
    assert after <= refused + sent
    suite.alive()


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(voltage=st.floats(min_value=24.0, max_value=1e308) | st.floats(max_value=-24.0,
                                                                     min_value=-1e308))
def test_huge_voltage_commands_are_clamped(suite, voltage):
    """A huge finite voltage is clamped to 24 V (counted); the controller's own 0 V commands
    (IDLE) follow within milliseconds, so the fingers barely move."""
    before = suite.still()
    publisher = suite.voltage
    message = ArmatureCommand(voltage=voltage)
    message.header.stamp = suite.ros.node.get_clock().now().to_msg()
    publisher.publish(message)
    time.sleep(0.3)
    status = suite.device.status()
    assert status['peak_voltage_v'] <= 24.0
    assert abs(suite.still() - before) < 1e-3
    suite.alive()


@pytest.fixture
def alone(ros, launch):
    """An estimator and a controller alone in namespace /alone, fed by the test."""
    processes = {'estimator': start_estimator(ros, launch, '/alone', 'estimator_alone'),
                 'controller': start_controller(ros, launch, '/alone', 'controller_alone')}
    publisher = ros.publisher(SensorReadings, '/alone/sensors', 10)
    commands = ros.subscribe(ArmatureCommand, '/alone/cmd/armature_voltage',
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    gripper = Gripper(ros, '/alone')
    return processes, publisher, commands, gripper


def _good(sequence: int, ros) -> SensorReadings:
    message = SensorReadings(sequence=sequence, opening=0.05, strain=[0.0] * 8)
    message.header.stamp = ros.node.get_clock().now().to_msg()
    return message


RANDOM_READINGS = st.fixed_dictionaries({
    'opening': ANY_FLOAT, 'opening_rate': ANY_FLOAT, 'armature_voltage': ANY_FLOAT,
    'strain': st.lists(ANY_FLOAT, min_size=8, max_size=8),
    'bridge_voltage': st.lists(ANY_FLOAT, min_size=8, max_size=8),
    'potentiometer_counts': st.integers(0, 65535), 'fault': st.booleans(),
    'fault_reason': st.text(max_size=30)})


@settings(max_examples=10, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
@given(readings=st.lists(RANDOM_READINGS, min_size=1, max_size=5))
def test_random_sensor_readings_into_estimator_and_controller(ros, alone, safety_monitor,
                                                             readings):
    """Random readings (NaN, inf, huge; random fault flags) never crash the estimator or the
    controller and never make the controller command a voltage (it has no intent: IDLE or
    FAULT, 0 V). Good readings afterwards bring it back to IDLE with a finite opening."""
    processes, publisher, commands, gripper = alone
    safety_monitor.watch('/alone', sensors=False)   # the sensors there are made up
    wait_until(lambda: publisher.get_subscription_count() >= 2, 10.0,
               'the estimator and the controller subscribed to /alone/sensors')
    sequence = int(time.monotonic() * 1000) % 2**31
    for fields in readings:
        sequence += 1
        message = _good(sequence, ros)
        for key, value in fields.items():
            setattr(message, key, value)
        publisher.publish(message)
        time.sleep(0.005)
    commands.clear()
    start = time.monotonic()
    while time.monotonic() - start < 1.2:   # healthy data for longer than fault_recovery_s
        sequence += 1
        publisher.publish(_good(sequence, ros))
        time.sleep(0.005)
    for name, process in processes.items():
        assert process.alive(), f'{name} crashed:\n{process.log()[-3000:]}'
    assert all(c.voltage == 0.0 for c in commands.snapshot())
    state = gripper.state.wait_for(timeout_s=5.0, what='the state of /alone')
    assert state.mode == GripperState.IDLE and math.isfinite(state.opening), \
        f'not recovered after good data: {gripper.describe()}, opening {state.opening}'


# serial protocol -----------------------------------------------------------------------------

@FEW
@given(chunks=st.lists(st.binary(min_size=1, max_size=200), min_size=1, max_size=5))
def test_random_bytes_into_the_serial_link(suite, chunks):
    """Random bytes written into the pty by a second opener (what the device reads as
    commands): never a crash, never motion (a random COMMAND frame would need a valid
    checksum)."""
    before = suite.still()
    with serial.Serial(suite.device.link, 921600, timeout=0.05, write_timeout=0.5) as port:
        for chunk in chunks:
            port.write(chunk)
            time.sleep(0.01)
    suite.assert_no_motion(before, 'random bytes')
    suite.alive()
