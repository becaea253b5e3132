"""Bring up parts of the suite for system tests, and talk to the virtual device."""
from __future__ import annotations

import os
import socket
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray

from gripper_common.qos import COMMAND_QOS
from gripper_msgs.msg import ArmatureCommand, GripperState, SensorReadings

from .processes import ManagedProcess, wait_until

# The driver's simulator with nothing between the fingers, 50 mm open.
OPEN_SIM = ('backend:=sim', 'sim.scenario:=none', 'sim.initial_opening_m:=0.05')


@dataclass
class Starting:
    """A process launched, and ``ready()``: wait until it serves. Processes of a suite are
    launched together and waited for in turn, so that one's start-up (imports, DDS discovery)
    overlaps the others'."""

    process: ManagedProcess
    ready: Callable[[], None]

    def started(self) -> ManagedProcess:
        self.ready()
        return self.process


def ready_all(startings: dict[str, Starting]) -> dict[str, ManagedProcess]:
    """Wait for each of ``startings`` (launched already); their processes by name."""
    return {name: starting.started() for name, starting in startings.items()}


def ros_args(namespace: str = '', params=(), params_file: str | None = None) -> list[str]:
    """A node's command line: ``--ros-args``, the namespace remap, the params file (as
    ``gripper up --params`` gives it), ``-p`` per ``name:=value``."""
    args = ['--ros-args']
    if namespace:
        args += ['-r', f'__ns:={namespace}']
    if params_file:
        args += ['--params-file', str(params_file)]
    for param in params:
        args += ['-p', param]
    return args


def launch_driver(ros, launch, *params: str, namespace: str = '', label: str = 'driver',
                  params_file: str | None = None) -> Starting:
    """Launch ``driver`` with ``name:=value`` parameters; ready once it publishes sensors."""
    process = launch('driver', *ros_args(namespace, params, params_file), label=label)
    prefix = namespace.rstrip('/') if namespace else ''

    def ready() -> None:
        ros.wait_ready(process, nodes=[f'{prefix}/gripper_driver'], topics=[f'{prefix}/sensors'])
        wait_publishing(ros, process, SensorReadings, f'{prefix}/sensors')
    return Starting(process, ready)


def start_driver(ros, launch, *params: str, namespace: str = '', label: str = 'driver'):
    """Start ``driver`` with ``name:=value`` parameters; wait until it publishes sensors."""
    return launch_driver(ros, launch, *params, namespace=namespace, label=label).started()


def start_refused(launch, executable: str, *params: str, timeout_s: float = 20.0):
    """Start ``executable`` with parameters it must refuse; return it once it has exited (its
    exit code is the caller's to judge). It runs under a node name of its own: a participant
    that exits a few tenths of a second after it was born can leave the others' graph only at
    its DDS lease's end, 20 s later (gripper_common/node_runner.py), and its services must not
    stand in for those of the next test's node."""
    args = ['--ros-args', '-r', f'__node:=refused_{executable}']
    for param in params:
        args += ['-p', param]
    process = launch(executable, *args, label=f'refused {executable}')
    process.wait(timeout_s)
    return process


def wait_publishing(ros, process, message_type, topic: str, timeout_s: float = 30.0) -> None:
    """Wait for a message on ``topic`` on a subscription made now, so from ``process``: the
    graph keeps the names of a process stopped a moment ago (the previous test's driver), so
    names on the graph do not prove that the new one is up."""
    probe = ros.subscribe(message_type, topic, maxlen=1)

    def received():
        if not process.alive():
            raise RuntimeError(f'{process.name} exited with {process.process.returncode}:\n'
                               + process.log()[-3000:])
        return probe.count > 0
    try:
        wait_until(received, timeout_s, f'{process.name} publishing on {topic}',
                   health=lambda: ros.check(waiting_on=probe))
    finally:
        ros.drop(probe.subscription)


def launch_estimator(ros, launch, namespace: str = '', label: str = 'estimator',
                     params_file: str | None = None) -> Starting:
    """Launch ``estimator``; ready once it serves ``tare``."""
    process = launch('estimator', *ros_args(namespace, (), params_file), label=label)
    return Starting(process, lambda: ros.wait_ready(
        process, services=[f'{namespace.rstrip("/")}/tare']))


def start_estimator(ros, launch, namespace: str = '', label: str = 'estimator'):
    return launch_estimator(ros, launch, namespace, label).started()


def launch_controller(ros, launch, namespace: str = '', label: str = 'controller',
                      params: tuple[str, ...] = (), params_file: str | None = None) -> Starting:
    """Launch ``controller`` with ``name:=value`` ``params``; ready once it serves its
    requests and publishes ``state``."""
    process = launch('controller', *ros_args(namespace, params, params_file), label=label)
    prefix = namespace.rstrip('/')

    def ready() -> None:
        ros.wait_ready(process, services=[f'{prefix}/set_opening', f'{prefix}/set_force',
                                          f'{prefix}/stop'])
        wait_publishing(ros, process, GripperState, f'{prefix}/state')
    return Starting(process, ready)


def start_controller(ros, launch, namespace: str = '', label: str = 'controller'):
    return launch_controller(ros, launch, namespace, label).started()


def start_suite(ros, launch, *driver_params: str, namespace: str = '',
                controller_params: tuple[str, ...] = (), estimator: bool = True):
    """Driver (with ``driver_params``), controller and estimator as processes, launched
    together; wait for each to serve."""
    startings = {'driver': launch_driver(ros, launch, *driver_params, namespace=namespace)}
    if estimator:
        startings['estimator'] = launch_estimator(ros, launch, namespace)
    startings['controller'] = launch_controller(ros, launch, namespace,
                                                params=controller_params)
    processes = ready_all(startings)
    del processes['driver']
    return processes


def start_composed(ros, launch, *driver_params: str, namespace: str = '',
                   controller_params: tuple[str, ...] = (), label: str = 'composed'):
    """The driver, estimator and controller as nodes of one process (``composed``), with
    the parameters of both given to all three; wait until they serve as :func:`start_suite`
    does. Returns ``{label: process}``."""
    process = launch('composed', *ros_args(namespace, (*driver_params, *controller_params)),
                     label=label)
    prefix = namespace.rstrip('/') if namespace else ''
    ros.wait_ready(process, nodes=[f'{prefix}/{name}' for name in
                                   ('gripper_driver', 'contact_estimator', 'gripper_controller')],
                   services=[f'{prefix}/tare', f'{prefix}/set_opening', f'{prefix}/set_force',
                             f'{prefix}/stop'])
    wait_publishing(ros, process, SensorReadings, f'{prefix}/sensors')
    wait_publishing(ros, process, GripperState, f'{prefix}/state')
    return {label: process}


class VirtualDevice:
    """A running ``virtual_device`` with its pty link and control socket."""

    def __init__(self, launch, *args: str) -> None:
        folder = tempfile.mkdtemp(prefix='gripper-vd-')
        self.link = os.path.join(folder, 'tty')
        self.control_path = os.path.join(folder, 'control')
        self.process = launch('virtual_device', '--link', self.link, '--control',
                              self.control_path, *args, label='virtual_device')
        wait_until(lambda: os.path.exists(self.link) and os.path.exists(self.control_path),
                   10.0, 'the virtual device to serve its pty')
        self._reply_path = os.path.join(folder, 'reply')
        self._socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self._socket.bind(self._reply_path)
        self._socket.settimeout(5.0)
        self._lock = threading.Lock()    # the test and the safety monitor both ask

    def control(self, command: str) -> str:
        with self._lock:
            self._socket.sendto(command.encode(), self.control_path)
            reply = self._socket.recv(4096).decode()
        assert reply.startswith('ok'), reply
        return reply

    def status(self) -> dict[str, float]:
        words = self.control('status').split()[1:]
        return {key: float(value) for key, value in (word.split('=') for word in words)}


class Commander:
    """Publishes armature voltages from the test process."""

    def __init__(self, ros, namespace: str = '') -> None:
        topic = f'{namespace.rstrip("/")}/cmd/armature_voltage' if namespace \
            else '/cmd/armature_voltage'
        self.clock = ros.node.get_clock()
        self.publisher = ros.publisher(ArmatureCommand, topic, COMMAND_QOS)
        self._matched = False

    def wait_matched(self, timeout_s: float = 10.0) -> None:
        """Wait until the driver's subscription has matched this publisher: commands published
        before discovery completes are lost, and a hold of a few tenths of a second would
        lose its start to it (measured here: a 0.5 s hold reached the driver 0.2 s late)."""
        if not self._matched:
            wait_until(lambda: self.publisher.get_subscription_count() > 0, timeout_s,
                       f'a subscriber of {self.publisher.topic_name}')
            self._matched = True

    def hold(self, voltage_v: float, seconds: float, period_s: float = 0.01) -> None:
        """Publishes ``voltage_v`` for ``seconds`` from when the driver hears it."""
        self.wait_matched()
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.publish(voltage_v)
            time.sleep(period_s)

    def hold_until(self, voltage_v: float, done, timeout_s: float, what: str,
                   period_s: float = 0.01) -> None:
        """Publishes ``voltage_v`` until ``done()``; a late first delivery costs no margin."""
        self.wait_matched(timeout_s)
        end = time.monotonic() + timeout_s
        while not done():
            if time.monotonic() > end:
                raise TimeoutError(f'timed out after {timeout_s} s commanding {voltage_v} V '
                                   f'waiting for {what}')
            self.publish(voltage_v)
            time.sleep(period_s)

    def publish(self, voltage_v: float) -> None:
        """One command, stamped now."""
        message = ArmatureCommand(voltage=voltage_v)
        message.header.stamp = self.clock.now().to_msg()
        self.publisher.publish(message)


def diagnostics_values(ros, name_suffix: str, required_key: str,
                       timeout_s: float = 5.0) -> dict[str, str]:
    """The key/values of the next /diagnostics status whose name ends with ``name_suffix``."""
    collector = ros.subscribe(DiagnosticArray, '/diagnostics', 10)

    def matching(message):
        return next((s for s in message.status if s.name.endswith(name_suffix) and
                     any(kv.key == required_key for kv in s.values)), None)
    status = matching(collector.wait_for(lambda m: matching(m) is not None, timeout_s,
                                         f'diagnostics of {name_suffix}'))
    return {kv.key: kv.value for kv in status.values} | {'_message': status.message,
                                                          '_level': status.level}


def driver_diagnostics(ros, timeout_s: float = 5.0) -> dict[str, str]:
    return diagnostics_values(ros, 'gripper_driver: driver', 'guard_accepted', timeout_s)


def sensors(ros, namespace: str = ''):
    topic = f'{namespace.rstrip("/")}/sensors' if namespace else '/sensors'
    return ros.subscribe(SensorReadings, topic)
