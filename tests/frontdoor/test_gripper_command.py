"""The `gripper` command as a user runs it: up, set-opening, refusals, status, record, replay."""
from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys

import pytest
from rclpy.qos import qos_profile_sensor_data

from gripper_control.modes import Refusal
from gripper_estimation.tare import TareEvidence
from gripper_msgs.msg import ContactEstimate, GripperState, SensorReadings
from support.processes import executable, wait_until

pytestmark = pytest.mark.system
NAMESPACE = '/cli_test'


def gripper(*args: str, timeout_s: float = 40.0, wait_s: float = 8.0) \
        -> subprocess.CompletedProcess:
    """``gripper --timeout wait_s ...`` in NAMESPACE."""
    return subprocess.run([executable('gripper'), '--namespace', NAMESPACE, '--timeout',
                           str(wait_s), *args], capture_output=True, text=True,
                          timeout=timeout_s)


def test_no_suite_running_is_a_clear_error_not_a_hang():
    result = gripper('set-opening', '0.03', wait_s=2.0)
    assert result.returncode == 3
    assert 'is the suite running' in result.stderr


@pytest.mark.parametrize('args,message', [(('set-opening', 'nan'), 'not a finite number'),
                                          (('set-opening', 'abc'), 'not a number'),
                                          (('set-force',), 'give a force'),
                                          (('set-force', '5', '--level', 'low'), 'one of them'),
                                          (('set-force', '5', '--slip-reflex', 'maybe'),
                                           'invalid choice')])
def test_bad_arguments_exit_2(args, message):
    result = gripper(*args)
    assert result.returncode == 2 and message in result.stderr


@pytest.fixture(scope='module')
def suite(tmp_path_factory):
    from support.processes import ManagedProcess
    process = ManagedProcess('gripper-up', [executable('gripper'), '--namespace', NAMESPACE, 'up',
                                            '--backend', 'sim', '--scenario', 'centred'],
                             log_dir=tmp_path_factory.mktemp('up'))
    try:
        wait_until(lambda: gripper('status', timeout_s=20).returncode == 0 or
                   not process.alive(), 60.0, 'gripper up to serve')
        assert process.alive(), process.log()
        yield process
    finally:
        process.stop(timeout_s=20.0)


def test_status_lists_the_nodes(suite):
    result = gripper('status')
    assert result.returncode == 0, result.stderr
    for node in ('gripper_driver', 'gripper_controller', 'contact_estimator'):
        assert f'{node}' in result.stdout
    assert 'NOT RUNNING' not in result.stdout


def test_set_opening_moves_and_refusals_are_shown(ros, suite):
    states = ros.subscribe(GripperState, f'{NAMESPACE}/state', 10)
    states.wait_for(lambda m: m.mode == GripperState.IDLE, 30.0, 'the controller idle')
    result = gripper('set-opening', '0.06')
    assert result.returncode == 0, result.stderr
    assert 'moving to 0.0600 m' in result.stdout
    states.wait_for(lambda m: m.at_target and abs(m.opening - 0.06) < 5e-4, 20.0, 'at 6 cm')
    refused = gripper('set-opening', '0.5')
    assert refused.returncode == 1
    assert f'{Refusal.OUT_OF_STROKE}: ' in refused.stderr


def test_tare_and_tare_free(ros, suite):
    """With the fingers at 6 cm (the open quarter of the stroke, nothing between them) `tare`
    is accepted on the opening's evidence; `tare-free` on the user's word; each says which."""
    states = ros.subscribe(GripperState, f'{NAMESPACE}/state', 10)
    assert gripper('set-opening', '0.06').returncode == 0
    states.wait_for(lambda m: m.at_target and abs(m.opening - 0.06) < 5e-4, 20.0, 'at 6 cm')
    # The tare judges its last 200 readings: accepted once all of them are at the open end
    # (a refusal changes nothing, so asking again is safe).
    replies = []
    wait_until(lambda: replies.append(gripper('tare')) or replies[-1].returncode == 0, 20.0,
               'tare accepted with the fingers open')
    assert f'{TareEvidence.FREE_BY_OPENING}: ' in replies[-1].stdout, replies[-1].stdout
    result = gripper('tare-free')
    assert result.returncode == 0, result.stderr
    assert f'{TareEvidence.FREE_BY_USER}: ' in result.stdout, result.stdout
    # Tared and free, `status` shows the estimator's reading of each finger and that it lies
    # within the estimator's own 2 sigma of zero (gripper_bringup.force_reading).
    status = gripper('status')
    assert status.returncode == 0, status.stderr
    line = next(text for text in status.stdout.splitlines() if text.startswith('holding force'))
    assert line.startswith('holding force: none, fingers free (f1 '), line
    assert 'zero within 2 sigma; tared at t=' in line, line


def test_set_force_with_the_slip_reflex(ros, suite):
    """`set-force --slip-reflex on` arms the reflex (the state says so), the grasp holds, and
    `echo contact` shows the slip warning of the held object; then the fingers open again."""
    states = ros.subscribe(GripperState, f'{NAMESPACE}/state', 10)
    result = gripper('set-force', '5', '--width', '0.03', '--slip-reflex', 'on')
    assert result.returncode == 0, result.stderr
    assert 'slip reflex on' in result.stdout, result.stdout
    states.wait_for(lambda m: m.mode == GripperState.HOLDING and m.slip_reflex, 40.0,
                    'HOLDING with the reflex armed')
    contact = ros.subscribe(ContactEstimate, f'{NAMESPACE}/contact', 10)
    contact.wait_for(lambda m: math.isfinite(m.face_load), 10.0, 'the held grasp tracked')
    echo = gripper('echo', 'contact', '--count', '1')
    assert echo.returncode == 0, echo.stderr
    assert 'face load' in echo.stdout and 'friction use' in echo.stdout, echo.stdout
    assert gripper('set-opening', '0.06').returncode == 0
    states.wait_for(lambda m: m.at_target and not m.slip_reflex, 20.0, 'open again, disarmed')


def test_echo_prints_messages(suite):
    result = gripper('echo', 'state', '--count', '3')
    assert result.returncode == 0, result.stderr
    assert len(result.stdout.strip().splitlines()) == 3


def test_record_and_replay(suite, tmp_path):
    path = tmp_path / 'run.mcap'
    result = gripper('record', str(path), '--duration', '3')
    assert result.returncode == 0, result.stderr
    assert f'{NAMESPACE}/sensors:' in result.stdout
    counts = {line.split(':')[0].strip(): int(line.split(':')[1].split()[0])
              for line in result.stdout.splitlines() if line.startswith('  /')}
    assert counts[f'{NAMESPACE}/sensors'] > 100 and counts[f'{NAMESPACE}/state'] > 10
    from mcap_ros2.reader import read_ros2_messages
    topics = {m.channel.topic for m in read_ros2_messages(str(path))}
    assert {f'{NAMESPACE}/sensors', f'{NAMESPACE}/contact', f'{NAMESPACE}/state'} <= topics
    replay = subprocess.run([sys.executable, '-m', 'gripper_estimation.replay', str(path),
                             '--every', '1000'], capture_output=True, text=True, timeout=120)
    assert replay.returncode == 0, replay.stderr
    assert 'sensor samples replayed with method model' in replay.stdout


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_signal_stops_every_process_cleanly(ros, tmp_path, sig):
    """Ctrl-C or `kill -TERM` on `gripper up` (the virtual device, the serial driver, the
    estimator, the controller): every process stops, none with a traceback or an error code."""
    from support.processes import ManagedProcess
    namespace = f'/cli_stop_{sig.name.lower()}'
    process = ManagedProcess(f'gripper-up-{sig.name}', [executable('gripper'), '--namespace',
                                                       namespace, 'up'], log_dir=tmp_path)
    # The driver at work on the device, and the controller stepping on its samples.
    sensors = ros.subscribe(SensorReadings, f'{namespace}/sensors', qos_profile_sensor_data)
    states = ros.subscribe(GripperState, f'{namespace}/state', 10)

    def publishing() -> bool:
        if not process.alive():
            raise AssertionError(f'gripper up exited with {process.process.returncode}:\n'
                                 + process.log())
        return sensors.count > 0 and states.count > 0
    try:
        wait_until(publishing, 90.0,
                   f'gripper up publishing {namespace}/sensors and {namespace}/state')
        process.send(sig)
        code = process.wait(60.0)
    finally:
        process.stop(timeout_s=20.0)
    log = process.log()
    assert code == 0, f'gripper up exited with {code} on {sig.name}:\n{log}'
    assert 'all processes stopped' in log, log
    assert 'Traceback' not in log, log
    assert 'stopped with exit code' not in log and 'did not stop' not in log, log
    pids = [int(pid) for pid in re.findall(r'started \S+ \(pid (\d+)\)', log)]
    assert len(pids) == 4, log
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    left = subprocess.run(['pgrep', '-f', f'__ns:={namespace}'], capture_output=True, text=True)
    assert left.stdout.strip() == '', 'no node of the suite is left running'
