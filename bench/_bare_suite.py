"""The suite's message traffic with nothing computed: the floor of bench_bare_suite.py.

Three bare rclpy nodes with the suite's topics, message types and QoS (gripper_common.qos,
INTERFACES.md), per sample:

- ``bare_driver``: a timer at ``--rate-hz`` publishes SensorReadings on ``sensors`` (as
  bench/_bare_publisher.py) and takes the ArmatureCommands on ``cmd/armature_voltage``;
- ``bare_estimator``: each sample in, one ContactEstimate out on ``contact`` (filled in place);
- ``bare_controller``: each sample in, an ArmatureCommand and a JointState out, a
  GripperState at 50 Hz (the controller's ``state_rate_hz``); ``contact`` taken serialized,
  as the controller does. It reports
  ``control_rate_hz_achieved`` and ``sample_to_command_ms`` on /diagnostics as the controller
  and bench/_bare_relay.py do.

No serial link, no virtual device, no arithmetic. ``--composed`` runs the three as nodes of one
process on one executor (gripper_common.node_runner.run_nodes), as `gripper up --composed`.

    .venv/bin/python bench/_bare_suite.py --role controller --namespace /bare
"""
from __future__ import annotations

import argparse
import sys
import time

from _bare_relay import StepStats
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from sensor_msgs.msg import JointState

from gripper_common.node_runner import run_nodes
from gripper_common.qos import COMMAND_QOS, LATEST_SAMPLE_QOS
from gripper_msgs.msg import (
    ArmatureCommand,
    ContactEstimate,
    FingerContact,
    GripperState,
    SensorReadings,
)

CONTACT_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
ROLES = ('driver', 'estimator', 'controller')


class BareDriver(Node):
    def __init__(self, namespace: str, rate_hz: float) -> None:
        super().__init__('bare_driver', namespace=namespace)
        self.publisher = self.create_publisher(SensorReadings, 'sensors', LATEST_SAMPLE_QOS)
        self.create_subscription(ArmatureCommand, 'cmd/armature_voltage', self._on_command,
                                 COMMAND_QOS)
        self.sequence = 0
        self.commands = 0
        self.create_timer(1.0 / rate_hz, self._tick)

    def _on_command(self, message: ArmatureCommand) -> None:
        self.commands += 1

    def _tick(self) -> None:
        message = SensorReadings()
        message.header.frame_id = 'gripper'
        message.header.stamp = Time(nanoseconds=int(time.time() * 1e9)).to_msg()
        message.sequence = self.sequence & 0xFFFFFFFF
        message.opening = 0.03
        message.strain = [1e-5 * i for i in range(8)]
        message.bridge_voltage = [1e-3 * i for i in range(8)]
        self.publisher.publish(message)
        self.sequence += 1


class BareEstimator(Node):
    def __init__(self, namespace: str) -> None:
        super().__init__('bare_estimator', namespace=namespace)
        self.publisher = self.create_publisher(ContactEstimate, 'contact', CONTACT_QOS)
        self.estimate = ContactEstimate(fingers=[FingerContact(), FingerContact()])
        self.create_subscription(SensorReadings, 'sensors', self._on_sensors, LATEST_SAMPLE_QOS)

    def _on_sensors(self, message: SensorReadings) -> None:
        self.estimate.header = message.header
        self.publisher.publish(self.estimate)


class BareController(Node):
    """``joints_every``: publish joint_states on every that many samples (1: each, as the
    controller does)."""

    STATE_PERIOD_S = 1.0 / 50.0

    def __init__(self, namespace: str, joints_every: int = 1) -> None:
        super().__init__('bare_controller', namespace=namespace)
        self.joints_every = joints_every
        self.samples = 0
        self.last_state_s = 0.0
        self.command_pub = self.create_publisher(ArmatureCommand, 'cmd/armature_voltage',
                                                 COMMAND_QOS)
        self.state_pub = self.create_publisher(GripperState, 'state', CONTACT_QOS)
        self.joint_pub = self.create_publisher(JointState, 'joint_states', LATEST_SAMPLE_QOS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(SensorReadings, 'sensors', self._on_sensors, LATEST_SAMPLE_QOS)
        self.create_subscription(ContactEstimate, 'contact', self._on_contact, CONTACT_QOS,
                                 raw=True)
        self.stats = StepStats()
        self.create_timer(1.0, lambda: self.stats.publish(self, self.diagnostics_pub,
                                                          'bare controller'))

    def _on_contact(self, _serialized: bytes) -> None:
        pass

    def _on_sensors(self, message: SensorReadings) -> None:
        issued = self.get_clock().now()
        command = ArmatureCommand(voltage=0.0)
        command.header.stamp = issued.to_msg()
        self.command_pub.publish(command)
        self.samples += 1
        if self.samples % self.joints_every == 0:
            self.joint_pub.publish(JointState(header=message.header, name=['gripper_opening'],
                                              position=[message.opening], velocity=[0.0],
                                              effort=[0.0]))
        now_s = time.monotonic()
        if now_s - self.last_state_s >= self.STATE_PERIOD_S:
            self.last_state_s = now_s
            self.state_pub.publish(GripperState(header=command.header, opening=message.opening))
        self.stats.step(issued, message)


def factory(role: str, namespace: str, rate_hz: float, joints_every: int = 1):
    return {'driver': lambda: BareDriver(namespace, rate_hz),
            'estimator': lambda: BareEstimator(namespace),
            'controller': lambda: BareController(namespace, joints_every)}[role]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--role', choices=ROLES)
    parser.add_argument('--composed', action='store_true', help='all three in this process')
    parser.add_argument('--namespace', default='/bare')
    parser.add_argument('--rate-hz', type=float, default=500.0)
    parser.add_argument('--joints-every', type=int, default=1,
                        help='the controller publishes joint_states every N samples')
    args = parser.parse_args()
    roles = ROLES if args.composed else (args.role,)
    if None in roles:
        parser.error('give --role or --composed')
    sys.exit(run_nodes([factory(role, args.namespace, args.rate_hz, args.joints_every)
                        for role in roles]))


if __name__ == '__main__':
    main()
