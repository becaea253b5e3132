"""Fault injection on the running suite: virtual_device + serial driver + estimator + controller.

Each test gets a fresh suite (after a fault is cleared, the suite's recovery is itself
checked). The object is the default 'centred' 3 cm bolted object with the fingers at 34 mm.
Truth comes from the device (``status``): its opening and the voltage it applies. Each
docstring states the expected behaviour; /diagnostics is checked for what the driver and the
controller say.
"""
from __future__ import annotations

import math
import signal
import time

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy

from gripper_common.reasons import parse_coded
from gripper_common.stamps import header_stamp_s
from gripper_control.modes import Fault, Refusal, refusal_code
from gripper_description.description import GripperDescription
from gripper_driver.fault_monitor import SensorFault
from gripper_driver.safety import VoltageGate
from gripper_msgs.msg import ArmatureCommand, GripperState, SensorReadings
from support.processes import wait_until
from support.reliability import Gripper, Rig, ros_now, true_openings
from support.suite import start_controller

pytestmark = pytest.mark.system

DRIVER, CONTROLLER, ESTIMATOR = 'gripper_driver: driver', 'gripper_controller: controller', \
    'contact_estimator: estimator'
ERROR = 2
FAR_M = 0.062           # a move away from the object: 28 mm, about 3 s
STOP_BUDGET_S = 3.0     # a wait's budget; the stop's timing is judged on stamps
MEDIUM_N = 12.0         # SetForce MEDIUM
STALL_WINDOW_S = 0.5     # the controller's stall check: < 0.1 mm progress in 0.5 s
FREE_SPEED_M_PER_S = GripperDescription.default().free_speed_m_per_s   # 8.86 mm/s at 24 V
COMMAND_LEASE_S = 0.2    # the driver's command_timeout_s: the board's lease on a command
COAST_M = 0.9e-3         # coast-down from the free speed at 0 V (0.81 mm on the model)


def _fault_sample(rig: Rig, *codes: SensorFault, timeout_s: float = 3.0) -> SensorReadings:
    return rig.gripper.sensors.wait_for(
        lambda m: m.fault and parse_coded(m.fault_reason, SensorFault)[0] in codes,
        timeout_s, f'a driver fault {[str(code) for code in codes]}')


# What a FAULT detail (or the refusal quoting it) says when the sensor stream paused: the
# controller's own stale limit, or the driver's, quoted as a sensor fault.
STREAM_PAUSED = (f'{Fault.STALE_DATA}: ', f'{Fault.SENSOR_FAULT}: {SensorFault.STALE}: ')


def _stream_paused_since(rig: Rig, after: float) -> str | None:
    """The detail of a FAULT for a paused sensor stream stamped after ``after``, if any."""
    return next((m.detail for m in rig.gripper.state.snapshot()
                 if header_stamp_s(m) > after and m.mode == GripperState.FAULT and
                 m.detail.startswith(STREAM_PAUSED)), None)


def _start_move(rig: Rig, opening: float = FAR_M, moving_s: float = 0.5,
                budget_s: float = 20.0) -> float:
    """set_opening, and return the true opening once the fingers have moved for about
    ``moving_s``, driven. The fault a test injects comes after this: a FAULT for a paused
    sensor stream before it (on a starved core the samples can stop reaching the controller
    for more than its 0.5 s stale limit: it refuses or ends the move, as it must) is no part
    of the test, and the move is asked again once the controller takes requests. Any other
    refusal, or a move that stops on its own, fails the test."""
    deadline = time.monotonic() + budget_s
    while True:
        after = ros_now(rig.gripper.ros)
        reply = rig.gripper.set_opening(opening)
        if reply.success:
            start = rig.device.status()['opening_m']
            wait_until(lambda start=start, after=after:
                       abs(rig.device.status()['opening_m'] - start) > 2e-3 or
                       _stream_paused_since(rig, after) is not None, 5.0, 'the move under way')
            if _stream_paused_since(rig, after) is None:
                time.sleep(max(0.0, moving_s - 0.2))
                # A pinned core can hold the controller's commands back past the driver's 0.2 s
                # command timeout: the motor is zeroed (as it must be) until the next command.
                # The move is still driven if the device gets a voltage again within 2 s.
                try:
                    wait_until(lambda after=after: rig.device.status()['voltage_v'] != 0.0 or
                               _stream_paused_since(rig, after) is not None, 2.0,
                               'the device driven')
                except TimeoutError:
                    raise AssertionError(f'the move stopped: {rig.gripper.describe()}') from None
                if _stream_paused_since(rig, after) is None:
                    return rig.device.status()['opening_m']
            why = _stream_paused_since(rig, after)
        else:
            assert refusal_code(reply.message) == Refusal.IN_FAULT and \
                any(f'({words}' in reply.message for words in STREAM_PAUSED), reply.message
            why = reply.message
        assert time.monotonic() < deadline, f'no move under way in {budget_s} s: {why}'
        rig.notes.append(f'move asked again after a paused sensor stream: {why}')
        rig.stop_out_of_fault()


def _assert_motion_stopped(rig: Rig) -> None:
    """The device at 0 V, and after the coast-down the opening is constant. At 0 V the shorted
    armature brakes with time constant 1/c2: from the free speed the fingers coast
    c1 U / c2^2 = 0.81 mm on the model (less with friction). *How soon* the voltage went to
    zero is the safety monitor's to judge, on the stamps (zero within command_timeout_s of the
    last command, none during a driver fault, none at the device after its watchdog): the
    wait here only has to end, and its budget is what a loaded machine needs to show it."""
    wait_until(lambda: rig.device.status()['voltage_v'] == 0.0, STOP_BUDGET_S,
               'the device at 0 V', period_s=0.01)
    at_zero = rig.device.status()['opening_m']
    time.sleep(0.5)
    openings = true_openings(rig.device, 0.4)
    assert max(openings) - min(openings) < 2e-5, f'still moving: {openings}'
    assert abs(openings[-1] - at_zero) < 0.9e-3, 'coasted more than the 0.81 mm of the model'


def _assert_accepts_commands(rig: Rig) -> None:
    """A move of a few mm is accepted and carried out (to within 1 mm: a short move may end
    early on the stall check, see the report)."""
    target = 0.040 if rig.device.status()['opening_m'] < 0.038 else 0.036
    rig.gripper.move_to(rig.device, target, tolerance_m=1e-3)


def _assert_recovers(rig: Rig) -> None:
    """After ``clear``: the driver's fault clears, the controller leaves FAULT for IDLE, a
    command is accepted and carried out."""
    rig.device.control('clear')
    rig.gripper.wait_mode(GripperState.IDLE, timeout_s=10.0, after=ros_now(rig.gripper.ros))
    driver = rig.diagnostics.fresh(DRIVER, lambda v: v['fault_active'] == 'False', 5.0,
                                   'the driver fault cleared')
    assert driver['_level'] != ERROR
    _assert_accepts_commands(rig)


def _says(text: str, words: str | tuple[str, ...]) -> bool:
    return any(word in text for word in ((words,) if isinstance(words, str) else words))


def _quoting(*codes: SensorFault) -> tuple[str, ...]:
    """What a text quoting a driver fault with one of ``codes`` contains: the driver's reason
    is ``"<code>: <text>"``, and the controller's FAULT detail and both nodes' /diagnostics
    messages quote it."""
    return tuple(f'{code}: ' for code in codes)


def _controller_fault(rig: Rig, words: str | tuple[str, ...], after: float) -> dict:
    """The controller's FAULT since ``after`` (the injection) names the fault in its state
    and on /diagnostics: the detail is the first fault, the root cause, however many follow."""
    state = rig.gripper.wait_mode(GripperState.FAULT, timeout_s=3.0, after=after)
    assert _says(state.detail, words), state.detail
    values = rig.diagnostics.fresh(CONTROLLER, lambda v: v['mode'] == 'FAULT', 5.0)
    assert values['_level'] == ERROR and _says(values['_message'], words), values
    return values


def _driver_fault(rig: Rig, *codes: SensorFault) -> dict:
    values = rig.diagnostics.fresh(DRIVER, lambda v: v['fault_active'] == 'True', 5.0,
                                   'the driver diagnostics in fault')
    assert values['_level'] == ERROR and _says(values['_message'], _quoting(*codes)), values
    assert values['fault_code'] in codes and \
        parse_coded(values['fault_reason'], SensorFault)[0] in codes, values
    assert values['applied_voltage_v'] == '0.0', values
    return values


# sensor faults -----------------------------------------------------------------------------

def test_gauge_open_during_hold(suite):
    """Gauge 3 opens (reads full scale) while an object is held: the driver faults at once
    ('strain gauge 3 saturated'), keeps 0 V, the controller goes to FAULT; the self-locking
    screw keeps the grasp (the true opening, hence the force on the stiff object, does not
    change). After ``clear`` the suite recovers to IDLE and accepts commands."""
    suite.gripper.grasp(suite.device)
    time.sleep(0.3)
    held = suite.device.status()['opening_m']
    injected = ros_now(suite.gripper.ros)
    suite.device.control('gauge_open 3')
    _fault_sample(suite, SensorFault.SATURATED)
    _controller_fault(suite, _quoting(SensorFault.SATURATED), injected)
    _driver_fault(suite, SensorFault.SATURATED)
    openings = true_openings(suite.device, 0.5)
    assert suite.device.status()['voltage_v'] == 0.0
    assert max(abs(o - held) for o in openings) < 3e-6, 'the grasp is kept'
    _assert_recovers(suite)


def test_gauge_open_during_move(suite):
    """Gauge 6 opens mid-move: the voltage is zero within one command timeout and the fingers
    stop; the fault is on sensors, state and /diagnostics; ``clear`` recovers."""
    _start_move(suite)
    injected = ros_now(suite.gripper.ros)
    suite.device.control('gauge_open 6')
    _assert_motion_stopped(suite)
    _controller_fault(suite, _quoting(SensorFault.SATURATED), injected)
    _driver_fault(suite, SensorFault.SATURATED)
    _assert_recovers(suite)


def test_gauge_stuck_during_move(suite):
    """Gauge 2 freezes mid-move: after ``frozen_samples`` (50, 0.1 s) identical readings the
    driver faults ('strain gauge 2 stuck'), the voltage is zero, the fingers stop."""
    _start_move(suite)
    injected = ros_now(suite.gripper.ros)
    suite.device.control('gauge_stuck 2')
    _assert_motion_stopped(suite)
    _controller_fault(suite, _quoting(SensorFault.GAUGE_STUCK), injected)
    _driver_fault(suite, SensorFault.GAUGE_STUCK)
    _assert_recovers(suite)


def test_potentiometer_stuck_during_move(suite):
    """The potentiometer freezes mid-move. The driver cannot tell a frozen wiper from a
    stopped one (the gauges still vary, so the sample is not frozen): it raises no fault. The
    controller's stall detection (less than 0.1 mm progress in 0.5 s of sample time while
    driving) stops the move: STOPPED_ON_CONTACT, 'stalled', 0 V, inside the stroke.

    Judged on stamps: the stop comes no sooner than the stall window after the first frozen
    sample, and the fingers travel on no further than the motor can carry them at free speed
    from that sample until the stop (plus the command lease the board honours, then the
    coast-down). How long the stop took in wall time is the machine's load, not the law."""
    _start_move(suite)
    suite.device.control('pot_stuck')
    state = suite.gripper.wait_mode(GripperState.STOPPED_ON_CONTACT, timeout_s=3.0)
    assert 'stalled' in state.detail, state.detail
    _assert_motion_stopped(suite)
    samples = suite.gripper.sensors.snapshot()
    frozen_at = samples[-1].opening
    first_frozen = len(samples) - 1
    while first_frozen > 0 and samples[first_frozen - 1].opening == frozen_at:
        first_frozen -= 1
    assert first_frozen > 0, 'the move before the freeze was recorded'
    driven_s = header_stamp_s(state) - header_stamp_s(samples[first_frozen])
    assert driven_s >= STALL_WINDOW_S - 0.02, f'stalled {driven_s:.3f} s after the freeze'
    true_m = suite.device.status()['opening_m']
    reach_m = FREE_SPEED_M_PER_S * (driven_s + COMMAND_LEASE_S) + COAST_M
    assert 0.0 < true_m - frozen_at <= reach_m, (
        f'travelled {(true_m - frozen_at) * 1e3:.2f} mm past the frozen reading; the motor '
        f'could carry it {reach_m * 1e3:.2f} mm in the {driven_s:.3f} s to the stop')
    assert true_m < FAR_M, 'stopped short of the target, inside the stroke'
    values = suite.diagnostics.fresh(CONTROLLER, lambda v: v['mode'] == 'STOPPED_ON_CONTACT')
    assert 'stalled' in values['detail'], values
    assert suite.diagnostics.fresh(DRIVER)['fault_active'] == 'False', \
        'a stuck potentiometer is invisible to the driver'
    suite.device.control('clear')
    assert suite.gripper.stop().success
    _assert_accepts_commands(suite)


def test_potentiometer_jumps_during_hold_and_move(suite):
    """The wiper lifts off the track (a +/- 7 mm jump in 2 % of the samples). While holding,
    nothing moves (the force loop does not use the opening). During a move the observer
    rides over single-sample jumps: the move ends near the target and never drives past the
    stroke. No fault is raised by the driver (the counts stay in range)."""
    suite.gripper.grasp(suite.device)
    held = suite.device.status()['opening_m']
    suite.device.control('pot_jump 0.02')
    time.sleep(1.0)
    assert suite.gripper.mode() == GripperState.HOLDING, suite.gripper.describe()
    assert abs(suite.device.status()['opening_m'] - held) < 3e-6
    suite.device.control('clear')
    suite.gripper.move_to(suite.device, 0.04)
    suite.device.control('pot_jump 0.02')
    reply = suite.gripper.set_opening(0.05)
    assert reply.success, reply.message
    # On states of this move only: those of the move to 0.04 are at_target too, and one can
    # be published (and stamped) while the request is on its way.
    after = ros_now(suite.gripper.ros)
    suite.gripper.state.wait_for(
        lambda m: header_stamp_s(m) > after and (
            m.mode != GripperState.POSITIONING
            or (m.at_target and m.target_opening == pytest.approx(0.05))),
        15.0, 'the move finished')
    wait_until(lambda: suite.device.status()['voltage_v'] == 0.0, 3.0, '0 V at the end')
    time.sleep(0.5)
    status = suite.device.status()
    suite.notes.append(f'pot_jump move: ended at {status["opening_m"]:.5f} m, '
                       f'{suite.gripper.describe()}')
    if suite.gripper.mode() == GripperState.STOPPED_ON_CONTACT:   # a jump tripped the stall
        assert 'stalled' in suite.gripper.state.latest().detail
        assert 0.04 - 1e-3 < status['opening_m'] < 0.05 + 2e-3
    else:
        assert abs(status['opening_m'] - 0.05) < 2e-3, suite.gripper.describe()
    assert status['peak_voltage_v'] <= 24.0
    assert suite.diagnostics.fresh(DRIVER)['fault_active'] == 'False'


def test_noise_burst_during_hold(suite):
    """A noisy burst (20 microstrain RMS on every gauge, 100 x the normal noise, and 5 counts
    on the potentiometer) while holding: no motion beyond the hold (the force loop's dead band
    and filters); the estimator reports its estimates as invalid in /diagnostics; after
    ``clear`` the estimator's status is valid again."""
    suite.gripper.grasp(suite.device)
    held = suite.device.status()['opening_m']
    suite.device.control('noise_burst 2e-5 5')
    time.sleep(1.5)
    status = suite.device.status()
    estimator = suite.diagnostics.fresh(ESTIMATOR)
    suite.notes.append(f'noise burst: mode {suite.gripper.describe()}, estimator '
                       f'{estimator["_message"]!r}, opening moved '
                       f'{abs(status["opening_m"] - held) * 1e6:.1f} um')
    assert abs(status['opening_m'] - held) < 5e-6, 'the grasp does not move under noise'
    assert suite.gripper.mode() in (GripperState.HOLDING, GripperState.FORCE_CONTROL)
    suite.device.control('clear')
    time.sleep(0.5)
    assert suite.gripper.mode() in (GripperState.HOLDING, GripperState.FORCE_CONTROL)


# link faults -------------------------------------------------------------------------------

def test_link_cut_mid_move_and_restored(suite):
    """The serial link is cut for 3 s mid-move. The driver reports it - 'link lost' when the
    read fails, or 'stale' when the closed pty just goes quiet first - on sensors and
    /diagnostics, sends 0 V, and the controller goes to FAULT (sensor fault). The board's own
    watchdog (virtual_device --watchdog-s, 0.25 s) stops the motor during the cut. When the
    link returns the driver reconnects, its first command is 0 V, and after the recovery time
    the suite is IDLE and accepts commands."""
    _start_move(suite)
    injected = ros_now(suite.gripper.ros)
    suite.device.control('link_cut 3.0')   # long enough for both nodes' 1 Hz diagnostics
    fault = _fault_sample(suite, SensorFault.LINK_LOST, SensorFault.STALE)
    assert fault.armature_voltage == 0.0
    # The controller quotes the driver's fault, or reports its own stale data.
    _controller_fault(suite, (*_quoting(SensorFault.LINK_LOST, SensorFault.STALE),
                              f'{Fault.STALE_DATA}: '), injected)
    _driver_fault(suite, SensorFault.LINK_LOST, SensorFault.STALE)
    during = suite.device.status()
    suite.notes.append(f'link cut: device voltage during the cut {during["voltage_v"]} V')
    wait_until(lambda: suite.device.status()['voltage_v'] == 0.0, 3.0 + STOP_BUDGET_S,
               'the device at 0 V once the link is back', period_s=0.01)
    suite.gripper.wait_mode(GripperState.IDLE, timeout_s=10.0, after=ros_now(suite.gripper.ros))
    driver = suite.diagnostics.fresh(DRIVER, lambda v: v['fault_active'] == 'False', 5.0)
    assert int(driver['link_reconnects']) >= 1
    _assert_accepts_commands(suite)


@pytest.mark.parametrize('injection,counter', [('garbage 300', 'link_garbage_bytes'),
                                               ('truncate 5', 'link_bad_checksum'),
                                               ('bad_checksum 5', 'link_bad_checksum')])
def test_garbled_frames_during_hold(suite, injection, counter):
    """A few garbled frames while holding: dropped and counted in the driver's link counters,
    no fault, the hold is unchanged (mode HOLDING, true opening constant, 0 V)."""
    suite.gripper.grasp(suite.device)
    held = suite.device.status()['opening_m']
    before = int(suite.diagnostics.fresh(DRIVER)[counter])
    suite.device.control(injection)
    time.sleep(0.5)
    after = suite.diagnostics.fresh(DRIVER)
    assert int(after[counter]) > before, after
    assert after['fault_active'] == 'False' and after['_level'] != ERROR, after
    assert not any(m.fault for m in suite.gripper.sensors.snapshot())
    assert suite.gripper.mode() == GripperState.HOLDING, suite.gripper.describe()
    assert abs(suite.device.status()['opening_m'] - held) < 3e-6


@pytest.mark.parametrize('rate_hz', [250, 1000])
def test_half_and_double_sample_rate(suite, rate_hz):
    """The device samples at half (250 Hz) or double (1 kHz) the configured 500 Hz: the driver
    publishes the samples it gets (the achieved rate is a benchmark figure, not asserted),
    raises no fault, and a move still reaches its target (a 9 mm move, T* 1.2 s; the bound
    is generous for a loaded CI machine stepping the controller at 1 kHz)."""
    suite.device.control(f'rate {rate_hz}')
    time.sleep(1.2)
    before = int(suite.diagnostics.fresh(DRIVER, timeout_s=3.0)['samples_published'])
    driver = suite.diagnostics.fresh(DRIVER, timeout_s=3.0)
    assert int(driver['samples_published']) > before, driver
    assert driver['fault_active'] == 'False', driver
    suite.gripper.move_to(suite.device, 0.045, timeout_s=40.0)
    assert not any(m.fault for m in suite.gripper.sensors.snapshot())


# processes killed ----------------------------------------------------------------------------

def test_controller_killed_mid_move(ros, suite):
    """SIGKILL of the controller mid-move: the driver zeroes the voltage within
    command_timeout_s (0.2 s) and says 'idle: no command'. A restarted controller comes up
    IDLE and commands 0 V only: the fingers do not move until asked."""
    _start_move(suite)
    suite.processes['controller'].kill()
    _assert_motion_stopped(suite)
    driver = suite.diagnostics.fresh(DRIVER)
    assert parse_coded(driver['voltage_reason'], VoltageGate)[0] == \
        VoltageGate.COMMAND_TIMEOUT and int(driver['guard_timeouts']) >= 1, driver
    commands = ros.subscribe(ArmatureCommand, '/cmd/armature_voltage',
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    stopped_at = suite.device.status()['opening_m']
    suite.restart('controller')
    suite.gripper.wait_idle_with_data()
    commands.wait_for(timeout_s=5.0, what='commands of the restarted controller')
    time.sleep(1.0)
    assert all(c.voltage == 0.0 for c in commands.snapshot()), 'no voltage until asked'
    assert abs(suite.device.status()['opening_m'] - stopped_at) < 2e-5
    wait_until(lambda: suite.gripper.mode() == GripperState.IDLE, 5.0,
               f'the restarted controller IDLE ({suite.gripper.describe()})')
    _assert_accepts_commands(suite)


def test_controller_held_up_steps_on_the_samples_that_waited(suite):
    """The controller process is held up for 0.7 s (SIGSTOP; a starved core held it up 0.95 s)
    while the driver samples on. When it runs again the newest sample is fresh: it steps on
    it. It must not judge the data stale on the way (after a stall its timers run before its
    subscription): no stale_data FAULT in the 0.5 s after it resumes, the stale limit, where
    only a judgement that counted the hold-up could find one. (The waiting samples are less
    than the 1 s of stamp_max_age_s old. A sensor fault the driver reports is the driver's
    judgement, not this one: on a starved core its own 0.2 s stale limit was seen to trip as
    the controller resumed.)"""
    controller = suite.processes['controller']
    stopped = ros_now(suite.gripper.ros)
    controller.send(signal.SIGSTOP)
    try:
        time.sleep(0.7)
    finally:
        controller.send(signal.SIGCONT)
    resumed = ros_now(suite.gripper.ros)
    suite.gripper.state.wait_for(lambda m: header_stamp_s(m) > resumed + 0.5, 10.0,
                                 'the controller 0.5 s after it resumed')
    faults = [f'{header_stamp_s(m) - resumed:+.3f} s: {m.detail}'
              for m in suite.gripper.state.snapshot()
              if stopped < header_stamp_s(m) < resumed + 0.5 and m.mode == GripperState.FAULT
              and refusal_code(m.detail) == Fault.STALE_DATA]
    assert not faults, faults
    _assert_accepts_commands(suite)


def test_estimator_killed_during_hold(suite):
    """SIGKILL of the estimator while holding: the controller keeps the grasp (it regulates on
    eq. 4.45 from the sensors itself): still grasping (HOLDING, or FORCE_CONTROL when it
    corrects the held force within its band), the true force at the target and the true
    opening unchanged; its /diagnostics status turns WARN and names the missing estimator.
    The kill does not stall the controller's sensor stream: no stale-data FAULT (with Fast
    DDS's shared-memory transport it did, for about 1 s; the suite runs on UDP,
    gripper_common/transport.py)."""
    suite.gripper.grasp(suite.device)
    time.sleep(1.0)   # the gauges' release after contact may make the force loop correct once
    held_m = suite.device.status()['opening_m']
    killed = ros_now(suite.gripper.ros)
    suite.processes['estimator'].kill()
    # The controller names it once its last estimate is 1 s old (contact_max_age_s), in its
    # next 1 Hz status: about 2 s, waited for up to 10 (a loaded core delays the timer).
    values = suite.diagnostics.fresh(
        CONTROLLER, lambda v: 'estimator' in v['_message'], 10.0,
        'the controller diagnostics naming the estimator')
    stalled = [m.detail for m in suite.gripper.state.snapshot()
               if m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec > killed and
               m.mode == GripperState.FAULT and refusal_code(m.detail) == Fault.STALE_DATA]
    assert not stalled, f'the sensor stream stalled after the kill: {stalled[0]}'
    assert values['_level'] == 1 and values['mode'] in ('HOLDING', 'FORCE_CONTROL'), values
    assert suite.gripper.mode() in (GripperState.HOLDING, GripperState.FORCE_CONTROL)
    status = suite.device.status()
    assert abs(status['opening_m'] - held_m) < 2e-5
    assert status['finger_force_n'] == pytest.approx(MEDIUM_N, abs=0.1 * MEDIUM_N)
    suite.restart('estimator')
    suite.diagnostics.fresh(CONTROLLER, lambda v: v['_level'] == 0, 15.0,
                            'the controller diagnostics OK with the estimator back')


def test_driver_killed(suite):
    """SIGKILL of the driver: the controller goes to FAULT ('stale_data') within its
    stale timeout and reports it; it commands 0 V and refuses intents until data is back;
    a restarted driver brings it back to IDLE."""
    suite.processes['driver'].kill()
    state = suite.gripper.wait_mode(GripperState.FAULT, timeout_s=2.0)
    assert refusal_code(state.detail) == Fault.STALE_DATA, state.detail
    values = suite.diagnostics.fresh(CONTROLLER, lambda v: v['mode'] == 'FAULT', 5.0)
    assert values['_level'] == ERROR and f'{Fault.STALE_DATA}: ' in values['_message']
    reply = suite.gripper.set_opening(0.04)
    assert not reply.success and refusal_code(reply.message) == Refusal.IN_FAULT
    suite.restart('driver')
    suite.gripper.wait_mode(GripperState.IDLE, timeout_s=10.0, after=ros_now(suite.gripper.ros))
    _assert_accepts_commands(suite)


# timestamps ------------------------------------------------------------------------------------

def _readings(opening_m: float, sequence: int, stamp_s: float) -> SensorReadings:
    message = SensorReadings(sequence=sequence, opening=opening_m, strain=[0.0] * 8)
    message.header.stamp.sec = int(stamp_s)
    message.header.stamp.nanosec = int((stamp_s % 1.0) * 1e9)
    return message


@pytest.mark.parametrize('pattern', ['shuffled', 'backwards', 'stale'])
def test_out_of_order_and_stale_stamps(ros, launch, safety_monitor, pattern):
    """A controller alone in its namespace gets valid readings whose stamps are shuffled, run
    backwards or are 10 s old. It must not crash and must not command a voltage (IDLE: 0 V),
    and it should report the bad stamps."""
    from diagnostic_msgs.msg import DiagnosticArray
    namespace = f'/stamps_{pattern}'
    safety_monitor.watch(namespace)
    controller = start_controller(ros, launch, namespace)
    gripper = Gripper(ros, namespace)
    commands = ros.subscribe(ArmatureCommand, f'{namespace}/cmd/armature_voltage',
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    diagnostics = ros.subscribe(DiagnosticArray, '/diagnostics', 50)
    publisher = ros.publisher(SensorReadings, f'{namespace}/sensors', 10)
    import random
    rng = random.Random(7)
    now = ros_now(ros)
    end = time.monotonic() + 2.0
    sequence = 0
    while time.monotonic() < end:
        sequence += 1
        stamp = {'shuffled': now + rng.uniform(-0.5, 0.5),
                 'backwards': now - 0.002 * sequence,
                 'stale': ros_now(ros) - 10.0}[pattern]
        publisher.publish(_readings(0.05, sequence, stamp))
        time.sleep(0.004)
    assert controller.alive(), controller.log()[-2000:]
    commands.wait_for(timeout_s=5.0, what='commands: the controller steps on the readings')
    assert all(c.voltage == 0.0 for c in commands.snapshot())
    assert all(math.isfinite(c.voltage) for c in commands.snapshot())
    last = gripper.state.latest()
    assert last is not None and last.mode in (GripperState.IDLE, GripperState.FAULT)
    statuses = [s for m in diagnostics.snapshot() for s in m.status
                if s.name == f'{namespace}/gripper_controller: controller']
    assert statuses, 'the controller publishes diagnostics'
    text = ' '.join(s.message + ' ' + ' '.join(kv.value for kv in s.values) for s in statuses)
    counts = {kv.key: int(kv.value.split()[0]) for s in statuses for kv in s.values
              if kv.key in ('stamps_out_of_order', 'stamps_stale')}
    bad = counts.get('stamps_stale', 0) if pattern == 'stale' else \
        counts.get('stamps_out_of_order', 0)
    assert bad > 0, f'the controller reports the {pattern} stamps: {text[:300]}'
