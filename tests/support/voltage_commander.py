"""A separate commanding process: publishes a constant armature voltage at 100 Hz until killed."""
from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from gripper_common.qos import COMMAND_QOS
from gripper_msgs.msg import ArmatureCommand


def main() -> None:
    voltage_v = float(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node('voltage_commander')
    publisher = node.create_publisher(ArmatureCommand, 'cmd/armature_voltage', COMMAND_QOS)

    def publish() -> None:
        message = ArmatureCommand(voltage=voltage_v)
        message.header.stamp = node.get_clock().now().to_msg()
        publisher.publish(message)

    node.create_timer(0.01, publish)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == '__main__':
    main()
