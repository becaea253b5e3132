"""The driver with its built-in simulator, as a process over DDS, driven as a user would."""
from __future__ import annotations

import math
import pathlib
import signal
import time

import pytest
from rclpy.duration import Duration
from std_msgs.msg import Header

from gripper_common.stamps import stamp_s
from gripper_msgs.msg import ArmatureCommand, SimGroundTruth
from support.processes import wait_until
from support.suite import Commander, driver_diagnostics, sensors, start_driver, start_refused

pytestmark = pytest.mark.system
COMMANDER = str(pathlib.Path(__file__).resolve().parents[1] / 'support' / 'voltage_commander.py')


@pytest.fixture
def driver(ros, launch):
    return start_driver(ros, launch, 'backend:=sim', 'sim.scenario:=none',
                        'command_timeout_s:=0.2')


def test_publishes_sensors_one_per_sample(ros, driver):
    readings = sensors(ros)
    first = readings.wait_for(timeout_s=10.0)
    assert len(first.strain) == 8 and not first.fault
    assert first.opening == pytest.approx(0.0744, abs=5e-4)
    # joint_states is the controller's (it has the force); the driver reads no higher layer
    assert ros.node.count_publishers('/joint_states') == 0
    assert ros.node.count_subscribers('/contact') == 0
    readings.clear()
    time.sleep(1.0)
    sequences = [m.sequence for m in readings.snapshot()]
    # (the achieved rate is a benchmark figure, bench/bench_driver.py, not asserted here)
    assert len(sequences) > 10
    assert sequences == sorted(set(sequences)), 'one message per sample, in order'


def test_voltage_moves_the_opening_and_stops_when_commands_stop(ros, driver):
    readings = sensors(ros)
    truth = ros.subscribe(SimGroundTruth, '/sim/ground_truth')
    start = readings.wait_for(timeout_s=10.0).opening
    Commander(ros).hold(-24.0, 1.0)
    last_command_s = time.monotonic()
    moving = readings.latest()
    assert moving.armature_voltage == pytest.approx(-24.0)
    assert start - moving.opening > 0.005, 'closing at about 8.9 mm/s'
    readings.wait_for(lambda m: m.armature_voltage == 0.0, 2.0, 'voltage back to zero')
    assert time.monotonic() - last_command_s < 0.2 + 0.15
    time.sleep(0.5)  # the fingers coast to rest (mechanical time constant 91 ms)
    resting = truth.latest()
    time.sleep(0.5)
    assert truth.latest().opening == pytest.approx(resting.opening, abs=2e-5)
    assert truth.latest().armature_voltage == 0.0


def test_each_sample_says_which_command_its_timeout_counts_from(ros, driver):
    """command_stamp: the accepted command's own stamp (a command that waited is that much
    older), or its arrival when it has none; a refused command changes nothing."""
    readings = sensors(ros)
    assert readings.wait_for(timeout_s=10.0).command_stamp.sec == 0, 'no command yet'
    commander = Commander(ros)
    commander.wait_matched()
    issued = ros.node.get_clock().now() - Duration(seconds=0.05)
    commander.publisher.publish(ArmatureCommand(voltage=-3.0, header=Header(stamp=issued.to_msg())))
    reported = readings.wait_for(lambda m: m.command_stamp.sec != 0, 5.0, 'a command stamp')
    assert (reported.command_stamp.sec, reported.command_stamp.nanosec) == \
        (issued.to_msg().sec, issued.to_msg().nanosec)
    commander.publisher.publish(ArmatureCommand(voltage=math.nan))
    before_s = time.time()
    commander.publisher.publish(ArmatureCommand(voltage=-3.0))      # unstamped
    arrived = readings.wait_for(lambda m: stamp_s(m.command_stamp) >= before_s, 5.0,
                                'the unstamped command timed from its arrival')
    assert stamp_s(arrived.command_stamp) - before_s < 1.0


def test_clamp_and_non_finite_refusal(ros, driver):
    readings = sensors(ros)
    commander = Commander(ros)
    commander.hold(-30.0, 0.3)
    assert min(m.armature_voltage for m in readings.snapshot()) == pytest.approx(-24.0)
    commander.hold(5.0, 0.3)
    commander.hold(math.nan, 0.1)
    commander.hold(math.inf, 0.1)
    # 20 non-finite commands were sent; diagnostics come at their own rate, so wait for them
    wait_until(lambda: int(driver_diagnostics(ros)['guard_refused_non_finite']) >= 10, 15.0,
               'at least 10 non-finite commands counted on /diagnostics')
    values = driver_diagnostics(ros)
    assert int(values['guard_clamped']) >= 10
    assert all(abs(m.armature_voltage) <= 24.0 for m in readings.snapshot())


def test_slew_rate_limits_the_applied_voltage(ros, launch):
    start_driver(ros, launch, 'backend:=sim', 'sim.scenario:=none', 'slew_rate_v_per_s:=100.0')
    readings = sensors(ros)
    readings.wait_for(timeout_s=10.0)
    # until the slew has carried the voltage past -15 V (0.15 s of commands without a gap
    # longer than the command timeout, which zeroes at once), then 0.1 s more at -20 V
    commander = Commander(ros)
    commander.hold_until(-20.0, lambda: readings.latest().armature_voltage < -15.0, 10.0,
                         'the applied voltage slewed past -15 V')
    commander.hold(-20.0, 0.1)
    messages = readings.snapshot()
    voltages = [m.armature_voltage for m in messages]
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in messages]
    for k in range(1, len(messages) - 1):
        if voltages[k + 1] == 0.0:
            # the command timeout zeroes at once, by design (safety.py): on a loaded machine
            # the commands of a 0.5 s hold can pause longer than command_timeout_s
            continue
        # the voltage in sample k+1 was computed one loop period before it was sampled, so the
        # change from sample k is bounded by the slew over the two periods around k
        assert abs(voltages[k + 1] - voltages[k]) <= 100.0 * (stamps[k + 1] - stamps[k - 1]) \
            + 1e-9


def test_watchdog_when_the_commanding_process_is_killed(ros, driver, launch):
    readings = sensors(ros)
    commander = launch(COMMANDER, '-10.0', script=True, label='commander')
    readings.wait_for(lambda m: m.armature_voltage == pytest.approx(-10.0), 20.0,
                      'the commander\'s voltage applied')
    commander.send(signal.SIGKILL)
    killed_s = time.monotonic()
    readings.wait_for(lambda m: m.armature_voltage == 0.0, 2.0, 'voltage zero after the kill')
    assert time.monotonic() - killed_s < 0.2 + 0.2


def test_does_not_drive_into_the_open_end_stop(ros, driver):
    readings = sensors(ros)
    readings.wait_for(timeout_s=10.0)
    Commander(ros).hold(24.0, 0.5)
    values = driver_diagnostics(ros)
    assert int(values['guard_end_stop_blocks']) > 0
    assert all(m.armature_voltage <= 0.0 for m in readings.snapshot())


@pytest.mark.parametrize('param,named', [('rate_hz:=5000.0', 'rate_hz'),
                                         ('backend:=bogus', 'unknown backend'),
                                         ('strain_gains:=[1.0,1.0]', 'strain_gains'),
                                         ('command_timeout_s:=0.0', 'command_timeout_s')])
def test_bad_parameters_refused_at_start_up(launch, param, named):
    process = start_refused(launch, 'driver', param)
    assert process.process.returncode == 2
    assert named in process.log()


def test_lifecycle_deactivate_zeroes_and_stops_publishing(ros, driver):
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    readings = sensors(ros)
    readings.wait_for(timeout_s=10.0)
    reply = ros.call(ChangeState, '/gripper_driver/change_state',
                     ChangeState.Request(transition=Transition(id=Transition.TRANSITION_DEACTIVATE)))
    assert reply.success
    assert ros.call(GetState, '/gripper_driver/get_state', GetState.Request()).current_state.label \
        == 'inactive'
    time.sleep(0.3)
    readings.clear()
    time.sleep(0.5)
    assert readings.snapshot() == []
    reply = ros.call(ChangeState, '/gripper_driver/change_state',
                     ChangeState.Request(transition=Transition(id=Transition.TRANSITION_ACTIVATE)))
    assert reply.success
    wait_until(readings.latest, 5.0, 'sensors again after activate')
