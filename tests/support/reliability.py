"""Helpers of the reliability tests: the serial suite behind a virtual device, a user's view of
the controller, and a /diagnostics watch.

The suite is the one a user runs on hardware: ``virtual_device`` serving a pty, the driver
with ``backend:=serial`` on it, the estimator and the controller, all as processes. Truth is
read from the device (``VirtualDevice.status()``), never from the suite's own topics.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from gripper_common.stamps import header_stamp_s
from gripper_msgs.msg import GripperState
from gripper_msgs.srv import SetForce, SetOpening

from .processes import wait_until
from .suite import (
    Starting,
    VirtualDevice,
    launch_controller,
    launch_driver,
    launch_estimator,
    ready_all,
    sensors,
    start_controller,
    start_estimator,
)

MODES = {v: k for k, v in vars(GripperState).items() if k.isupper() and isinstance(v, int)}
# The default 'centred' 3 cm bolted object, fingers 2 mm from it.
GRASP_DEVICE_ARGS = ('--scenario', 'centred', '--initial-opening', '0.034')
# Fast reconnect and recovery keep the tests short; the rest are the driver's defaults.
SERIAL_DRIVER_PARAMS = ('backend:=serial', 'serial.reconnect_s:=0.1', 'fault_recovery_s:=0.3')
RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
START_M = 0.036        # where each fault test starts: 6 mm clear of the 3 cm object


def start_serial_suite(ros, launch, device: VirtualDevice, *driver_params: str,
                       namespace: str = '', estimator: bool = True,
                       controller: bool = True, params_file: str | None = None) -> dict:
    """Driver (serial, on ``device``), estimator and controller, launched together (each
    given ``params_file``); wait for the driver's samples and the others' services."""
    startings = {'driver': launch_serial_driver(ros, launch, device, *driver_params,
                                                namespace=namespace, params_file=params_file)}
    if estimator:
        startings['estimator'] = launch_estimator(ros, launch, namespace,
                                                  params_file=params_file)
    if controller:
        startings['controller'] = launch_controller(ros, launch, namespace,
                                                    params_file=params_file)
    return ready_all(startings)


def watched_serial_suite(ros, launch, safety_monitor, *device_args: str):
    """A virtual device started with ``device_args`` under the safety monitor (its truth
    from the device), the serial suite on it, and a :class:`Gripper` once the controller is
    IDLE with sensor data: (device, processes, gripper)."""
    device = VirtualDevice(launch, *device_args)
    safety_monitor.watch_device(device)
    processes = start_serial_suite(ros, launch, device)
    gripper = Gripper(ros)
    gripper.wait_idle_with_data()
    return device, processes, gripper


def launch_serial_driver(ros, launch, device: VirtualDevice, *driver_params: str,
                         namespace: str = '', label: str = 'driver',
                         params_file: str | None = None) -> Starting:
    return launch_driver(ros, launch, *SERIAL_DRIVER_PARAMS, f'serial.port:={device.link}',
                         *driver_params, namespace=namespace, label=label,
                         params_file=params_file)


class DiagnosticsWatch:
    """One /diagnostics subscription for a test; finds the latest status of a node."""

    def __init__(self, ros) -> None:
        self.collector = ros.subscribe(DiagnosticArray, '/diagnostics', RELIABLE, maxlen=2000)

    @staticmethod
    def _status(message, suffix: str):
        return next((s for s in message.status if s.name.endswith(suffix)), None)

    def wait(self, suffix: str, predicate=lambda values: True, timeout_s: float = 8.0,
             what: str = '') -> dict[str, str]:
        """The key/values (plus ``_message`` and ``_level``) of a status named ``...suffix``
        that satisfies ``predicate``, received from now on or already."""
        def values_of(message, predicate=predicate):
            status = self._status(message, suffix)
            if status is None:
                return None
            values = {kv.key: kv.value for kv in status.values}
            values.update(_message=status.message, _level=int.from_bytes(status.level, 'little')
                          if isinstance(status.level, bytes) else int(status.level))
            return values if predicate(values) else None
        try:
            message = self.collector.wait_for(lambda m: values_of(m) is not None, timeout_s,
                                              what or f'diagnostics of {suffix}')
        except TimeoutError as error:
            seen = [values_of(m, lambda values: True) for m in self.collector.snapshot()]
            seen = [values for values in seen if values is not None]
            raise TimeoutError(f'{error}; the last status of {suffix}: '
                               f'{seen[-1] if seen else "none"}') from None
        return values_of(message)

    def fresh(self, suffix: str, predicate=lambda values: True, timeout_s: float = 8.0,
              what: str = '') -> dict[str, str]:
        """Like :meth:`wait`, but only statuses received after this call."""
        self.collector.clear()
        return self.wait(suffix, predicate, timeout_s, what)


class Gripper:
    """What a user of one namespace sees and calls: state, sensors, services."""

    def __init__(self, ros, namespace: str = '') -> None:
        self.ros = ros
        self.prefix = namespace.rstrip('/')
        self.state = ros.subscribe(GripperState, f'{self.prefix}/state', RELIABLE, maxlen=5000)
        self.sensors = sensors(ros, namespace)

    def wait_mode(self, *modes: int, timeout_s: float = 10.0, after: float | None = None):
        names = '/'.join(MODES[m] for m in modes)
        return self.state.wait_for(
            lambda m: m.mode in modes and (after is None or header_stamp_s(m) > after), timeout_s,
            f'controller mode {names} (last: {self.describe()})')

    def describe(self) -> str:
        last = self.state.latest()
        return 'no state' if last is None else f'{MODES[last.mode]} ({last.detail})'

    def mode(self) -> int | None:
        last = self.state.latest()
        return None if last is None else last.mode

    def wait_idle_with_data(self, timeout_s: float = 20.0):
        return self.state.wait_for(lambda m: m.mode == GripperState.IDLE and
                                   math.isfinite(m.opening), timeout_s,
                                   f'the controller IDLE with sensor data ({self.describe()})')

    def set_opening(self, opening: float):
        return self.ros.call(SetOpening, f'{self.prefix}/set_opening',
                             SetOpening.Request(opening=opening))

    def set_force(self, force: float = 0.0, level: int = 0, width: float = 0.0):
        return self.ros.call(SetForce, f'{self.prefix}/set_force', SetForce.Request(
            force=force, level=level, expected_width=width))

    def stop(self):
        """``stop``; once accepted, wait for the IDLE state it brings (the reply can come
        before the state the controller publishes on its next step)."""
        after = ros_now(self.ros)
        reply = self.ros.call(Trigger, f'{self.prefix}/stop', Trigger.Request())
        if reply.success:
            self.wait_mode(GripperState.IDLE, timeout_s=5.0, after=after)
        return reply

    def grasp(self, device: VirtualDevice | None, level: int = SetForce.Request.MEDIUM,
              timeout_s: float = 30.0):
        """set_force(level, expected_width 3 cm) and wait for HOLDING; return the state. A
        grasp that a fault ended on the way (on a loaded machine the sensor stream can stall
        past the controller's 0.5 s stale limit; the controller then drops the grasp, as it
        must) is asked again once the controller takes requests."""
        deadline = time.monotonic() + timeout_s
        while True:
            reply = self.set_force(level=level, width=0.03)
            after = ros_now(self.ros)     # states stamped from now on follow the request
            if reply.success:
                ended = self.state.wait_for(
                    lambda m, after=after: header_stamp_s(m) > after and m.mode in (
                        GripperState.HOLDING, GripperState.IDLE, GripperState.FAULT),
                    max(0.5, deadline - time.monotonic()),
                    f'controller mode HOLDING ({self.describe()})')
                if ended.mode == GripperState.HOLDING:
                    return ended
            assert time.monotonic() < deadline, \
                f'the grasp: {reply.message}; {self.describe()}'
            time.sleep(0.2)

    def move_to(self, device: VirtualDevice, opening: float, timeout_s: float = 15.0,
                tolerance_m: float = 5e-4) -> None:
        """set_opening and wait until the device's fingers are there at 0 V. A move that a
        fault ended on the way (a restarted driver's first samples, a link still paused) is
        asked again once the controller takes requests again."""
        deadline = time.monotonic() + timeout_s

        def arrived() -> bool:
            status = device.status()
            return abs(status['opening_m'] - opening) < tolerance_m and \
                status['voltage_v'] == 0.0
        while True:
            reply = self.set_opening(opening)
            if reply.success:
                after = ros_now(self.ros)
                ended = self.state.wait_for(
                    lambda m, after=after: header_stamp_s(m) > after and (
                        m.mode != GripperState.POSITIONING or m.at_target),
                    max(0.5, deadline - time.monotonic()),
                    f'the move to {opening} m to end ({self.describe()})')
                if ended.mode in (GripperState.POSITIONING, GripperState.IDLE,
                                  GripperState.STOPPED_ON_CONTACT) and arrived():
                    return
                if ended.mode == GripperState.POSITIONING:
                    wait_until(arrived, max(0.5, deadline - time.monotonic()),
                               f'the fingers at {opening} m at 0 V ({self.describe()})',
                               period_s=0.05)
                    return
            assert time.monotonic() < deadline, \
                f'the move to {opening} m: {reply.message}; {self.describe()}'
            time.sleep(0.2)


def ros_now(ros) -> float:
    return ros.node.get_clock().now().nanoseconds * 1e-9


def true_openings(device: VirtualDevice, seconds: float, period_s: float = 0.05) -> list[float]:
    """The device's true opening, sampled for ``seconds``."""
    values = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        values.append(device.status()['opening_m'])
        time.sleep(period_s)
    return values




@dataclass
class Rig:
    """One serial suite of a fault test: the device, the suite's processes (by role), the
    user's view and the /diagnostics watch."""
    device: VirtualDevice
    processes: dict
    gripper: Gripper
    diagnostics: DiagnosticsWatch
    launch: object
    notes: list = field(default_factory=list)

    def recover(self) -> None:
        """Faults off, the suite IDLE at ``START_M`` and the device at 0 V."""
        device, gripper = self.device, self.gripper
        device.control('clear')
        device.control('rate 500')
        self.stop_out_of_fault()
        if abs(device.status()['opening_m'] - START_M) > 1e-3:
            gripper.move_to(device, START_M, tolerance_m=1e-3)
            if gripper.mode() != GripperState.IDLE:
                # STOPPED_ON_CONTACT, or a FAULT of a paused stream (refuses stop until fresh
                # data is back): the stop that waits the FAULT out
                self.stop_out_of_fault()
        wait_until(lambda: device.status()['voltage_v'] == 0.0, 3.0, 'the device at 0 V')

    def stop_out_of_fault(self, timeout_s: float = 15.0) -> None:
        """Wait for a state published from now on that is not FAULT, then ``stop``; again if
        the stop is refused (a restarted driver or a cleared fault can bring a short FAULT of
        stale data after the controller already left it)."""
        gripper = self.gripper
        deadline = time.monotonic() + timeout_s
        while True:
            after = ros_now(gripper.ros)
            gripper.state.wait_for(
                lambda m, after=after: header_stamp_s(m) > after and m.mode != GripperState.FAULT,
                max(0.5, deadline - time.monotonic()),
                f'the controller out of FAULT ({gripper.describe()})')
            reply = gripper.stop()
            if reply.success:
                return
            assert time.monotonic() < deadline, f'stop refused: {reply.message}'
            time.sleep(0.2)

    def restart(self, name: str) -> None:
        """Start the ``driver``, ``controller`` or ``estimator`` again (after a kill)."""
        ros = self.gripper.ros
        if name == 'driver':
            self.processes[name] = launch_serial_driver(ros, self.launch, self.device).started()
        else:
            starter = {'controller': start_controller, 'estimator': start_estimator}[name]
            self.processes[name] = starter(ros, self.launch, label=name)
