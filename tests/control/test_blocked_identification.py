"""The controller's blocked-gain identification (GripperController.identify_blocked) from a
hold on the centred rigid object, on simulated units whose blocked force per volt (eq. 2.15
at s = 0) the controller is not told (gripper_sim.units), read through the driver's path."""
from __future__ import annotations

import dataclasses

import pytest

from gripper_control.modes import ControllerConfig, Mode, Refusal, refusal_code
from support.closed_loop import assert_refused_unchanged, unit_loop

LOW_GAIN_UNIT, HIGH_GAIN_UNIT = 5, 9      # G_b x0.86 and x1.13 of the description's


def loop_on(description, seed: int, opening_m: float = 0.036):
    return unit_loop(description, seed, opening_m, 'centred')


def hold(loop, force_n: float) -> float:
    assert loop.controller.set_force(force_n, expected_width_m=0.03).success
    loop.run_until_mode((Mode.HOLDING,), 40.0)
    return loop.controller.reported_force_n()


@pytest.mark.parametrize('seed', [LOW_GAIN_UNIT, HIGH_GAIN_UNIT])
def test_the_ramp_from_a_hold_gives_the_units_blocked_gain(description, seed):
    unit, loop = loop_on(description, seed)
    truth = unit.truth()
    nominal = description.blocked_force_n_per_v
    assert abs(truth.blocked_force_n_per_v / nominal - 1.0) > 0.1, 'a unit far from nominal'
    controller = loop.controller
    held_n = hold(loop, 5.0)
    reply = controller.identify_blocked()
    assert reply.success, reply.message
    voltages = []
    loop.run(20.0, until=lambda r: voltages.append(r.voltage_v) or
             r.state.mode != Mode.IDENTIFYING)
    state = loop.last.state
    assert state.mode == Mode.IDLE and 'ramp done' in state.detail, state.detail
    assert all(v <= 0.0 for v in voltages) and min(voltages) > -6.0, 'a slow closing ramp'
    run = controller.blocked_identification
    fit = run.fit()
    assert fit.gain_n_per_v.value == pytest.approx(truth.blocked_force_n_per_v, rel=0.02)
    # the intercept is the friction voltage plus the ramp's creep (blocked_gain docstring)
    assert 0.0 < fit.friction_voltage_v.value - truth.friction_voltage_v < 0.2
    # the raised force stays held at 0 V (self-locking screw)
    loop.run(1.0)
    raised_n = controller.reported_force_n()
    assert raised_n == pytest.approx(held_n + run.plan.rise_span_n, abs=3.0)
    assert loop.last.voltage_v == 0.0
    # put to work: the force regulator converts its drive with the identified gain
    model = dataclasses.replace(controller.model, blocked_force_n_per_v=fit.gain_n_per_v.value)
    assert controller.use_model(model).success
    assert controller.supervisor.regulator.gain_n_per_v == fit.gain_n_per_v.value
    assert controller.set_force(8.0, expected_width_m=0.03).success, 'it grasps on the result'
    loop.run_until_mode((Mode.HOLDING,), 40.0)
    assert controller.reported_force_n() == pytest.approx(8.0, abs=1.5)


@pytest.mark.parametrize('case', ['free', 'too_much_held', 'moving', 'approaching'])
def test_identify_blocked_is_refused_with_the_reason_and_changes_nothing(description, case):
    unit, loop = loop_on(description, 0, opening_m=0.04 if case == 'free' else 0.036)
    controller = loop.controller
    expected = {'free': Refusal.NOT_IN_CONTACT, 'too_much_held': Refusal.FORCE_OUT_OF_RANGE,
                'moving': Refusal.BUSY, 'approaching': Refusal.BUSY}[case]
    if case == 'too_much_held':
        hold(loop, 20.0)
    elif case == 'moving':
        assert controller.set_opening(0.06).success
        loop.run(0.2)
    elif case == 'approaching':
        assert controller.set_force(5.0).success
        loop.run(0.2)
    assert_refused_unchanged(loop, controller.identify_blocked, expected,
                             lambda: controller.blocked_identification)


def test_a_command_during_the_ramp_ends_it(description):
    _, loop = loop_on(description, 0)
    controller = loop.controller
    hold(loop, 5.0)
    assert controller.identify_blocked().success
    loop.run(1.5)
    assert loop.last.state.mode == Mode.IDENTIFYING
    assert controller.set_opening(0.05).success
    assert loop.step().state.mode == Mode.POSITIONING
    run = controller.blocked_identification
    assert run.done and 'move to 0.0500 m' in run.aborted
    with pytest.raises(ValueError, match='did not finish'):
        run.fit()


def test_a_fault_during_the_ramp_ends_it_at_0_v(description):
    _, loop = loop_on(description, 0)
    controller = loop.controller
    hold(loop, 5.0)
    assert controller.identify_blocked().success
    loop.run(1.5)
    faulty = dataclasses.replace(loop.measure(), fault=True, fault_reason='gauge 3 open')
    result = loop.step(faulty)
    assert result.state.mode == Mode.FAULT and result.voltage_v == 0.0
    run = controller.blocked_identification
    assert run.done and 'gauge 3 open' in run.aborted


def test_the_held_force_limit_follows_max_force_n(description):
    _, loop = loop_on(description, 0)
    controller = loop.controller
    controller.config = dataclasses.replace(ControllerConfig(), max_force_n=22.0,
                                            high_force_n=20.0)
    hold(loop, 5.0)
    reply = controller.identify_blocked()   # 5 N + 20 N would pass 22 N less the margin
    assert refusal_code(reply.message) == Refusal.FORCE_OUT_OF_RANGE, reply.message
    assert 'max_force_n' in reply.message


def test_a_model_far_from_the_description_is_not_used(description):
    _, loop = loop_on(description, 0)
    controller = loop.controller
    model = controller.model
    for wrong in ({'blocked_force_n_per_v': 0.0}, {'blocked_force_n_per_v': -15.0},
                  {'c1_m_per_v_s2': model.c1_m_per_v_s2 * 3.0}, {'c2_per_s': float('nan')}):
        reply = controller.use_model(dataclasses.replace(model, **wrong))
        assert refusal_code(reply.message) == Refusal.IMPLAUSIBLE_MODEL, wrong
        assert controller.model is model


def test_a_new_model_keeps_the_loop_delay_the_regulator_learnt(description):
    _, loop = loop_on(description, 0)
    controller = loop.controller
    controller.supervisor.regulator.learnt_lead_s = 0.07
    model = dataclasses.replace(controller.model, blocked_force_n_per_v=17.0)
    assert controller.use_model(model).success
    assert controller.supervisor.regulator.learnt_lead_s == 0.07
    assert controller.supervisor.regulator.gain_n_per_v == 17.0
