"""The slip reflex (gripper_control.slip_reflex): grip harder while slip is reported on a hold.

Unit tests of the reflex on its own, then the whole chain in simulated time: the simulator's
object pulled along the faces (gripper_sim.slip, its own friction and gauges), every sample
through the driver's calibration and the contact estimator, the controller told the
estimator's slip report (support.closed_loop.ClosedLoop with an estimator), the issue's case:
a 5 N grasp, friction 0.4, a load ramping at 1 N/s to 8 N.
"""
from __future__ import annotations

import dataclasses
import math

import pytest

from gripper_control.controller import GripperController
from gripper_control.modes import ControllerConfig, Mode, Refusal, refusal_code
from gripper_control.slip_reflex import (
    REFLEX_OFF,
    REFLEX_ON,
    REFLEX_PARAMETER,
    SlipObservation,
    SlipReflex,
    SlipReflexConfig,
)
from gripper_estimation.estimator import ContactEstimator
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from support.closed_loop import ClosedLoop

SLIPPING = SlipObservation(True, 3.0, 0.3)
STILL = SlipObservation(False, 0.1, 0.01)


def test_the_reflex_steps_only_when_armed_holding_and_told_of_slip():
    config = SlipReflexConfig(force_step_n=2.0, step_interval_s=0.3, report_max_age_s=0.2)
    reflex = SlipReflex(config)
    reflex.observe(10.0, SLIPPING)
    assert reflex.step(True, 10.0, 5.0, 40.0) is None, 'not armed'
    reflex.arm(True)
    assert reflex.step(False, 10.0, 5.0, 40.0) is None, 'not holding'
    assert reflex.step(True, 10.5, 5.0, 40.0) is None, 'the report is 0.5 s old'
    step = reflex.step(True, 10.1, 5.0, 40.0)
    assert (step.from_n, step.to_n, reflex.steps) == (5.0, 7.0, 1)
    assert 'face load 3.00 N' in step.detail
    reflex.observe(10.2, SLIPPING)
    assert reflex.step(True, 10.2, 7.0, 40.0) is None, 'within step_interval_s'
    reflex.observe(10.45, SLIPPING)
    assert reflex.step(True, 10.45, 7.0, 40.0).to_n == 9.0
    reflex.observe(10.8, STILL)
    assert reflex.step(True, 10.8, 9.0, 40.0) is None, 'the slip stopped'


def test_the_reflex_never_asks_above_max_force():
    reflex = SlipReflex(SlipReflexConfig(force_step_n=2.0, step_interval_s=0.01))
    reflex.arm(True)
    target, time_s = 35.0, 0.0
    for _ in range(10):
        time_s += 0.1
        reflex.observe(time_s, SLIPPING)
        step = reflex.step(True, time_s, target, 40.0)
        if step is not None:
            target = step.to_n
    assert target == 40.0 and reflex.at_max and reflex.steps == 3
    reflex.arm(True)
    assert reflex.steps == 0 and not reflex.at_max, 'a new grasp starts over'


@pytest.mark.parametrize('choice, enabled, armed', [
    (REFLEX_PARAMETER, False, False), (REFLEX_PARAMETER, True, True),
    (REFLEX_ON, False, True), (REFLEX_OFF, True, False), (None, True, True)])
def test_set_force_arms_the_reflex_as_asked(description, choice, enabled, armed):
    config = ControllerConfig(slip_reflex=SlipReflexConfig(enabled=enabled))
    controller = GripperController(description, config)
    assert controller.set_force(5.0, expected_width_m=0.03, slip_reflex=choice).success
    assert controller.supervisor.reflex.armed == armed
    assert controller.set_opening(0.05).success
    assert not controller.supervisor.reflex.armed, 'a move disarms it'


@pytest.mark.parametrize('choice', [3, 255, -1, True, 1.0, math.nan])
def test_a_bad_reflex_choice_is_refused_and_changes_nothing(description, choice):
    controller = GripperController(description)
    before = controller.supervisor.mode
    reply = controller.set_force(5.0, slip_reflex=choice)
    assert not reply.success and refusal_code(reply.message) == Refusal.BAD_SLIP_REFLEX
    assert controller.supervisor.mode == before and controller.intent is None


# The chain in simulated time --------------------------------------------------------------

def pulled_grasp(description, reflex: int, seed: int = 1, duration_s: float = 34.0):
    """The `pulled` scenario (load from 20 s) grasped at 5 N with an expected width."""
    sim = Simulator(description, load_scenario('pulled'), seed=seed)
    loop = ClosedLoop(sim, GripperController(description), record=False,
                      estimator=ContactEstimator(description=description))
    loop.run(0.02)
    assert loop.controller.set_force(5.0, expected_width_m=0.03, slip_reflex=reflex).success
    states = []
    for _ in range(round(duration_s / loop.period_s)):
        states.append(loop.step().state)
    return sim, states


def test_the_reflex_keeps_a_pulled_object(description):
    sim, states = pulled_grasp(description, REFLEX_ON)
    slider = sim.contact.slider
    assert slider.load_n == pytest.approx(8.0), 'the pull reached its full 8 N'
    assert not slider.lost
    assert abs(slider.slide_m) < 2e-3, f'slid {slider.slide_m * 1e3:.2f} mm'
    final = states[-1]
    assert final.mode == Mode.HOLDING and final.slip_reflex_steps >= 1
    limit_n = ControllerConfig().max_force_n
    assert max(s.target_force_n for s in states if not math.isnan(s.target_force_n)) <= limit_n
    # 8 N on the faces takes more than 8 / (2 x 0.4) = 10 N of grip: the reflex raised it
    assert sim.truth.force_n[0, 2] > 10.0
    raised = [s for s in states if s.slip_reflex_steps > 0]
    assert raised[0].mode == Mode.FORCE_CONTROL and 'slip reflex step 1' in raised[0].detail
    before = states[states.index(raised[0]) - 1]
    assert before.mode == Mode.HOLDING, 'the first step comes from HOLDING'


def test_without_the_reflex_the_pulled_object_is_lost(description):
    sim, states = pulled_grasp(description, REFLEX_OFF, duration_s=28.0)
    assert sim.contact.slider.lost
    assert all(s.slip_reflex_steps == 0 for s in states)
    assert max(s.target_force_n for s in states if not math.isnan(s.target_force_n)) == 5.0


def test_no_step_while_approaching_even_if_told_of_slip(description):
    sim = Simulator(description, dataclasses.replace(load_scenario('centred'),
                                                     initial_opening_m=0.036), seed=0)
    loop = ClosedLoop(sim, GripperController(description), record=False)
    loop.run(0.02)
    controller = loop.controller
    assert controller.set_force(5.0, expected_width_m=0.03, slip_reflex=REFLEX_ON).success
    for _ in range(200):
        controller.observe_slip(sim.time_s, SLIPPING)
        state = loop.step().state
        assert state.mode != Mode.HOLDING
        assert state.target_force_n == 5.0 and state.slip_reflex_steps == 0
