"""Every executable stops cleanly on SIGINT and on SIGTERM while it is busy (issue #18).

Clean: exit code 0, no traceback in its output, the motor at 0 V commanded by the driver
before it let go of the port (judged on the virtual device's own status), and an MCAP being
recorded finished and readable. Each stop is sent while the process works (the driver at
1 kHz on the serial path under a stream of commands, the controller in a move, the recorder
writing), and each wait is for an event with a bounded timeout.
"""
from __future__ import annotations

import math
import os
import re
import signal
import threading

import pytest

from gripper_msgs.msg import GripperState
from gripper_msgs.srv import SetOpening
from support.processes import wait_until
from support.suite import Commander, VirtualDevice, sensors, start_driver, start_suite

pytestmark = pytest.mark.system
BENCH_DIR = os.path.join(os.path.dirname(__file__), os.pardir, os.pardir, 'bench')
SIGNALS = [pytest.param(signal.SIGINT, id='SIGINT'), pytest.param(signal.SIGTERM, id='SIGTERM')]
# A stop (teardown included) takes well under a second on a quiet machine; the margin is
# for a loaded one.
EXIT_TIMEOUT_S = 20.0


def stop_with(process, sig: int) -> str:
    """Send ``sig``, wait for the exit; assert a clean one and return the process's log."""
    process.send(sig)
    code = process.wait(EXIT_TIMEOUT_S)
    log = process.log()
    assert code is not None, \
        f'{process.name} still running {EXIT_TIMEOUT_S:g} s after {sig.name}:\n{log[-3000:]}'
    assert code == 0, f'{process.name} exited with {code} on {sig.name}:\n{log[-3000:]}'
    assert 'Traceback' not in log, f'{process.name} on {sig.name}:\n{log[-3000:]}'
    return log


class CommandStream:
    """Publishes one voltage at 100 Hz from a thread until stopped: a controller that keeps
    commanding while the driver is told to stop."""

    def __init__(self, ros, voltage_v: float) -> None:
        self._commander = Commander(ros)
        self._voltage_v = voltage_v
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='command-stream', daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(0.01):
            self._commander.publish(self._voltage_v)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)


@pytest.mark.parametrize('sig', SIGNALS)
def test_serial_driver_zeroes_the_motor_then_stops(ros, launch, sig):
    device = VirtualDevice(launch, '--scenario', 'none', '--initial-opening', '0.05',
                           '--rate-hz', '1000')
    driver = start_driver(ros, launch, 'backend:=serial', f'serial.port:={device.link}',
                          'rate_hz:=1000.0')
    stream = CommandStream(ros, -3.0)
    try:
        wait_until(lambda: device.status()['voltage_v'] == pytest.approx(-3.0), 15.0,
                   'the device driven at -3 V through the driver')
        stop_with(driver, sig)
    finally:
        stream.close()
    status = device.status()
    assert status['last_command_v'] == 0.0, \
        f'the driver\'s last command frame was {status["last_command_v"]} V, not 0 V: {status}'
    assert status['voltage_v'] == 0.0, status
    # The device outlives the driver; it stops as cleanly, and removes its link.
    stop_with(device.process, sig)
    assert not os.path.lexists(device.link), 'the virtual device left its pty link behind'


@pytest.mark.parametrize('sig', SIGNALS)
def test_nodes_stop_cleanly_mid_move(ros, launch, sig):
    processes = start_suite(ros, launch, 'backend:=sim', 'sim.scenario:=none',
                            'sim.initial_opening_m:=0.06')
    driver = next(p for p in launch.processes if p.name == 'driver')
    state = ros.subscribe(GripperState, '/state', 10)
    state.wait_for(lambda m: m.mode == GripperState.IDLE and math.isfinite(m.opening), 20.0,
                   'the controller idle with sensor data')
    reply = ros.call(SetOpening, '/set_opening', SetOpening.Request(opening=0.01))
    assert reply.success, reply.message
    state.wait_for(lambda m: m.mode == GripperState.POSITIONING and
                   abs(m.armature_voltage) > 1.0, 10.0, 'the controller driving the move')
    # In the order `gripper up` stops them: the one commanding first.
    stop_with(processes['controller'], sig)
    stop_with(processes['estimator'], sig)
    stop_with(driver, sig)


@pytest.mark.parametrize('sig', SIGNALS)
def test_recorder_finishes_a_readable_mcap(ros, launch, tmp_path, sig):
    from mcap.reader import make_reader
    from mcap_ros2.reader import read_ros2_messages

    start_driver(ros, launch, 'backend:=sim', 'sim.scenario:=none')
    path = tmp_path / 'stopped.mcap'
    # Only the driver runs: the recorder waits its --timeout for `state` and `contact`.
    recorder = launch('gripper', '--namespace', '/', '--timeout', '10', 'record', str(path),
                      label='gripper-record')
    wait_until(lambda: re.search(r'recording \d+ topics', recorder.log()) or
               not recorder.alive(), 60.0, 'the recorder to open its window')
    assert recorder.alive(), recorder.log()
    # Messages that reached this process after the window opened reached the recorder's
    # reader too (same DDS, its queue holds 2 s); a stop writes what it has received.
    readings = sensors(ros)
    wait_until(lambda: readings.count >= 100, 20.0, '100 samples on /sensors',
               health=lambda: ros.check(waiting_on=readings))
    log = stop_with(recorder, sig)
    printed = {topic: int(count) for topic, count in
               re.findall(r'^\s+(/\S+): (\d+) messages', log, re.MULTILINE)}
    assert printed.get('/sensors', 0) > 0, log
    with open(path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics is not None, \
        'the MCAP has no summary: it was not finished'
    counts: dict[str, int] = {}
    for message in read_ros2_messages(str(path)):
        counts[message.channel.topic] = counts.get(message.channel.topic, 0) + 1
    assert counts.get('/sensors', 0) == printed['/sensors'], (counts, printed)
    assert summary.statistics.message_count == sum(printed.values()), (summary.statistics,
                                                                       printed)


def _processes_naming(word: str) -> list[str]:
    """Command lines of the live processes that contain ``word``."""
    found = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/cmdline', 'rb') as cmdline:
                text = cmdline.read().replace(b'\0', b' ').decode(errors='replace')
        except OSError:
            continue
        if word in text:
            found.append(text)
    return found


def test_bench_soak_stops_with_its_suite_on_sigterm(launch):
    """The bench that was seen to abort at exit: SIGTERM mid-measurement ends it with exit 0,
    no traceback, and no process of the suite it started left running."""
    namespace = '/bench_sigterm'
    bench = launch(os.path.join(BENCH_DIR, 'bench_soak.py'), '--duration', '120',
                   '--warmup', '1', '--backend', 'sim', '--rate-hz', '500',
                   '--namespace', namespace, '--domain-id', '97', script=True,
                   label='bench_soak')
    wait_until(lambda: 'measuring for' in bench.log(), 90.0, 'the soak measuring')
    log = stop_with(bench, signal.SIGTERM)
    assert 'interrupted' in log, log[-3000:]
    assert not [line for line in _processes_naming(namespace) if 'bench_soak' not in line], \
        _processes_naming(namespace)
