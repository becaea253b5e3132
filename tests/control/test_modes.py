"""Intent validation: refused with a reason, nothing changes (STYLE: replies carry a reason)."""
from __future__ import annotations

import math

import pytest

from gripper_control.controller import GripperController, Measurement
from gripper_control.modes import ControllerConfig, Mode


@pytest.fixture
def controller(description) -> GripperController:
    c = GripperController(description)
    c.step(Measurement(stamp_s=0.0, opening_m=0.05, finger_forces_n=(0.0, 0.0), sequence=1),
           0.002)
    return c


def test_opening_outside_stroke_names_the_stroke(controller, description):
    reply = controller.set_opening(0.091)
    assert not reply.success
    stroke = description.stroke
    assert reply.message == (f'opening 0.091 m is outside the stroke '
                             f'{stroke.min_opening_m:.4g}-{stroke.max_opening_m:.4g} m')
    assert controller.state.mode == Mode.IDLE and controller.intent is None


@pytest.mark.parametrize('value, text', [(math.nan, 'finite'), (math.inf, 'finite'),
                                         (-math.inf, 'finite'), ('3 cm', 'number')])
def test_opening_must_be_a_finite_number(controller, value, text):
    reply = controller.set_opening(value)
    assert not reply.success and text in reply.message


@pytest.mark.parametrize('force', [-1.0, 0.0, 40.5, math.nan])
def test_force_outside_range_is_refused(controller, force):
    reply = controller.set_force(force)
    assert not reply.success
    assert 'force' in reply.message
    assert controller.intent is None


def test_force_message_states_the_allowed_range(controller):
    assert controller.set_force(41.0).message == 'force 41 N is outside (0, 40] N (max_force_n)'


@pytest.mark.parametrize('level, force', [(1, 5.0), (2, 12.0), (3, 25.0), ('high', 25.0)])
def test_levels_give_the_report_forces(controller, level, force):
    assert controller.set_force(level=level).success
    assert controller.intent.force_n == force


@pytest.mark.parametrize('level', [7, 'extreme', -1])
def test_unknown_level_lists_the_allowed_levels(controller, level):
    reply = controller.set_force(level=level)
    assert not reply.success and 'unknown level' in reply.message and 'low' in reply.message


def test_expected_width_outside_stroke_is_refused(controller):
    reply = controller.set_force(5.0, expected_width_m=0.1)
    assert not reply.success and 'expected_width' in reply.message


def test_goal_max_force_zero_means_the_configured_maximum(controller):
    assert controller.command_gripper(0.02, 0.0).success
    assert controller.intent.max_force_n == 40.0
    reply = controller.command_gripper(0.02, 50.0)
    assert not reply.success and 'max_force' in reply.message


def test_config_refuses_levels_above_max_force():
    with pytest.raises(ValueError, match='high_force_n'):
        ControllerConfig(max_force_n=20.0)


def test_commands_are_refused_during_fault(controller):
    controller.step(Measurement(stamp_s=0.002, opening_m=0.05, finger_forces_n=(0.0, 0.0),
                                sequence=2, fault=True, fault_reason='gauge 3 open'), 0.002)
    assert controller.state.mode == Mode.FAULT
    for reply in (controller.set_opening(0.03), controller.set_force(5.0), controller.stop(),
                  controller.command_gripper(0.03, 5.0)):
        assert not reply.success
        assert 'FAULT' in reply.message and 'gauge 3 open' in reply.message
