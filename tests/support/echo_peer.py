"""A second process for the interface proof tests: echoes every gripper_msgs type over DDS.

Topics ``echo/in/<Type>`` are republished on ``echo/out/<Type>``; services ``echo/set_opening``
and ``echo/set_force`` reply with the request's fields in ``message``; the action
``echo/gripper_command`` sends three feedbacks (the goal's opening, force and mode 7), then
succeeds with the goal's values, or ends as canceled when a cancel arrives.
"""
from __future__ import annotations

import time

import rclpy
from rclpy.action import ActionServer, CancelResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node

from gripper_msgs import msg
from gripper_msgs.action import GripperCommand
from gripper_msgs.srv import SetForce, SetOpening

MESSAGE_TYPES = ['SensorReadings', 'ArmatureCommand', 'FingerContact', 'ContactEstimate',
                 'GripperState', 'SimGroundTruth', 'IdentifiedPlant']


class EchoPeer(Node):
    def __init__(self) -> None:
        super().__init__('echo_peer')
        group = ReentrantCallbackGroup()
        self._echo_publishers = {}
        for name in MESSAGE_TYPES:
            message_type = getattr(msg, name)
            self._echo_publishers[name] = self.create_publisher(
                message_type, f'echo/out/{name}', 10)
            self.create_subscription(message_type, f'echo/in/{name}',
                                     lambda m, n=name: self._echo_publishers[n].publish(m), 10)
        self.create_service(SetOpening, 'echo/set_opening', self._set_opening)
        self.create_service(SetForce, 'echo/set_force', self._set_force)
        ActionServer(self, GripperCommand, 'echo/gripper_command', self._execute,
                     cancel_callback=lambda _: CancelResponse.ACCEPT, callback_group=group)

    @staticmethod
    def _set_opening(request, response):
        response.success = True
        response.message = f'opening={request.opening!r}'
        return response

    @staticmethod
    def _set_force(request, response):
        response.success = True
        response.message = (f'force={request.force!r} level={request.level} '
                            f'expected_width={request.expected_width!r}')
        return response

    def _execute(self, goal_handle):
        goal = goal_handle.request
        for _ in range(30):
            if goal_handle.is_cancel_requested:
                goal_handle.canceled()
                return GripperCommand.Result(opening=-1.0)
            goal_handle.publish_feedback(GripperCommand.Feedback(
                opening=goal.opening, force=goal.max_force, mode=7))
            time.sleep(0.1 if goal.max_force < 0 else 0.02)
        goal_handle.succeed()
        return GripperCommand.Result(opening=goal.opening, force=goal.max_force,
                                     stalled=False, reached_goal=True)


def main() -> None:
    rclpy.init()
    node = EchoPeer()
    executor = MultiThreadedExecutor(num_threads=3)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
