"""Baseline of bench_driver.py: a bare rclpy node publishing SensorReadings on a timer.

The same message, QoS (sensor data) and ``main()`` (gripper_common.node_runner: one
single-threaded executor, a clean stop on SIGINT or SIGTERM) as the driver, stamped
with the wall clock when the timer fires, with a sequence counter - and nothing else (no
backend, calibration, safety guard or other topics). Like the driver it reports
``rate_hz_achieved`` and ``max_loop_period_s`` on /diagnostics once a second (same window).

    .venv/bin/python bench/_bare_publisher.py --rate-hz 1000 --namespace /bench
"""
from __future__ import annotations

import argparse
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time

from gripper_common.node_runner import run_node
from gripper_msgs.msg import SensorReadings


class BarePublisher(Node):
    def __init__(self, rate_hz: float, topic: str, namespace: str) -> None:
        super().__init__('bare_publisher', namespace=namespace)
        self.publisher = self.create_publisher(SensorReadings, topic, qos_profile_sensor_data)
        self.sequence = 0
        self.start_s = time.monotonic()
        self.last_s: float | None = None
        self.max_period_s = 0.0
        self.window_start_s, self.window_samples = self.start_s, 0
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(1.0 / rate_hz, self._tick)
        self.create_timer(1.0, self._diagnostics)

    def _diagnostics(self) -> None:
        now_s = time.monotonic()
        rate = self.window_samples / max(now_s - self.window_start_s, 1e-9)
        self.window_start_s, self.window_samples = now_s, 0
        status = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: bare',
                                  values=[KeyValue(key='rate_hz_achieved', value=f'{rate:.1f}'),
                                          KeyValue(key='max_loop_period_s',
                                                   value=f'{self.max_period_s:.4f}')])
        self.max_period_s = 0.0
        self.diagnostics_pub.publish(DiagnosticArray(status=[status]))

    def _tick(self) -> None:
        now_s = time.monotonic()
        if self.last_s is not None:
            self.max_period_s = max(self.max_period_s, now_s - self.last_s)
        self.last_s = now_s
        message = SensorReadings()
        message.header.frame_id = 'gripper'
        message.header.stamp = Time(nanoseconds=int(time.time() * 1e9)).to_msg()
        message.sequence = self.sequence & 0xFFFFFFFF
        message.potentiometer_counts = 512
        message.opening = 0.03
        message.strain = [1e-5 * i for i in range(8)]
        message.bridge_voltage = [1e-3 * i for i in range(8)]
        self.publisher.publish(message)
        self.sequence += 1
        self.window_samples += 1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rate-hz', type=float, default=1000.0)
    parser.add_argument('--topic', default='sensors')
    parser.add_argument('--namespace', default='/', help='of the node (and relative topics)')
    args = parser.parse_args()
    sys.exit(run_node(lambda: BarePublisher(args.rate_hz, args.topic, args.namespace)))


if __name__ == '__main__':
    main()
