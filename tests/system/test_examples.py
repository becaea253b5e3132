"""The README's robot-stack example, run as written: gripper_bringup/examples/gripper_cmd_client.py
against the real suite (driver on the simulator, estimator, controller) under ``/gripper``.

The example is run as a process, as a user would run it, so it cannot rot: the move is judged on
the simulator's ground truth, a refused goal on the script's exit code and message.
"""
from __future__ import annotations

import math
import pathlib
import re

import pytest

from gripper_msgs.msg import GripperState, SimGroundTruth
from support.suite import OPEN_SIM, start_suite

pytestmark = pytest.mark.system
REPO = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE = REPO / 'gripper_bringup' / 'examples' / 'gripper_cmd_client.py'
NAMESPACE = '/gripper'
TIMEOUT_S = 60.0
RESULT = re.compile(r'result: status=(\d+) position=(\S+) effort=(\S+) '
                    r'reached_goal=(True|False) stalled=(True|False)')


@pytest.fixture
def suite(ros, launch, safety_monitor):
    safety_monitor.watch(NAMESPACE)
    start_suite(ros, launch, *OPEN_SIM, namespace=NAMESPACE)
    truth = ros.subscribe(SimGroundTruth, f'{NAMESPACE}/sim/ground_truth')
    state = ros.subscribe(GripperState, f'{NAMESPACE}/state', 10)
    state.wait_for(lambda m: m.mode == GripperState.IDLE and math.isfinite(m.opening),
                   TIMEOUT_S, 'the controller idle with sensor data')
    return truth


def run_example(launch, *args: str):
    process = launch(str(EXAMPLE), '--action', f'{NAMESPACE}/gripper_cmd', '--timeout', '30',
                     *args, script=True, label='gripper_cmd_client')
    code = process.wait(TIMEOUT_S)
    assert code is not None, f'the example did not finish in {TIMEOUT_S} s:\n{process.log()}'
    return code, process.log()


def test_example_client_moves_the_gripper(suite, launch):
    code, log = run_example(launch, '--opening', '0.045', '--max-effort', '12')
    assert code == 0, log
    match = RESULT.search(log)
    assert match, log
    status, position, _, reached_goal, stalled = match.groups()
    assert int(status) == 4, log     # action_msgs/GoalStatus.STATUS_SUCCEEDED
    assert float(position) == pytest.approx(0.045, abs=5e-4), log
    assert (reached_goal, stalled) == ('True', 'False'), log
    assert 'feedback:' in log, log
    assert suite.latest().opening == pytest.approx(0.045, abs=5e-4)


def test_example_client_reports_a_refused_goal(suite, launch):
    before = suite.wait_for(timeout_s=TIMEOUT_S).opening
    code, log = run_example(launch, '--opening', '0.091')
    assert code == 1, log
    assert 'goal rejected' in log and '/rosout' in log, log
    assert suite.latest().opening == pytest.approx(before, abs=5e-5)
