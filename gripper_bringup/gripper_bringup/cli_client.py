"""The ROS side of the ``gripper`` command: service calls, echo and status with bounded waits."""
from __future__ import annotations

import math
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import Trigger

from gripper_bringup.force_reading import holding_force_line
from gripper_common.services import ServiceUnavailable, call_service
from gripper_common.stamps import header_stamp_s
from gripper_control.modes import Mode
from gripper_estimation.grasp import GraspClass
from gripper_msgs.msg import ContactEstimate, GripperState, SensorReadings
from gripper_msgs.srv import SetForce, SetOpening

NODES = ('gripper_driver', 'gripper_controller', 'contact_estimator')
TOPICS = {'contact': (ContactEstimate, QoSProfile(depth=10)),
          'state': (GripperState, QoSProfile(depth=10)),
          'sensors': (SensorReadings, qos_profile_sensor_data)}


class SuiteNotRunning(RuntimeError):
    """Nothing of the suite answered within the timeout."""


def enum_name(enum_class, value: int) -> str:
    """The constant's name of ``value`` (Mode, GraspClass), or '?' for a value it lacks."""
    try:
        return enum_class(value).name
    except ValueError:
        return f'?{value}'


class SuiteClient:
    def __init__(self, namespace: str, timeout_s: float) -> None:
        self.namespace = '/' + namespace.strip('/') if namespace.strip('/') else ''
        self.timeout_s = timeout_s

    def __enter__(self) -> SuiteClient:
        # No rclpy signal handlers: they shut the context down under a spin (see
        # gripper_common.stop_signals); Ctrl-C and SIGTERM are the command's to handle.
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node('gripper_cli', namespace=self.namespace or '/')
        return self

    def __exit__(self, *exc) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown()

    def name(self, relative: str) -> str:
        return relative if relative.startswith('/') else f'{self.namespace}/{relative}'

    def _call(self, service_type, relative: str, request):
        try:
            return call_service(self.node, service_type, self.name(relative), request,
                                self.timeout_s)
        except ServiceUnavailable as error:
            raise SuiteNotRunning(f'{error}: is the suite running (gripper up) in namespace '
                                  f'{self.namespace or "/"}?') from None

    def set_opening(self, opening_m: float) -> tuple[bool, str]:
        reply = self._call(SetOpening, 'set_opening', SetOpening.Request(opening=opening_m))
        return reply.success, reply.message

    def set_force(self, force_n: float, level: int, width_m: float,
                  slip_reflex: int = SetForce.Request.REFLEX_PARAMETER) -> tuple[bool, str]:
        reply = self._call(SetForce, 'set_force', SetForce.Request(
            force=force_n, level=level, expected_width=width_m, slip_reflex=slip_reflex))
        return reply.success, reply.message

    def trigger(self, relative: str) -> tuple[bool, str]:
        reply = self._call(Trigger, relative, Trigger.Request())
        return reply.success, reply.message

    def echo(self, topic: str, count: int, every: int, out) -> None:
        message_type, qos = TOPICS[topic]
        received = []

        def on_message(message) -> None:
            received.append(1)
            if (len(received) - 1) % every == 0:
                out(format_message(topic, message))

        self.node.create_subscription(message_type, self.name(topic), on_message, qos)
        deadline = time.monotonic() + self.timeout_s
        while count == 0 or len(received) < count:
            rclpy.spin_once(self.node, timeout_sec=0.1)
            if not received and time.monotonic() > deadline:
                raise SuiteNotRunning(f'nothing on {self.name(topic)} after {self.timeout_s:g} s')

    def collect(self, message_type, relative: str, qos, timeout_s: float,
                enough=bool) -> list:
        """Messages on ``relative`` until ``enough(messages)`` or ``timeout_s``."""
        box: list = []
        subscription = self.node.create_subscription(message_type, self.name(relative),
                                                     box.append, qos)
        deadline = time.monotonic() + timeout_s
        try:
            while not enough(box) and time.monotonic() < deadline:
                rclpy.spin_once(self.node, timeout_sec=0.05)
        finally:
            self.node.destroy_subscription(subscription)
        return box

    def latest(self, message_type, relative: str, qos, timeout_s: float):
        box = self.collect(message_type, relative, qos, timeout_s)
        return box[-1] if box else None

    def node_statuses(self, timeout_s: float = 2.5) -> dict:
        """The latest /diagnostics status of each of this namespace's nodes, by name (each
        node publishes its own array once per second)."""
        def ours(arrays: list) -> dict:
            return {status.name: status for array in arrays for status in array.status
                    if status.name.startswith(self.namespace)}
        arrays = self.collect(DiagnosticArray, '/diagnostics', QoSProfile(depth=10), timeout_s,
                              enough=lambda box: len(ours(box)) >= len(NODES))
        return ours(arrays)

    def status_text(self) -> str:
        deadline = time.monotonic() + self.timeout_s
        alive: set[str] = set()
        while time.monotonic() < deadline and len(alive) < len(NODES):
            rclpy.spin_once(self.node, timeout_sec=0.1)
            alive = {name for name, ns in self.node.get_node_names_and_namespaces()
                     if ns.rstrip('/') == self.namespace and name in NODES}
        if not alive:
            raise SuiteNotRunning(f'no gripper node is running in namespace '
                                  f'{self.namespace or "/"}')
        lines = [f'nodes in {self.namespace or "/"}:'] + [
            f'  {name:20s} {"alive" if name in alive else "NOT RUNNING"}' for name in NODES]
        state = self.latest(GripperState, 'state', QoSProfile(depth=10), 1.5)
        if state is not None:
            lines.append(f'mode: {enum_name(Mode, state.mode)} ({state.detail})')
            lines.append(f'opening: {state.opening * 1000:.2f} mm'
                         + (f' (target {state.target_opening * 1000:.2f} mm)'
                            if math.isfinite(state.target_opening) else ''))
        statuses = self.node_statuses()
        # About a second of estimates: a free finger's zero is judged on their mean.
        contacts = self.collect(ContactEstimate, 'contact', qos_profile_sensor_data, 1.0,
                                enough=lambda box: False)
        estimator = next((status for name, status in statuses.items()
                          if name.endswith('contact_estimator: estimator')), None)
        tare_state = None if estimator is None else next(
            (pair.value for pair in estimator.values if pair.key == 'tare_state'), None)
        lines.append(holding_force_line(contacts, state, tare_state))
        if state is not None:
            lines.append(f'armature voltage: {state.armature_voltage:.2f} V')
        sensors = self.latest(SensorReadings, 'sensors', qos_profile_sensor_data, 1.0)
        if sensors is not None:
            lines.append('driver: ' + (f'FAULT: {sensors.fault_reason}' if sensors.fault
                                       else 'ok'))
        for name, status in sorted(statuses.items()):
            level = status.level[0] if isinstance(status.level, bytes) else status.level
            if level >= 2:
                lines.append(f'diagnostics ERROR {name}: {status.message}')
        return '\n'.join(lines)


def format_message(topic: str, message) -> str:
    stamp = header_stamp_s(message)
    if topic == 'contact':
        fingers = '  '.join(
            f'f{i + 1}: {"touch" if f.in_contact else "free "} Fz={f.force.z:6.2f} N '
            f'at ({f.location.x * 1000:+5.1f}, {f.location.y * 1000:+5.1f}) mm'
            for i, f in enumerate(message.fingers))
        verdict = enum_name(GraspClass, message.grasp)
        validity = '' if message.valid else f'  INVALID: {message.invalid_reason}'
        slip = ''
        if math.isfinite(message.face_load):
            slip = (f'  face load {message.face_load:+5.2f} N, friction use '
                    f'{message.friction_use:.2f}{" SLIP" if message.slip else ""}')
        return (f'{stamp:.3f} {verdict:10s} F={message.holding_force:6.2f} N  {fingers}  '
                f'{message.grasp_detail}{validity}{slip}')
    if topic == 'state':
        mode = enum_name(Mode, message.mode)
        return (f'{stamp:.3f} {mode:18s} opening={message.opening * 1e3:7.2f}'
                f' mm force={message.holding_force:6.2f} N u={message.armature_voltage:+6.2f} V'
                f' {message.detail}')
    return (f'{stamp:.3f} #{message.sequence} opening={message.opening * 1e3:7.2f} mm '
            f'rate={message.opening_rate * 1e3:+6.2f} mm/s u={message.armature_voltage:+6.2f} V '
            f'strain[ue]=' + ' '.join(f'{s * 1e6:+6.2f}' for s in message.strain)
            + (f' FAULT: {message.fault_reason}' if message.fault else ''))
