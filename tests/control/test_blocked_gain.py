"""The blocked force per volt (gripper_control.blocked_gain) on simulated motors it is not told
(support/blocked_run.py: their own torque constant and friction, read through the gauges)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gripper_control.blocked_gain import BlockedGainPlan, BlockedGainRun
from gripper_sim.units import scaled
from support.blocked_run import run_on


@pytest.mark.parametrize('scale, friction_n', [(1.0, 10.0), (1.15, 5.0), (0.85, 20.0)])
def test_the_ramp_gives_the_motors_blocked_gain(description, scale, friction_n):
    unit = scaled(description, scale, scale, scale)   # the torque constant alone
    true_gain = unit.blocked_force_n_per_v
    true_friction_v = friction_n / true_gain
    # the free identification's friction voltage starts the plan (here the truth, 10 % off)
    run = BlockedGainRun(BlockedGainPlan.above_friction(1.1 * true_friction_v))
    voltages = run_on(description, unit, friction_n, run)
    fit = run.fit()
    assert fit.gain_n_per_v.value == pytest.approx(true_gain, rel=0.03)
    if scale != 1.0:
        assert abs(fit.gain_n_per_v.value / description.blocked_force_n_per_v - 1.0) > 0.1
    # the intercept carries the creep's voltage too (module docstring): a little above
    assert 0.0 <= fit.friction_voltage_v.value - true_friction_v < 0.15
    assert fit.samples >= run.plan.min_samples and fit.residual_rms_n < 0.5
    assert all(v < 0.0 for v in voltages), 'closing only'
    assert max(abs(v) for v in voltages) <= run.plan.ramp_end_v


def test_no_object_no_contact(description):
    run = BlockedGainRun(BlockedGainPlan(max_approach_s=1.0))
    run_on(description, description, 10.0, run, scenario='none', start_m=0.04)
    assert 'no contact' in run.aborted
    with pytest.raises(ValueError, match='did not finish'):
        run.fit()


def test_the_force_limit_ends_the_ramp(description):
    run = BlockedGainRun(BlockedGainPlan(ramp_end_v=5.0, max_force_n=15.0))
    run_on(description, description, 10.0, run)
    assert 'limit 15' in run.aborted
    with pytest.raises(ValueError):
        run.fit()


@pytest.mark.parametrize('friction_v', [math.nan, math.inf, -0.1])
def test_a_bad_friction_voltage_is_refused(friction_v):
    with pytest.raises(ValueError, match='friction voltage'):
        BlockedGainPlan.above_friction(friction_v)


@pytest.mark.parametrize('fields', [{'approach_voltage_v': math.nan},
                                    {'ramp_end_v': 0.5},
                                    {'ramp_rate_v_per_s': 0.0}])
def test_a_bad_plan_is_refused(fields):
    with pytest.raises(ValueError, match='ramp end'):
        BlockedGainPlan(**fields)


def test_the_runs_first_sample_with_a_nan_force_ends_it():
    run = BlockedGainRun(BlockedGainPlan())
    assert run.voltage(0.0, math.nan) is None and run.done and 'nan' in run.aborted


def test_a_rise_span_inside_the_fits_start_is_refused():
    with pytest.raises(ValueError, match='rise span'):
        BlockedGainPlan(rise_span_n=1.0)


def ramp_with(plan: BlockedGainPlan, force_of, opening_of=lambda t: 0.03, period_s=0.002):
    """Feed the run synthetic samples: force_of(t) and opening_of(t) until it ends."""
    run = BlockedGainRun(plan)
    t = 0.0
    while run.voltage(t, force_of(t), opening_of(t)) is not None:
        t += period_s
        assert t < 60.0
    return run


def test_a_force_that_does_not_follow_the_voltage_is_no_fit():
    rng = np.random.default_rng(0)
    # a yielding object: the force rises once past the held one, then sags, noisy
    run = ramp_with(BlockedGainPlan.from_hold(),
                    lambda t: 5.0 if t < 2.0 else 8.0 + rng.normal(0.0, 1.0))
    assert run.finished and len(run.forces_n) >= run.plan.min_samples
    with pytest.raises(ValueError, match='did not rise along a line'):
        run.fit()


def test_an_object_that_slips_out_ends_the_ramp():
    run = ramp_with(BlockedGainPlan.from_hold(), lambda t: 5.0 if t < 1.5 else 1.0)
    assert 'slipped' in run.aborted


def test_fingers_closing_past_the_contact_end_the_ramp():
    run = ramp_with(BlockedGainPlan.from_hold(), lambda t: 5.0,
                    lambda t: 0.03 - max(t - 1.0, 0.0) * 2e-3)
    assert 'object is lost' in run.aborted
