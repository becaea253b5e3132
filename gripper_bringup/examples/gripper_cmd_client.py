#!/usr/bin/env python3
"""Move the gripper from a robot stack: one control_msgs/action/GripperCommand goal.

    python3 gripper_cmd_client.py --action /gripper/gripper_cmd --opening 0.045 --max-effort 12

What MoveIt's gripper controller sends, from a plain rclpy ActionClient: ``command.position``
is the opening in m, ``command.max_effort`` the force limit in N (0 = the controller's
``max_force_n``). Prints the feedback's last opening and the result; exits 0 when the goal
SUCCEEDED (``reached_goal``, or ``stalled`` on an object held at most at max_effort), 1 when
it was rejected (the reason is in the controller's log, /rosout) or did not succeed, 2 when no
server answered in time. Every wait is bounded. tests/system/test_examples.py runs this file.
"""
from __future__ import annotations

import argparse
import sys

import rclpy
from action_msgs.msg import GoalStatus
from control_msgs.action import GripperCommand
from rclpy.action import ActionClient
from rclpy.node import Node


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--action', default='/gripper/gripper_cmd',
                        help='the GripperCommand action (default /gripper/gripper_cmd)')
    parser.add_argument('--opening', type=float, required=True, help='opening to go to, m')
    parser.add_argument('--max-effort', type=float, default=0.0,
                        help='force limit, N (0 = the controller\'s max_force_n)')
    parser.add_argument('--timeout', type=float, default=30.0,
                        help='seconds to wait for the server, and for the result')
    args = parser.parse_args(argv)

    rclpy.init()
    node = Node('gripper_cmd_client')
    try:
        client = ActionClient(node, GripperCommand, args.action)
        if not client.wait_for_server(timeout_sec=args.timeout):
            print(f'no action server on {args.action} after {args.timeout} s', file=sys.stderr)
            return 2
        goal = GripperCommand.Goal()
        goal.command.position = args.opening
        goal.command.max_effort = args.max_effort
        feedback = []
        sent = client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(
            f.feedback))
        rclpy.spin_until_future_complete(node, sent, timeout_sec=args.timeout)
        handle = sent.result()
        if handle is None:
            print(f'no goal response from {args.action}', file=sys.stderr)
            return 2
        if not handle.accepted:
            print('goal rejected: the reason is in the controller\'s log (/rosout)',
                  file=sys.stderr)
            return 1
        done = handle.get_result_async()
        rclpy.spin_until_future_complete(node, done, timeout_sec=args.timeout)
        response = done.result()
        if response is None:
            print(f'no result after {args.timeout} s; canceling', file=sys.stderr)
            rclpy.spin_until_future_complete(node, handle.cancel_goal_async(), timeout_sec=5.0)
            return 1
        result = response.result
        if feedback:
            print(f'feedback: {len(feedback)} messages, last opening '
                  f'{feedback[-1].position:.5f} m')
        print(f'result: status={response.status} position={result.position:.5f} '
              f'effort={result.effort:.2f} reached_goal={result.reached_goal} '
              f'stalled={result.stalled}')
        return 0 if response.status == GoalStatus.STATUS_SUCCEEDED else 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
