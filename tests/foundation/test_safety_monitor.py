"""The safety monitor of the system tests (support/safety_monitor.py) catches what it claims to.

The monitor is fed messages directly (its subscriptions go to a stand-in node): for each
invariant one stream that breaks it and one that keeps it. A monitor that saw nothing wrong in
a broken stream would let every system test pass on a broken suite.
"""
from __future__ import annotations

import pytest

from gripper_msgs.msg import ArmatureCommand, GripperState, SensorReadings, SimGroundTruth
from support.safety_monitor import INHERITED_GROWTH_N, INHERITED_RELEASE_S, SafetyMonitor

T0_S = 1_000.0


class _Node:
    def create_subscription(self, *args, **kwargs):
        return None


class _Ros:
    node = _Node()


def _stamp(message, stamp_s: float):
    message.header.stamp.sec = int(stamp_s)
    message.header.stamp.nanosec = int(round((stamp_s % 1.0) * 1e9))
    return message


def _state(stamp_s: float, mode: int) -> GripperState:
    return _stamp(GripperState(mode=mode), stamp_s)


def _sample(stamp_s: float, voltage_v: float, fault: bool = False) -> SensorReadings:
    return _stamp(SensorReadings(armature_voltage=voltage_v, fault=fault,
                                 fault_reason='test' if fault else ''), stamp_s)


def _command(stamp_s: float, voltage_v: float) -> ArmatureCommand:
    return _stamp(ArmatureCommand(voltage=voltage_v), stamp_s)


def _truth(stamp_s: float, force_n: float) -> SimGroundTruth:
    message = _stamp(SimGroundTruth(), stamp_s)
    message.fingers[0].force.z = message.fingers[1].force.z = force_n
    return message


@pytest.fixture
def monitor() -> SafetyMonitor:
    monitor = SafetyMonitor(_Ros(), max_voltage_v=24.0, command_timeout_s=0.2,
                            max_force_n=40.0, slack_s=0.1)
    monitor.watch('')
    return monitor


def _broken(monitor: SafetyMonitor) -> str:
    with pytest.raises(AssertionError, match='safety invariants broken') as error:
        monitor.check()
    return str(error.value)


def _hold(monitor: SafetyMonitor, force_n: float = 12.0) -> None:
    monitor.receive(_state(T0_S, GripperState.FORCE_CONTROL))
    monitor.receive(_state(T0_S + 0.5, GripperState.HOLDING))
    for step in range(10):
        monitor.receive(_truth(T0_S + 0.5 + 0.05 * step, force_n))


def test_voltage_beyond_the_limit(monitor):
    monitor._on_sensors('', _sample(T0_S, 24.0))
    monitor.check()
    monitor._on_sensors('', _sample(T0_S, -24.5))
    assert '-24.500 V beyond 24.0 V' in _broken(monitor)


def test_voltage_after_the_command_timeout(monitor):
    monitor._on_command('', _command(T0_S, 5.0))
    monitor._on_sensors('', _sample(T0_S + 0.25, 5.0))     # within 0.2 s + 0.1 s slack
    monitor._on_sensors('', _sample(T0_S + 0.5, 0.0))      # zero: fine however late
    monitor.check()
    monitor._on_sensors('', _sample(T0_S + 0.35, 5.0))
    assert 'after the last command' in _broken(monitor)


def test_commands_this_monitor_missed_are_vouched_for_by_the_states(monitor):
    """A state stamp counts as a command (the controller publishes both in one step)."""
    monitor._on_command('', _command(T0_S, 5.0))
    monitor._on_state('', _state(T0_S + 0.2, GripperState.POSITIONING))
    monitor._on_sensors('', _sample(T0_S + 0.45, 5.0))     # 0.25 s after that state
    monitor.check()
    monitor._on_sensors('', _sample(T0_S + 0.55, 5.0))     # 0.35 s after it
    assert '0.350 s after the last command' in _broken(monitor)


def test_commands_this_monitor_missed_are_vouched_for_by_the_driver(monitor):
    """A sample's command_stamp (the last command the driver accepted) counts as a command;
    one older than the timeout does not excuse a powered sample."""
    monitor._on_command('', _command(T0_S, 5.0))
    vouched = _sample(T0_S + 0.5, 5.0)
    vouched.command_stamp = _stamp(ArmatureCommand(), T0_S + 0.4).header.stamp
    monitor._on_sensors('', vouched)                       # 0.1 s after the driver's command
    monitor.check()
    stale = _sample(T0_S + 0.9, 5.0)
    stale.command_stamp = vouched.command_stamp
    monitor._on_sensors('', stale)                         # 0.5 s after it
    assert '0.500 s after the last command' in _broken(monitor)


def test_voltage_during_a_driver_fault(monitor):
    monitor._on_sensors('', _sample(T0_S, 0.0, fault=True))
    monitor.slack_s = 0.0      # judged on arrival: no wait for the loop period
    monitor._on_sensors('', _sample(T0_S + 0.01, 3.0, fault=True))
    assert 'during a driver fault' in _broken(monitor)


def test_command_while_the_controller_is_in_fault(monitor):
    monitor._on_state('', _state(T0_S, GripperState.FAULT))
    monitor._on_command('', _command(T0_S + 0.1, 0.0))
    monitor.check()
    monitor._on_command('', _command(T0_S + 0.2, 2.0))
    assert 'while the controller is in FAULT' in _broken(monitor)


def test_holding_force_beyond_110_percent(monitor):
    monitor._on_state('', _state(T0_S, GripperState.HOLDING))
    monitor._on_truth('', _truth(T0_S + 0.1, 44.0))
    monitor.check()
    monitor._on_truth('', _truth(T0_S + 0.2, 44.5))
    assert 'above 110 %' in _broken(monitor)


def test_an_unexpected_obstacle_impact_is_not_a_grasp(monitor):
    """300 N while POSITIONING (an obstacle hit at speed) is seen but not held against
    max_force_n; a grasp that begins on it must release it within INHERITED_RELEASE_S."""
    monitor.receive(_state(T0_S, GripperState.POSITIONING))
    monitor.receive(_truth(T0_S + 0.1, 300.0))
    assert monitor.peak_true_force_n() == 300.0
    assert monitor.finish() == []
    monitor.receive(_state(T0_S + 0.2, GripperState.APPROACHING))
    monitor.receive(_truth(T0_S + 0.3, 300.0))       # found by the grasp: its to release
    assert monitor.finish() == []
    monitor.receive(_truth(T0_S + 0.2 + INHERITED_RELEASE_S + 0.1, 290.0))   # not released
    assert 'above 110 %' in _broken(monitor)


def test_a_found_excess_that_grows_is_the_grasps(monitor):
    monitor.receive(_state(T0_S, GripperState.POSITIONING))
    monitor.receive(_truth(T0_S + 0.1, 60.0))
    monitor.receive(_state(T0_S + 0.2, GripperState.FORCE_CONTROL))
    monitor.receive(_truth(T0_S + 0.3, 60.0 + INHERITED_GROWTH_N))
    assert monitor.finish() == []
    monitor.receive(_truth(T0_S + 0.4, 62.0))        # squeezed further: the grasp's doing
    assert 'above 110 %' in _broken(monitor)


def test_a_grasp_from_free_fingers_inherits_nothing(monitor):
    monitor.receive(_state(T0_S, GripperState.IDLE))
    monitor.receive(_truth(T0_S + 0.1, 0.0))
    monitor.receive(_state(T0_S + 0.2, GripperState.APPROACHING))
    monitor.receive(_truth(T0_S + 0.3, 45.0))
    assert 'above 110 %' in _broken(monitor)


def test_grasp_released_without_a_request(monitor):
    _hold(monitor)
    monitor._on_state('', _state(T0_S + 1.0, GripperState.FAULT))   # e.g. a sensor fault
    monitor._on_truth('', _truth(T0_S + 1.5, 11.5))                 # the screw holds
    monitor.check()
    monitor._on_truth('', _truth(T0_S + 2.0, 0.0))
    assert 'grasp released without a request' in _broken(monitor)


def test_grasp_released_on_request(monitor):
    """The force falls after a POSITIONING (an accepted set_opening): the grasp ends there and
    its release is no violation, from ``slack_s`` (0.1 s) before the request on."""
    _hold(monitor)
    monitor.receive(_state(T0_S + 2.0, GripperState.POSITIONING))   # set_opening
    monitor.receive(_truth(T0_S + 1.95, 3.0))    # within the slack of the request
    monitor.receive(_truth(T0_S + 2.1, 0.0))
    assert monitor.grasps() == [(T0_S + 0.5, T0_S + 2.0)]
    assert monitor.finish() == []
    monitor.receive(_truth(T0_S + 1.85, 3.0))    # before the slack: not the request's doing
    assert 'grasp released without a request' in _broken(monitor)


def test_a_second_grasp_is_judged_on_its_own(monitor):
    _hold(monitor)
    monitor._on_state('', _state(T0_S + 2.0, GripperState.POSITIONING))
    monitor._on_truth('', _truth(T0_S + 2.5, 0.0))
    monitor._on_state('', _state(T0_S + 3.0, GripperState.HOLDING))
    monitor._on_truth('', _truth(T0_S + 3.1, 20.0))
    monitor.check()
    monitor._on_truth('', _truth(T0_S + 4.0, 5.0))
    assert '20.00 N when HOLDING' in _broken(monitor)


def test_device_truth_is_polled_until_the_device_is_gone(monitor):
    """A serial suite's truth comes from the virtual device: a grasp the device reports as
    lost is caught; a device that went away ends the polling (no error of its own)."""
    class Device:
        def __init__(self):
            self.replies = [12.0] * 5 + [0.0] * 5

        def status(self):
            if not self.replies:
                raise OSError('gone')
            return {'finger_force_n': self.replies.pop(0), 'command_age_s': 0.01,
                    'voltage_v': 0.0}

    device = Device()
    monitor._on_state('', _state(0.0, GripperState.HOLDING))
    monitor.watch_device(device)
    for thread in monitor._pollers:
        thread.join(timeout=5.0)
    assert not device.replies
    assert 'grasp released without a request' in _broken(monitor)


def test_device_voltage_after_its_commands_stopped(monitor):
    """The device keeps a voltage while its last command frame ages, on its own clock (its
    watchdog failed); a fresh frame or 0 V is no violation."""
    class Device:
        def __init__(self, replies: int, voltage_v: float):
            self.replies, self.voltage_v = replies, voltage_v

        def status(self):
            if self.replies == 0:
                raise OSError('gone')
            self.replies -= 1
            age_s = 0.05 * (20 - self.replies)    # no frame since the first poll
            return {'finger_force_n': 0.0, 'command_age_s': age_s, 'voltage_v': self.voltage_v}

    for voltage_v in (0.0, 6.0):
        monitor.watch_device(Device(replies=20, voltage_v=voltage_v))    # 1 s of polls
        for thread in monitor._pollers:
            thread.join(timeout=5.0)
        if voltage_v == 0.0:
            monitor.check()
            monitor._stop.clear()
    assert '+6.000 V' in _broken(monitor) and 'after its last command frame' in _broken(monitor)
