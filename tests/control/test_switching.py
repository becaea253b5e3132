"""Positioning as SPEC §4 says (issue #17), in simulated time through closed_loop.ClosedLoop.

The minimum time T* and the minimum-time switching distance are computed here from the
plant's two constants alone (eq. 3.17, x'' = -c2 x' + c1 u, |u| <= U, rest to rest), not
through gripper_control: +U for t1, then -U until the speed is zero exactly at the target.
Judged on the simulator's truth: settle (the first time after which the opening stays within
0.1 mm of the target), overshoot past the target, and the sign changes of the voltage the
motor got (0 V is no sign).
"""
from __future__ import annotations

import math

import pytest

from gripper_control.controller import GripperController
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from support.closed_loop import closing_move
from support.minimum_time import rest_to_rest

MOVES_M = (0.005, 0.01, 0.02, 0.05, 0.07)
SETTLE_BAND_M = 0.1e-3
OVERSHOOT_M = 0.1e-3
SWITCH_TOLERANCE_M = 0.05e-3


def run_move(description, distance_m: float, *, ideal: bool, seed: int = 0,
             delay_samples: int = 0, loss_probability: float = 0.0) -> dict:
    t_star, switch_m = rest_to_rest(description.c1_m_per_v_s2, description.c2_per_s,
                                    description.motor.max_voltage_v, distance_m)
    sim = Simulator(description, load_scenario('none'), ideal=ideal, seed=seed)
    move = closing_move(sim, GripperController(description), distance_m, 1.3 * t_star + 1.0,
                        delay_samples=delay_samples, loss_probability=loss_probability,
                        loss_seed=seed)
    # the first sample the motor brakes: its distance to the target, and the speed the
    # fingers then had (the minimum-time curve is judged from it)
    switch, speed = move.first_braking()
    return {
        't_star': t_star, 'settle': move.settle_s(SETTLE_BAND_M), 'switch_optimal_m': switch_m,
        'sign_changes': move.sign_changes(), 'switch_m': switch,
        'switch_speed_m_per_s': speed,
        'overshoot': move.overshoot_m(),
        'final_error': move.final_error_m(),
        'state': move.state,
    }


def minimum_time_switch_m(description, speed_m_per_s: float) -> float:
    """d_brake(w) under -U: the distance -U needs to stop from ``speed_m_per_s``."""
    c1, c2, u = description.c1_m_per_v_s2, description.c2_per_s, description.motor.max_voltage_v
    speed = c1 * u / c2
    t2 = math.log(1.0 + speed_m_per_s / speed) / c2
    return speed_m_per_s / c2 - speed * t2


def test_rest_to_rest_reproduces_the_report_switch(description):
    """The worked figure of SPEC §4: from the free speed -U stops in 0.248 mm."""
    free = description.c1_m_per_v_s2 * description.motor.max_voltage_v / description.c2_per_s
    assert minimum_time_switch_m(description, free) == pytest.approx(0.248e-3, abs=1e-6)
    t_star, switch_m = rest_to_rest(description.c1_m_per_v_s2, description.c2_per_s,
                                    description.motor.max_voltage_v, 0.07)
    assert switch_m == pytest.approx(0.248e-3, abs=2e-6)
    assert t_star == pytest.approx(0.07 / free + 1.0 / description.c2_per_s, rel=0.02)


@pytest.mark.parametrize('distance_m', MOVES_M)
def test_ideal_plant_switches_once_at_the_minimum_time_point(description, distance_m):
    r = run_move(description, distance_m, ideal=True)
    assert r['state'].at_target, r['state'].detail
    assert r['sign_changes'] == 1, r
    optimum_m = minimum_time_switch_m(description, r['switch_speed_m_per_s'])
    assert abs(r['switch_m'] - optimum_m) <= SWITCH_TOLERANCE_M, r
    assert r['settle'] <= 1.03 * r['t_star'], r
    assert r['overshoot'] <= OVERSHOOT_M, r


@pytest.mark.parametrize('seed', [0, 1, 2])
@pytest.mark.parametrize('distance_m', MOVES_M)
def test_default_plant_switches_at_most_twice(description, distance_m, seed):
    """Friction, backlash and the default sensor noise."""
    r = run_move(description, distance_m, ideal=False, seed=seed)
    assert r['state'].at_target, r['state'].detail
    assert r['sign_changes'] <= 2, r
    assert r['settle'] <= 1.10 * r['t_star'], r
    assert r['overshoot'] <= OVERSHOOT_M, r


@pytest.mark.parametrize('distance_m', MOVES_M)
def test_latency_and_lost_samples_still_end_at_the_target(description, distance_m):
    """20 ms from a sample to the controller and 30 % of the samples lost (the voltage then
    stays as last commanded): the move ends within 0.5 mm of its target, not on the stall
    check."""
    r = run_move(description, distance_m, ideal=False, delay_samples=10, loss_probability=0.3)
    assert not r['state'].stalled, r['state'].detail
    assert 'stalled' not in r['state'].detail, r['state'].detail
    assert r['final_error'] <= 0.5e-3, r
