"""Intent validation: refused with a code and a reason, nothing changes (STYLE: replies carry
a reason, reasons as codes); the configuration's parameters and their ranges."""
from __future__ import annotations

import dataclasses
import math

import pytest

from gripper_control.controller import GripperController, Measurement
from gripper_control.force_control import ForceControlConfig
from gripper_control.modes import (
    ControllerConfig,
    Fault,
    JointCommand,
    Mode,
    Refusal,
    Reply,
    controller_config,
    controller_parameter_specs,
    read_joint_command,
    refusal_code,
)
from gripper_control.time_optimal import PositioningConfig


@pytest.fixture
def controller(description) -> GripperController:
    c = GripperController(description)
    c.step(Measurement(stamp_s=0.0, opening_m=0.05, finger_forces_n=(0.0, 0.0), sequence=1),
           0.002)
    return c


def test_opening_outside_stroke_names_the_stroke(controller, description):
    reply = controller.set_opening(0.091)
    assert not reply.success and reply.code == Refusal.OUT_OF_STROKE
    stroke = description.stroke
    assert reply.message == (f'out_of_stroke: opening 0.091 m is outside the stroke '
                             f'{stroke.min_opening_m:.4g}-{stroke.max_opening_m:.4g} m')
    assert refusal_code(reply.message) == Refusal.OUT_OF_STROKE
    assert controller.state.mode == Mode.IDLE and controller.intent is None


@pytest.mark.parametrize('value, code', [(math.nan, Refusal.NOT_FINITE),
                                         (math.inf, Refusal.NOT_FINITE),
                                         (-math.inf, Refusal.NOT_FINITE),
                                         ('3 cm', Refusal.NOT_A_NUMBER)])
def test_opening_must_be_a_finite_number(controller, value, code):
    reply = controller.set_opening(value)
    assert not reply.success and refusal_code(reply.message) == code


@pytest.mark.parametrize('force, code', [(-1.0, Refusal.FORCE_OUT_OF_RANGE),
                                         (0.0, Refusal.FORCE_OUT_OF_RANGE),
                                         (40.5, Refusal.FORCE_OUT_OF_RANGE),
                                         (math.nan, Refusal.NOT_FINITE)])
def test_force_outside_range_is_refused(controller, force, code):
    reply = controller.set_force(force)
    assert not reply.success
    assert reply.code == code and refusal_code(reply.message) == code
    assert controller.intent is None


def test_force_message_states_the_allowed_range(controller):
    assert controller.set_force(41.0).message == \
        'force_out_of_range: force 41 N is outside (0, 40] N (max_force_n)'


def test_custom_level_needs_a_force(controller):
    reply = controller.set_force(None, level=0)
    assert not reply.success and reply.code == Refusal.MISSING_FORCE


@pytest.mark.parametrize('level, force', [(1, 5.0), (2, 12.0), (3, 25.0), ('high', 25.0)])
def test_levels_give_the_report_forces(controller, level, force):
    assert controller.set_force(level=level).success
    assert controller.intent.force_n == force


@pytest.mark.parametrize('level', [7, 'extreme', -1])
def test_unknown_level_lists_the_allowed_levels(controller, level):
    reply = controller.set_force(level=level)
    assert not reply.success and reply.code == Refusal.BAD_LEVEL and 'low' in reply.message


def test_expected_width_outside_stroke_is_refused(controller):
    reply = controller.set_force(5.0, expected_width_m=0.1)
    assert not reply.success and refusal_code(reply.message) == Refusal.OUT_OF_STROKE


def test_goal_max_force_zero_means_the_configured_maximum(controller):
    assert controller.command_gripper(0.02, 0.0).success
    assert controller.intent.max_force_n == 40.0
    reply = controller.command_gripper(0.02, 50.0)
    assert not reply.success and refusal_code(reply.message) == Refusal.FORCE_OUT_OF_RANGE


def test_config_refuses_levels_above_max_force():
    with pytest.raises(ValueError, match='high_force_n'):
        ControllerConfig(max_force_n=20.0)


def test_commands_are_refused_during_fault(controller):
    controller.step(Measurement(stamp_s=0.002, opening_m=0.05, finger_forces_n=(0.0, 0.0),
                                sequence=2, fault=True, fault_reason='gauge 3 open'), 0.002)
    assert controller.state.mode == Mode.FAULT
    assert refusal_code(controller.state.detail) == Fault.SENSOR_FAULT
    for reply in (controller.set_opening(0.03), controller.set_force(5.0), controller.stop(),
                  controller.command_gripper(0.03, 5.0)):
        assert not reply.success and refusal_code(reply.message) == Refusal.IN_FAULT
        assert 'gauge 3 open' in reply.message      # the fault's reason, for a person


def test_accepted_replies_carry_no_code(controller):
    reply = controller.set_opening(0.03)
    assert reply.success and reply.code is None and refusal_code(reply.message) == ''
    assert refusal_code(controller.stop().message) == ''     # 'stopped: ...' is no code
    with pytest.raises(ValueError):
        Reply(success=False, message='no code')


# parameters --------------------------------------------------------------------------------

def test_every_parameter_has_a_range_holding_its_default_and_a_description():
    specs = controller_parameter_specs()
    names = [spec.name for spec in specs]
    assert len(names) == len(set(names))
    for spec in specs:
        assert spec.description and 'docstring' not in spec.description, spec.name
        assert spec.check(spec.default) is None, spec.name
        if not isinstance(spec.default, bool):
            assert spec.min is not None and spec.max is not None, spec.name
            # a stiffness (N/m) is the one quantity whose real range passes 1e6
            limit = 1e10 if spec.name.endswith('_n_per_m') else 1e6
            assert spec.max < limit, f'{spec.name}: a generic range'


@pytest.mark.parametrize('config_class, prefix', [(ControllerConfig, ''),
                                                  (PositioningConfig, 'positioning.'),
                                                  (ForceControlConfig, 'force.')])
def test_every_scalar_field_is_a_parameter(config_class, prefix):
    declared = {spec.name for spec in controller_parameter_specs()}
    scalars = {f'{prefix}{f.name}' for f in dataclasses.fields(config_class)
               if f.default is not dataclasses.MISSING}
    assert scalars <= declared


def test_parameters_at_their_defaults_give_the_default_configuration():
    values = {spec.name: spec.default for spec in controller_parameter_specs()}
    assert controller_config(values) == ControllerConfig()
    assert controller_config(values | {'force.settle_s': 0.4}).force.settle_s == 0.4


# control_msgs/ParallelGripperCommand goals: a JointState for the one joint of joint_states.
JOINT = 'gripper_opening'


@pytest.mark.parametrize('velocity, effort, max_force', [([], [], 0.0), ([0.01], [12.0], 12.0)])
def test_joint_command_reads_the_opening_and_the_force_limit(velocity, effort, max_force):
    command, refusal = read_joint_command([JOINT], [0.03], velocity, effort, JOINT)
    assert refusal is None
    assert command == JointCommand(opening_m=0.03, max_force_n=max_force)


@pytest.mark.parametrize('names, positions, velocity, effort, code, says', [
    (['finger_joint'], [0.03], [], [], Refusal.WRONG_JOINT, "'gripper_opening'"),
    ([], [0.03], [], [], Refusal.BAD_COMMAND_SIZE, '0 joints'),
    ([JOINT, JOINT], [0.03, 0.03], [], [], Refusal.BAD_COMMAND_SIZE, '2 joints'),
    ([JOINT], [], [], [], Refusal.BAD_COMMAND_SIZE, 'position has 0 values'),
    ([JOINT], [0.03, 0.04], [], [], Refusal.BAD_COMMAND_SIZE, 'position has 2 values'),
    ([JOINT], [0.03], [1.0, 2.0], [], Refusal.BAD_COMMAND_SIZE, 'velocity has 2 values'),
    ([JOINT], [0.03], [], [1.0, 2.0], Refusal.BAD_COMMAND_SIZE, 'effort has 2 values'),
])
def test_joint_command_refusals_name_the_joint_or_the_sizes(names, positions, velocity, effort,
                                                            code, says):
    command, refusal = read_joint_command(names, positions, velocity, effort, JOINT)
    assert command is None and refusal.code == code
    assert refusal_code(refusal.message) == code and says in refusal.message
