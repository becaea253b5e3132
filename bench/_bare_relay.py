"""Baseline of bench_soak.py --baseline: a bare rclpy relay, sensors in, a command out.

What the controller does with a sample, less everything it computes: it subscribes to
``sensors`` and publishes one ArmatureCommand (0 V) per sample on ``cmd/armature_voltage``,
with the same QoS (gripper_common.qos), the same ``main()`` (gripper_common.node_runner, so
the same executor) and the same stamping (the command stamped when issued). Like the
controller it reports ``control_rate_hz_achieved`` and ``sample_to_command_ms`` on /diagnostics
once a second (gripper_common.rates), so the soak prints both side by side.

    .venv/bin/python bench/_bare_relay.py --namespace /baseline
"""
from __future__ import annotations

import argparse
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node

from gripper_common.diagnostics import publish_status
from gripper_common.node_runner import run_node
from gripper_common.qos import COMMAND_QOS, LATEST_SAMPLE_QOS
from gripper_common.rates import DelayWindow, RateWindow
from gripper_common.stamps import header_stamp_s
from gripper_msgs.msg import ArmatureCommand, SensorReadings


class StepStats:
    """Steps and sample-to-command delays, reported on /diagnostics as the controller does
    (``control_rate_hz_achieved``, ``sample_to_command_ms``); bench/_bare_suite.py's bare
    controller reports with it too."""

    def __init__(self) -> None:
        self.rates = RateWindow('steps')
        self.delays = DelayWindow()

    def step(self, issued, message) -> None:
        self.rates.count('steps')
        self.delays.record(issued.nanoseconds * 1e-9 - header_stamp_s(message))

    def publish(self, node: Node, publisher, text: str) -> None:
        status = DiagnosticStatus(name=f'{node.get_fully_qualified_name()}: relay',
                                  message=text)
        publish_status(node, publisher, status, {
            'control_rate_hz_achieved': round(self.rates.rates_hz()['steps'], 1),
            'sample_to_command_ms': self.delays.summary()})


class BareRelay(Node):
    def __init__(self, namespace: str) -> None:
        super().__init__('bare_relay', namespace=namespace)
        self.command_pub = self.create_publisher(ArmatureCommand, 'cmd/armature_voltage',
                                                 COMMAND_QOS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(SensorReadings, 'sensors', self._on_sensors,
                                 LATEST_SAMPLE_QOS)
        self.stats = StepStats()
        self.create_timer(1.0, lambda: self.stats.publish(self, self.diagnostics_pub,
                                                          'bare relay'))

    def _on_sensors(self, message: SensorReadings) -> None:
        command = ArmatureCommand(voltage=0.0)
        issued = self.get_clock().now()
        command.header.stamp = issued.to_msg()
        self.command_pub.publish(command)
        self.stats.step(issued, message)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--namespace', default='/baseline', help='of the node and its topics')
    args = parser.parse_args()
    sys.exit(run_node(lambda: BareRelay(args.namespace)))


if __name__ == '__main__':
    main()
