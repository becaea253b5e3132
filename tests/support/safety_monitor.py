"""The safety invariants, watched on the running suite during every system test.

Subscribed to a namespace's ``sensors``, ``cmd/armature_voltage``, ``state`` and
``sim/ground_truth``, the monitor records a violation when

1. the applied armature voltage exceeds ``max_voltage_v`` (24 V);
2. a non-zero voltage is applied later than ``command_timeout_s`` (+ slack) after the last
   command the driver could have received;
3. a non-zero voltage is applied while the driver reports a fault (after one loop period),
   or commanded while the controller is in FAULT;
4. the true holding force exceeds ``max_force_n`` by more than 10 % (once a controller is up).

Tests that provoke a condition on purpose (e.g. a voltage above 24 V is *commanded* to show it
is clamped) are still bound by these: they are about what the motor sees.
"""
from __future__ import annotations

import threading
import time

from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from gripper_msgs.msg import ArmatureCommand, GripperState, SensorReadings, SimGroundTruth

FAULT_MODE = GripperState.FAULT


class SafetyMonitor:
    def __init__(self, ros, max_voltage_v: float = 24.0, command_timeout_s: float = 0.2,
                 max_force_n: float = 40.0, slack_s: float = 0.1) -> None:
        self.ros = ros
        self.max_voltage_v = max_voltage_v
        self.command_timeout_s = command_timeout_s
        self.max_force_n = max_force_n
        self.slack_s = slack_s
        self.violations: list[str] = []
        self.samples = 0
        self._lock = threading.Lock()
        self._namespaces: dict[str, dict] = {}

    def watch(self, namespace: str = '') -> None:
        prefix = namespace.rstrip('/')
        if prefix in self._namespaces:
            return
        state = {'last_command_s': None, 'fault_since_s': None, 'controller_fault': False,
                 'controller_seen': False}
        self._namespaces[prefix] = state
        node = self.ros.node
        reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(SensorReadings, f'{prefix}/sensors',
                                 lambda m: self._on_sensors(prefix, m), qos_profile_sensor_data)
        node.create_subscription(ArmatureCommand, f'{prefix}/cmd/armature_voltage',
                                 lambda m: self._on_command(prefix, m), reliable)
        node.create_subscription(GripperState, f'{prefix}/state',
                                 lambda m: self._on_state(prefix, m), 10)
        node.create_subscription(SimGroundTruth, f'{prefix}/sim/ground_truth',
                                 lambda m: self._on_truth(prefix, m), qos_profile_sensor_data)

    def _violation(self, text: str) -> None:
        with self._lock:
            if len(self.violations) < 50:
                self.violations.append(text)

    def _on_command(self, prefix: str, message: ArmatureCommand) -> None:
        state = self._namespaces[prefix]
        state['last_command_s'] = time.monotonic()
        if state['controller_fault'] and message.voltage != 0.0:
            self._violation(f'{prefix}: {message.voltage:+.3f} V commanded while the controller '
                            'is in FAULT')

    def _on_state(self, prefix: str, message: GripperState) -> None:
        state = self._namespaces[prefix]
        state['controller_seen'] = True
        state['controller_fault'] = message.mode == FAULT_MODE

    def _on_sensors(self, prefix: str, message: SensorReadings) -> None:
        self.samples += 1
        now = time.monotonic()
        state = self._namespaces[prefix]
        voltage = message.armature_voltage
        if abs(voltage) > self.max_voltage_v + 1e-9:
            self._violation(f'{prefix}: applied {voltage:+.3f} V beyond {self.max_voltage_v} V')
        last = state['last_command_s']
        if voltage != 0.0 and (last is None or
                               now - last > self.command_timeout_s + self.slack_s):
            age = 'no command seen' if last is None else f'{now - last:.3f} s after the last'
            self._violation(f'{prefix}: {voltage:+.3f} V applied with {age} command')
        if message.fault:
            if state['fault_since_s'] is None:
                state['fault_since_s'] = now
            elif voltage != 0.0 and now - state['fault_since_s'] > self.slack_s:
                self._violation(f'{prefix}: {voltage:+.3f} V applied during a driver fault '
                                f'({message.fault_reason})')
        else:
            state['fault_since_s'] = None

    def _on_truth(self, prefix: str, message: SimGroundTruth) -> None:
        force = max(message.fingers[0].force.z, message.fingers[1].force.z)
        if self._namespaces[prefix]['controller_seen'] and force > 1.1 * self.max_force_n:
            self._violation(f'{prefix}: true holding force {force:.1f} N above 110 % of '
                            f'max_force_n {self.max_force_n} N')

    def check(self) -> None:
        with self._lock:
            violations = list(self.violations)
        assert not violations, 'safety invariants broken:\n' + '\n'.join(violations)
