"""The controller through the whole chain: driver (sim) + estimator + controller as processes.

Motion is judged against the simulator's ground truth (sim/ground_truth), as an outside
tester with the real ROS 2 CLI would.
"""
from __future__ import annotations

import math
import time

import pytest
from sensor_msgs.msg import JointState

from gripper_common.stamps import header_stamp_s
from gripper_control.controller_node import OPENING_JOINT_NAME
from gripper_control.modes import Refusal, refusal_code
from gripper_msgs.action import GripperCommand
from gripper_msgs.msg import GripperState, SimGroundTruth
from gripper_msgs.srv import SetForce, SetOpening
from support.processes import wait_until
from support.reliability import Gripper, ros_now
from support.suite import OPEN_SIM, start_suite

pytestmark = pytest.mark.system
MODES = {v: k for k, v in vars(GripperState).items() if k.isupper() and isinstance(v, int)}


class Chain:
    def __init__(self, ros) -> None:
        self.ros = ros
        self.truth = ros.subscribe(SimGroundTruth, '/sim/ground_truth')
        self.state = ros.subscribe(GripperState, '/state', 10)
        self.state.wait_for(lambda m: m.mode == GripperState.IDLE and math.isfinite(m.opening),
                            20.0, 'the controller idle with sensor data')

    def assert_unchanged(self, opening_m: float, span_s: float = 0.5) -> None:
        """Over ``span_s`` of the simulator's stamps from now, the opening stays at
        ``opening_m`` and the controller IDLE."""
        self.state.clear()
        start_s = ros_now(self.ros)
        self.truth.wait_for(lambda m: header_stamp_s(m) >= start_s + span_s, 10.0,
                            f'{span_s} s of ground truth')
        openings = [m.opening for m in self.truth.snapshot() if header_stamp_s(m) >= start_s]
        assert max(abs(opening - opening_m) for opening in openings) < 2e-5, 'nothing moves'
        modes = {MODES[m.mode] for m in self.state.snapshot()}
        assert modes <= {'IDLE'}, modes

    def set_opening(self, opening):
        return self.ros.call(SetOpening, '/set_opening', SetOpening.Request(opening=opening))

    def set_force(self, force=0.0, level=0, width=0.0):
        return self.ros.call(SetForce, '/set_force', SetForce.Request(
            force=force, level=level, expected_width=width))


@pytest.fixture
def open_chain(ros, launch):
    start_suite(ros, launch, *OPEN_SIM)
    return Chain(ros)


@pytest.fixture(scope='class')
def idle_chain(ros, class_launch):
    with ros.scoped():
        start_suite(ros, class_launch, *OPEN_SIM)
        yield Chain(ros)


@pytest.fixture
def grasp_chain(ros, launch, request):
    scenario = getattr(request, 'param', 'centred')
    start_suite(ros, launch, 'backend:=sim', f'sim.scenario:={scenario}',
                'sim.initial_opening_m:=0.034')
    return Chain(ros)


def test_move_reaches_target_without_overshoot(open_chain):
    chain = open_chain
    start = chain.truth.wait_for(timeout_s=10.0).opening
    reply = chain.set_opening(0.03)
    assert reply.success, reply.message
    wait_until(lambda: (chain.state.latest().mode == GripperState.IDLE or
                        chain.state.latest().at_target) and
               abs(chain.truth.latest().opening - 0.03) < 5e-4, 15.0, 'the move to 30 mm')
    time.sleep(0.3)
    openings = [m.opening for m in chain.truth.snapshot()]
    assert start > 0.045
    # 0.1 mm is judged in simulated time (tests/control/test_closed_loop.py); here the
    # latency is the machine's (0.165 mm was seen on a loaded one), so the stop tolerance.
    assert min(openings) > 0.03 - 5e-4, 'overshoot beyond 0.5 mm'
    assert abs(chain.truth.latest().opening - 0.03) <= 5e-4


def test_new_target_mid_move(open_chain):
    chain = open_chain
    assert chain.set_opening(0.02).success
    wait_until(lambda: chain.truth.latest() and chain.truth.latest().opening < 0.045, 10.0,
               'the first move under way')
    assert chain.set_opening(0.04).success
    wait_until(lambda: abs(chain.truth.latest().opening - 0.04) < 5e-4 and
               abs(chain.truth.latest().opening_rate) < 1e-4, 15.0, 'the new target reached')
    openings = [m.opening for m in chain.truth.snapshot()]
    assert min(openings) > 0.02 + 0.01, 'it turned back well before the old target'


class TestRefusals:
    """Bad openings and forces, refused with a code and nothing moving: one suite for the
    class (a refusal changes nothing; each test checks that it did not)."""

    @pytest.mark.parametrize('request_kind,opening,expected', [
        ('nan', math.nan, Refusal.NOT_FINITE), ('inf', math.inf, Refusal.NOT_FINITE),
        ('outside', 0.091, Refusal.OUT_OF_STROKE)])
    def test_bad_openings_refused_and_nothing_moves(self, idle_chain, request_kind, opening,
                                                    expected):
        chain = idle_chain
        before = chain.truth.wait_for(timeout_s=10.0).opening
        reply = chain.set_opening(opening)
        assert not reply.success and refusal_code(reply.message) == expected, reply.message
        chain.assert_unchanged(before)

    @pytest.mark.parametrize('force,level,expected', [
        (-1.0, 0, Refusal.FORCE_OUT_OF_RANGE), (1000.0, 0, Refusal.FORCE_OUT_OF_RANGE),
        (math.nan, 0, Refusal.NOT_FINITE), (0.0, 9, Refusal.BAD_LEVEL)])
    def test_bad_forces_refused_and_nothing_moves(self, idle_chain, force, level, expected):
        before = idle_chain.truth.wait_for(timeout_s=10.0).opening
        reply = idle_chain.set_force(force, level)
        assert not reply.success and refusal_code(reply.message) == expected, reply.message
        idle_chain.assert_unchanged(before)


def test_unexpected_obstacle_stops_the_move(ros, launch):
    start_suite(ros, launch, 'backend:=sim', 'sim.scenario:=centred',
                'sim.initial_opening_m:=0.036')
    chain = Chain(ros)
    assert chain.set_opening(0.02).success   # the 30 mm object is in the way
    stopped = chain.state.wait_for(lambda m: m.mode == GripperState.STOPPED_ON_CONTACT, 15.0,
                                   'STOPPED_ON_CONTACT')
    assert stopped.detail
    time.sleep(0.5)
    truth = chain.truth.latest()
    # stopped at the 30 mm object (pressed in by the impact, F/k), far from the 20 mm target
    assert truth.opening > 0.029 and truth.armature_voltage == 0.0


@pytest.mark.parametrize('grasp_chain', ['centred', 'off_centre'], indirect=True)
@pytest.mark.parametrize('level,force', [(SetForce.Request.LOW, 5.0),
                                         (SetForce.Request.HIGH, 25.0)])
def test_grasp_settles_in_its_band(grasp_chain, level, force):
    chain = grasp_chain
    joints = chain.ros.subscribe(JointState, '/joint_states')
    # A grasp that a stale-data FAULT ended (a starved core) is asked again (Gripper.grasp).
    Gripper(chain.ros).grasp(None, level=level, timeout_s=45.0)
    time.sleep(1.0)
    forces = [0.5 * (m.fingers[0].force.z + m.fingers[1].force.z)
              for m in chain.truth.snapshot()[-50:]]
    assert max(forces) - min(forces) < 0.05 * force, 'the held force does not oscillate'
    assert forces[-1] == pytest.approx(force, abs=max(0.03 * force, 0.3) + 0.5)
    # joint_states (the controller's): the opening as position, the held force as effort
    joint = joints.wait_for(timeout_s=5.0)
    assert joint.name == [OPENING_JOINT_NAME] and len(joint.velocity) == 1
    assert joint.position[0] == pytest.approx(chain.truth.latest().opening, abs=5e-4)
    assert joint.effort[0] == pytest.approx(force, abs=max(0.03 * force, 0.3) + 0.5)


def test_action_goal_preemption_and_cancel(ros, open_chain):
    client = ros.action_client(GripperCommand, '/gripper_command')
    first = ros.send_goal(client, GripperCommand.Goal(opening=0.015), what='first goal accepted')
    assert first.accepted
    time.sleep(0.5)
    feedback = []
    second = ros.send_goal(client, GripperCommand.Goal(opening=0.06),
                           what='second goal accepted', feedback_callback=feedback.append)
    assert second.accepted
    from action_msgs.msg import GoalStatus
    first_result = ros.goal_result(first, what='the preempted result')
    assert first_result.status == GoalStatus.STATUS_ABORTED
    wait_until(lambda: feedback, 5.0, 'feedback of the second goal')
    cancel = ros.cancel_goal(second, what='cancel accepted')
    assert len(cancel.goals_canceling) == 1
    result = ros.goal_result(second, what='the canceled result')
    assert result.status == GoalStatus.STATUS_CANCELED
    time.sleep(0.5)
    held = open_chain.truth.latest().opening
    time.sleep(0.5)
    assert open_chain.truth.latest().opening == pytest.approx(held, abs=2e-5), 'cancel holds'


def test_action_goal_reaches_an_opening(ros, open_chain):
    client = ros.action_client(GripperCommand, '/gripper_command')
    handle = ros.send_goal(client, GripperCommand.Goal(opening=0.045), what='goal accepted')
    result = ros.goal_result(handle, 20.0).result
    assert result.reached_goal and not result.stalled
    assert result.opening == pytest.approx(0.045, abs=5e-4)
