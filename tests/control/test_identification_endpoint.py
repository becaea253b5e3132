"""The controller node's identification endpoint (gripper_control.identification_endpoint) on
a real rclpy node and a real controller core: what each result publishes on
identified_plant, the other kind's last result carried along, and what is applied."""
from __future__ import annotations

import math

import numpy as np
import pytest
import rclpy

from gripper_control.blocked_gain import BlockedGainPlan, BlockedGainRun
from gripper_control.controller import GripperController
from gripper_control.identification import ExcitationPlan, IdentificationRun
from gripper_control.identification_endpoint import IdentificationEndpoint
from gripper_control.time_optimal import PlantModel
from gripper_msgs.msg import IdentifiedPlant


@pytest.fixture
def endpoint(description):
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('identification_endpoint_test', context=context)
    node.core = GripperController(description)
    node.nominal_model = PlantModel.from_description(description)
    node.latest_sample_missing = lambda: False
    endpoint = IdentificationEndpoint(node, apply=True)
    yield endpoint
    endpoint.close()
    node.destroy_node()
    rclpy.shutdown(context=context)


def ramp_on(gain_n_per_v: float, friction_v: float = 0.5, held_n: float = 5.0
            ) -> BlockedGainRun:
    """A finished ramp on a rigid object whose force is G_b (|u| - U_c) above the hold."""
    run = BlockedGainRun(BlockedGainPlan.from_hold())
    noise = np.random.default_rng(0)
    t, force_n = 0.0, held_n
    while (voltage := run.voltage(t, force_n, 0.03)) is not None:
        force_n = max(held_n, gain_n_per_v * (-voltage - friction_v)) + noise.normal(0.0, 0.05)
        t += 0.002
    assert run.finished
    return run


def publish_blocked(endpoint, run) -> IdentifiedPlant:
    endpoint._blocked_run = run
    endpoint._poll()
    return endpoint._last


def test_a_blocked_result_carries_the_free_one_and_is_applied(endpoint):
    endpoint._last = IdentifiedPlant(success=True, c1=4.2e-3, c2=11.0, applied=True,
                                     blocked_force_per_volt=math.nan)
    message = publish_blocked(endpoint, ramp_on(16.0))
    assert message.blocked and message.success, message.message
    assert message.blocked_force_per_volt == pytest.approx(16.0, rel=0.01)
    assert message.blocked_applied and 'force regulator uses it' in message.message
    assert (message.c1, message.c2, message.applied) == (4.2e-3, 11.0, True), 'carried'
    assert message.nominal_blocked_force_per_volt == pytest.approx(18.07, abs=0.01)
    core = endpoint.node.core
    assert core.model.blocked_force_n_per_v == message.blocked_force_per_volt
    assert core.supervisor.regulator.gain_n_per_v == message.blocked_force_per_volt

    # a free result after it (here a stopped excitation) carries the blocked one
    run = IdentificationRun(ExcitationPlan(), 0.0, None)
    run.abort('stopped by the test')
    endpoint._run = run
    endpoint._poll()
    free = endpoint._last
    assert not free.blocked and not free.success and 'stopped by the test' in free.message
    assert math.isnan(free.c1)
    assert free.blocked_force_per_volt == message.blocked_force_per_volt
    assert free.blocked_applied and free.blocked_message == message.blocked_message


def test_a_failed_blocked_run_publishes_why_and_applies_nothing(endpoint):
    run = BlockedGainRun(BlockedGainPlan.from_hold())
    run.voltage(0.0, 5.0, 0.03)
    run.abort('a move to 0.0500 m')
    message = publish_blocked(endpoint, run)
    assert message.blocked and not message.success
    assert 'a move to 0.0500 m' in message.blocked_message
    assert math.isnan(message.blocked_force_per_volt) and not message.blocked_applied
    nominal = endpoint.node.nominal_model
    assert endpoint.node.core.model.blocked_force_n_per_v == nominal.blocked_force_n_per_v


def test_an_implausible_gain_is_published_but_not_applied(endpoint):
    message = publish_blocked(endpoint, ramp_on(5.0, friction_v=0.2))
    assert message.success and message.blocked_force_per_volt == pytest.approx(5.0, rel=0.02)
    assert not message.blocked_applied and 'implausible_model' in message.message
    nominal = endpoint.node.nominal_model
    assert endpoint.node.core.model.blocked_force_n_per_v == nominal.blocked_force_n_per_v
