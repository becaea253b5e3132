"""control_msgs' actions on the controller, as MoveIt's gripper controller and ros2_controllers-
style clients send them: driver (sim) + estimator + controller as processes, a plain rclpy
ActionClient on ``gripper_cmd`` (control_msgs/action/GripperCommand) and
``parallel_gripper_cmd`` (control_msgs/action/ParallelGripperCommand).

Motion is judged on the simulator's ground truth and its stamps; refusals on the reason the
controller logs (rosout), since a rejected goal carries none.
"""
from __future__ import annotations

import math

import pytest
from action_msgs.msg import GoalStatus
from control_msgs.action import GripperCommand, ParallelGripperCommand
from control_msgs.msg import GripperCommand as GripperCommandMsg
from rcl_interfaces.msg import Log
from sensor_msgs.msg import JointState

from gripper_control.modes import Refusal
from gripper_msgs.msg import GripperState, SimGroundTruth
from gripper_msgs.srv import SetOpening
from support.processes import wait_until
from support.suite import OPEN_SIM, start_suite

pytestmark = pytest.mark.system
JOINT = 'gripper_opening'           # what joint_states publishes (the controller's joint_name)
TIMEOUT_S = 30.0                    # generous: the machine is shared


class Rig:
    def __init__(self, ros) -> None:
        self.ros = ros
        self.truth = ros.subscribe(SimGroundTruth, '/sim/ground_truth')
        self.state = ros.subscribe(GripperState, '/state', 10)
        self.logs = ros.subscribe(Log, '/rosout', 100)
        self.state.wait_for(lambda m: m.mode == GripperState.IDLE and math.isfinite(m.opening),
                            TIMEOUT_S, 'the controller idle with sensor data')
        self.cmd = ros.action_client(GripperCommand, '/gripper_cmd', TIMEOUT_S)
        self.parallel = ros.action_client(ParallelGripperCommand, '/parallel_gripper_cmd',
                                          TIMEOUT_S)

    def send(self, client, goal, feedback: list | None = None):
        callback = feedback.append if feedback is not None else None
        return self.ros.send_goal(client, goal, TIMEOUT_S, feedback_callback=callback)

    def result(self, handle, what: str = 'the result'):
        return self.ros.goal_result(handle, 60.0, what)

    def rejection_reason(self, action: str, code: Refusal) -> str:
        """The controller's log line that says why it rejected a goal on ``action``."""
        prefix = f'{action} goal rejected: {code.value}:'
        return self.logs.wait_for(lambda m: m.msg.startswith(prefix), TIMEOUT_S,
                                  f'the rejection reason {prefix!r} on rosout').msg

    def assert_holds(self, span_s: float = 0.5) -> float:
        """From now on, once the motor is off and the fingers at rest, the opening stays put
        over ``span_s`` of the simulator's stamps; returns it."""
        self.truth.clear()
        first = self.truth.wait_for(lambda m: m.armature_voltage == 0.0 and
                                    abs(m.opening_rate) < 1e-4, TIMEOUT_S, 'the fingers at rest')
        start_s = _stamp_s(first)
        last = self.truth.wait_for(lambda m: _stamp_s(m) >= start_s + span_s, TIMEOUT_S,
                                   f'{span_s} s of ground truth after the stop')
        window = [m for m in self.truth.snapshot() if _stamp_s(m) >= start_s]
        assert max(m.opening for m in window) - min(m.opening for m in window) < 2e-5, \
            'it holds still'
        assert last.armature_voltage == 0.0
        return last.opening


def _stamp_s(message) -> float:
    return message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec


def joint_goal(position: float, *, name: str = JOINT, effort: list[float] | None = None):
    return ParallelGripperCommand.Goal(command=JointState(
        name=[name], position=[position], effort=effort or []))


def gripper_goal(position: float, max_effort: float = 0.0) -> GripperCommand.Goal:
    return GripperCommand.Goal(command=GripperCommandMsg(position=position,
                                                         max_effort=max_effort))


@pytest.fixture
def open_rig(ros, launch):
    start_suite(ros, launch, *OPEN_SIM)
    return Rig(ros)


@pytest.fixture(scope='class')
def shared_open_rig(ros, class_launch):
    with ros.scoped():
        start_suite(ros, class_launch, *OPEN_SIM)
        yield Rig(ros)


@pytest.fixture
def idle_rig(shared_open_rig):
    """The class's suite, IDLE, with only this test's log lines."""
    shared_open_rig.logs.clear()
    assert shared_open_rig.state.latest().mode == GripperState.IDLE
    return shared_open_rig


@pytest.fixture
def object_rig(ros, launch):
    """The centred 3 cm object (1e6 N/m), the fingers 15 mm open around it."""
    start_suite(ros, launch, 'backend:=sim', 'sim.scenario:=centred',
                'sim.initial_opening_m:=0.045')
    return Rig(ros)


def test_gripper_cmd_grasp_meets_the_object_gently_and_holds_max_effort(object_rig,
                                                                        safety_monitor):
    """MoveIt's grasp: a position 2 mm inside the object with max_effort. The goal travels to
    approach_gap_m short of its position, then closes at the search speed. At travelling speed
    the impact was 213 N; at the search speed it is of order 14 N (v sqrt(k M)) plus what the
    chain's latency adds (27 N for a 12 N goal on a machine at load 9), so a 25 N goal stays
    within 160 % of its max_effort, below the safety monitor's 110 % of max_force_n."""
    handle = object_rig.send(object_rig.cmd, gripper_goal(0.028, max_effort=25.0))
    assert handle.accepted
    response = object_rig.result(handle, 'the grasp result')
    assert response.status == GoalStatus.STATUS_SUCCEEDED
    result = response.result
    assert result.stalled and not result.reached_goal
    assert result.effort == pytest.approx(25.0, abs=1.25)
    object_rig.state.wait_for(lambda m: m.mode == GripperState.HOLDING, TIMEOUT_S,
                              'the state HOLDING after the result')
    assert safety_monitor.peak_true_force_n() <= 1.6 * 25.0


def test_gripper_cmd_move_reaches_the_position(open_rig):
    feedback = []
    handle = open_rig.send(open_rig.cmd, gripper_goal(0.045), feedback)
    assert handle.accepted
    response = open_rig.result(handle)
    assert response.status == GoalStatus.STATUS_SUCCEEDED
    result = response.result
    assert result.reached_goal and not result.stalled
    assert result.position == pytest.approx(0.045, abs=5e-4)
    assert open_rig.truth.latest().opening == pytest.approx(0.045, abs=5e-4)
    assert feedback and all(0.044 < f.feedback.position < 0.051 for f in feedback)


def test_gripper_cmd_cancel_stops_and_holds(open_rig):
    feedback = []
    handle = open_rig.send(open_rig.cmd, gripper_goal(0.015), feedback)
    assert handle.accepted
    wait_until(lambda: feedback and feedback[-1].feedback.position < 0.045, TIMEOUT_S,
               'the move under way')
    cancel = open_rig.ros.cancel_goal(handle, TIMEOUT_S, 'cancel accepted')
    assert len(cancel.goals_canceling) == 1
    response = open_rig.result(handle, 'the canceled result')
    assert response.status == GoalStatus.STATUS_CANCELED
    assert not response.result.reached_goal
    open_rig.state.wait_for(lambda m: m.mode == GripperState.IDLE, TIMEOUT_S, 'IDLE after cancel')
    assert open_rig.assert_holds() > 0.015 + 5e-3, 'stopped well short of the goal'


def test_one_goal_path_a_newer_goal_or_a_service_call_preempts(open_rig):
    """A parallel_gripper_cmd goal preempts a gripper_cmd goal, and set_opening preempts that:
    the three actions and the services share one command path, so the older one aborts."""
    feedback = []
    first = open_rig.send(open_rig.cmd, gripper_goal(0.015), feedback)
    assert first.accepted
    wait_until(lambda: feedback, TIMEOUT_S, 'feedback of the first goal')
    second = open_rig.send(open_rig.parallel, joint_goal(0.04))
    assert second.accepted
    assert open_rig.result(first, 'the preempted result').status == GoalStatus.STATUS_ABORTED
    reply = open_rig.ros.call(SetOpening, '/set_opening', SetOpening.Request(opening=0.045),
                              TIMEOUT_S)
    assert reply.success, reply.message
    response = open_rig.result(second, 'the result preempted by set_opening')
    assert response.status == GoalStatus.STATUS_ABORTED
    assert response.result.state.name == [JOINT]
    wait_until(lambda: abs(open_rig.truth.latest().opening - 0.045) < 5e-4 and
               open_rig.state.latest().at_target, TIMEOUT_S, 'the service call\'s opening reached')


def test_parallel_gripper_cmd_move_reaches_the_position(open_rig):
    feedback = []
    handle = open_rig.send(open_rig.parallel, joint_goal(0.045), feedback)
    assert handle.accepted
    response = open_rig.result(handle)
    assert response.status == GoalStatus.STATUS_SUCCEEDED
    result = response.result
    assert result.reached_goal and not result.stalled
    assert result.state.name == [JOINT]
    assert result.state.position[0] == pytest.approx(0.045, abs=5e-4)
    assert open_rig.truth.latest().opening == pytest.approx(0.045, abs=5e-4)
    assert feedback and feedback[-1].feedback.state.name == [JOINT]


class TestRefusedGoals:
    """Bad goals on both actions, each rejected with its reason, nothing moving: one suite
    for the class (a refusal changes nothing; each test checks that it did not)."""

    @pytest.mark.parametrize('goal, code', [
        (gripper_goal(math.nan), Refusal.NOT_FINITE),
        (gripper_goal(0.091), Refusal.OUT_OF_STROKE),
        (gripper_goal(0.03, max_effort=1000.0), Refusal.FORCE_OUT_OF_RANGE),
        (gripper_goal(0.03, max_effort=-1.0), Refusal.FORCE_OUT_OF_RANGE),
    ], ids=['nan', 'out_of_stroke', 'effort_beyond_max_force_n', 'negative_effort'])
    def test_gripper_cmd_bad_goal_rejected_with_a_reason(self, idle_rig, goal, code):
        before = idle_rig.truth.wait_for(timeout_s=TIMEOUT_S).opening
        handle = idle_rig.send(idle_rig.cmd, goal)
        assert not handle.accepted
        reason = idle_rig.rejection_reason('gripper_cmd', code)
        assert len(reason) > len(f'gripper_cmd goal rejected: {code.value}: ')
        assert idle_rig.state.latest().mode == GripperState.IDLE
        assert idle_rig.assert_holds() == pytest.approx(before, abs=2e-5)

    @pytest.mark.parametrize('goal, code, says', [
        (joint_goal(0.03, name='panda_finger_joint1'), Refusal.WRONG_JOINT, f"'{JOINT}'"),
        (ParallelGripperCommand.Goal(command=JointState(name=[JOINT],
                                                        position=[0.03, 0.03])),
         Refusal.BAD_COMMAND_SIZE, 'position has 2 values'),
        (ParallelGripperCommand.Goal(command=JointState(name=[JOINT, 'other'],
                                                        position=[0.03, 0.03])),
         Refusal.BAD_COMMAND_SIZE, '2 joints'),
        (joint_goal(0.091), Refusal.OUT_OF_STROKE, 'stroke'),
    ], ids=['wrong_joint', 'two_positions', 'two_joints', 'out_of_stroke'])
    def test_parallel_gripper_cmd_bad_goal_rejected_with_a_reason(self, idle_rig, goal, code,
                                                                  says):
        before = idle_rig.truth.wait_for(timeout_s=TIMEOUT_S).opening
        handle = idle_rig.send(idle_rig.parallel, goal)
        assert not handle.accepted
        assert says in idle_rig.rejection_reason('parallel_gripper_cmd', code)
        assert idle_rig.state.latest().mode == GripperState.IDLE
        assert idle_rig.assert_holds() == pytest.approx(before, abs=2e-5)
