"""Proof that the generated gripper_msgs work between two processes over real DDS."""
from __future__ import annotations

import pathlib
import random
import sys

import pytest
from rclpy.qos import QoSProfile

from gripper_msgs import msg
from gripper_msgs.action import GripperCommand
from gripper_msgs.srv import SetForce, SetOpening
from support.echo_peer import MESSAGE_TYPES
from support.message_fill import fill
from support.processes import ManagedProcess, wait_until

PEER = str(pathlib.Path(__file__).resolve().parents[1] / 'support' / 'echo_peer.py')

pytestmark = pytest.mark.system


@pytest.fixture(scope='module')
def peer(ros, tmp_path_factory):
    process = ManagedProcess('echo_peer', [sys.executable, PEER],
                             log_dir=tmp_path_factory.mktemp('peer'))
    try:
        ros.wait_ready(process, nodes=['/echo_peer'], services=['/echo/set_force'])
        yield process
    finally:
        process.stop()


@pytest.mark.parametrize('type_name', MESSAGE_TYPES)
def test_every_field_round_trips(ros, peer, type_name):
    message_type = getattr(msg, type_name)
    sent = fill(message_type(), random.Random(type_name))
    assert sent != message_type(), 'the filler must change the message'
    received = ros.subscribe(message_type, f'/echo/out/{type_name}', QoSProfile(depth=10))
    publisher = ros.publisher(message_type, f'/echo/in/{type_name}', QoSProfile(depth=10))
    ros.wait_for_topic(f'/echo/out/{type_name}')

    def published_and_echoed():
        publisher.publish(sent)
        try:
            return received.wait_for(timeout_s=0.5)
        except TimeoutError:
            return None

    echoed = wait_until(published_and_echoed, 20.0, f'{type_name} echoed by the peer')
    assert echoed == sent


def test_set_opening_service_across_processes(ros, peer):
    reply = ros.call(SetOpening, '/echo/set_opening', SetOpening.Request(opening=0.0421))
    assert reply.success and reply.message == 'opening=0.0421'


def test_set_force_service_across_processes(ros, peer):
    request = SetForce.Request(force=12.5, level=SetForce.Request.MEDIUM, expected_width=0.03)
    reply = ros.call(SetForce, '/echo/set_force', request)
    assert reply.success
    assert reply.message == 'force=12.5 level=2 expected_width=0.03'


def test_action_goal_feedback_and_result(ros, peer):
    client = ros.action_client(GripperCommand, '/echo/gripper_command')
    feedback = []
    goal = GripperCommand.Goal(opening=0.03, max_force=12.0)
    handle = ros.send_goal(client, goal, what='goal acceptance',
                           feedback_callback=feedback.append)
    assert handle.accepted
    result = ros.goal_result(handle).result
    assert result.reached_goal and result.opening == pytest.approx(0.03)
    assert result.force == pytest.approx(12.0)
    assert feedback and feedback[-1].feedback.mode == 7


def test_action_cancel(ros, peer):
    client = ros.action_client(GripperCommand, '/echo/gripper_command')
    feedback = []
    goal = GripperCommand.Goal(opening=0.05, max_force=-1.0)  # slow goal on the peer
    handle = ros.send_goal(client, goal, what='goal acceptance',
                           feedback_callback=feedback.append)
    wait_until(lambda: feedback, 10.0, 'first feedback')
    cancel = ros.cancel_goal(handle)
    assert len(cancel.goals_canceling) == 1
    from action_msgs.msg import GoalStatus
    outcome = ros.goal_result(handle, what='the canceled result')
    assert outcome.status == GoalStatus.STATUS_CANCELED
