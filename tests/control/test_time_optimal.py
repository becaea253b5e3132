"""Switching math, T* and the ramp of the time-optimal positioner (SPEC §4)."""
from __future__ import annotations

import math

import pytest

from gripper_control.time_optimal import (
    PlantModel,
    TimeOptimalPositioner,
    VoltageRamp,
    braking_distance_m,
    braking_speed_m_per_s,
    braking_time_s,
    constant_voltage_state,
    minimum_time_s,
)


@pytest.fixture
def model(description) -> PlantModel:
    return PlantModel.from_description(description)


@pytest.mark.parametrize('distance_m, expected_s', [
    (0.005, 0.69), (0.01, 1.26), (0.02, 2.39), (0.05, 5.77), (0.07, 8.03)])
def test_minimum_time_matches_spec(description, distance_m, expected_s):
    assert minimum_time_s(distance_m, description) == pytest.approx(expected_s, abs=0.006)


def test_minimum_time_is_reached_by_one_switch(model):
    """Integrating +U for t1 then -U for t2 (eqs 3.22-3.23) ends at rest at the distance."""
    distance = 0.02
    total = minimum_time_s(distance, model)
    a = model.free_speed_m_per_s()
    # D = a (t1 - t2) and T = t1 + t2.
    t2 = (total - distance / a) / 2.0
    t1 = total - t2
    x, v = constant_voltage_state(model, 0.0, 0.0, model.max_voltage_v, t1)
    x, v = constant_voltage_state(model, x, v, -model.max_voltage_v, t2)
    assert x == pytest.approx(distance, abs=1e-7)
    assert v == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize('speed', [1e-4, 1e-3, 5e-3, 8.8e-3])
def test_braking_distance_is_where_the_braking_arc_stops(model, speed):
    t_b = braking_time_s(model, speed)
    x, v = constant_voltage_state(model, 0.0, speed, -model.max_voltage_v, t_b)
    assert v == pytest.approx(0.0, abs=1e-9)
    assert x == pytest.approx(braking_distance_m(model, speed), rel=1e-9)


def test_braking_distance_from_free_speed_is_a_quarter_millimetre(model):
    assert braking_distance_m(model, model.free_speed_m_per_s()) == pytest.approx(0.248e-3,
                                                                                  abs=2e-6)


@pytest.mark.parametrize('distance', [1e-9, 1e-6, 1e-4, 2.4e-4, 1e-3])
def test_braking_speed_inverts_braking_distance(model, distance):
    speed = braking_speed_m_per_s(model, distance)
    assert braking_distance_m(model, speed) == pytest.approx(distance, rel=1e-6)


def test_ramp_is_continuous_and_takes_the_ramp_time(model):
    ramp = VoltageRamp(model.max_voltage_v, 0.008)
    ramp.reset(24.0)
    values = [ramp.step(-24.0, 0.002) for _ in range(6)]
    steps = [abs(b - a) for a, b in zip(([24.0] + values)[:-1], values, strict=True)]
    assert max(steps) <= 12.0 + 1e-9
    assert values[3] == pytest.approx(-24.0)
    assert ramp.step(-100.0, 0.002) == -24.0   # clamped at U


def test_positioner_accelerates_far_from_target_and_brakes_on_the_curve(model):
    pos = TimeOptimalPositioner(model)
    pos.set_target(0.03)
    far = pos.command(0.05, 0.0)
    assert far.voltage_v == pytest.approx(-model.max_voltage_v)
    w = model.free_speed_m_per_s()
    # Just inside the switching distance at full closing speed: full reverse voltage.
    switch = pos.switching_distance_m(w)
    near = pos.command(0.03 + 0.9 * switch, -w)
    assert near.voltage_v > 0.5 * model.max_voltage_v
    assert near.braking
    # Well outside it (a move of its own: the switch is once per move): still driving.
    fresh = TimeOptimalPositioner(model)
    fresh.set_target(0.03)
    assert fresh.command(0.03 + 3 * switch, -w).voltage_v == \
        pytest.approx(-model.max_voltage_v)


def test_braking_never_turns_into_drive_until_the_fingers_rest(model):
    """After the switch the voltage stays on the braking side or at 0 V, whatever the speed
    estimate says, until the fingers rest short of the tolerance; only then a creep (drive)
    finishes the move, slow enough that 0 V stops it short of the target."""
    pos = TimeOptimalPositioner(model)
    pos.set_target(0.03)
    w = model.free_speed_m_per_s()
    switch = pos.switching_distance_m(w)
    assert pos.command(0.03 + 0.9 * switch, -w).voltage_v > 0.0       # the switch: braking
    # A speed estimate that reads slow (noise): the loop would drive; the phase coasts.
    assert pos.command(0.03 + 0.5 * switch, -0.1 * w).voltage_v == 0.0
    # At rest 0.3 mm short: the creep drives, at most at the speed 0 V stops within the gap.
    creep = pos.command(0.0303, 0.0, 0.002)
    assert creep.voltage_v < 0.0
    assert pos.command(0.0303, -0.004, 0.002).voltage_v == 0.0   # faster than c2 d: coast


def test_positioner_replans_a_reversed_target_mid_motion(model):
    pos = TimeOptimalPositioner(model)
    pos.set_target(0.06)                       # behind the motion
    out = pos.command(0.05, -model.free_speed_m_per_s())
    assert out.voltage_v == pytest.approx(model.max_voltage_v)


def test_positioner_holds_zero_inside_tolerance_at_rest(model):
    pos = TimeOptimalPositioner(model)
    pos.set_target(0.03)
    out = pos.command(0.03 + 0.5 * pos.config.tolerance_m, 0.0, 0.01)
    assert not out.at_target           # rest not yet confirmed
    for _ in range(3):
        out = pos.command(0.03 + 0.5 * pos.config.tolerance_m, 0.0, 0.01)
    assert out.at_target and out.voltage_v == 0.0
    # Hysteresis: a small disturbance does not restart the move.
    assert pos.command(0.03 + 2 * pos.config.tolerance_m, 0.0).at_target


def test_reference_speed_is_continuous(model):
    pos = TimeOptimalPositioner(model)
    distances = [i * 1e-6 for i in range(1, 2000)]
    speeds = [pos.reference_speed_m_per_s(d)[0] for d in distances]
    assert all(b >= a for a, b in zip(speeds[:-1], speeds[1:], strict=True))
    assert max(b - a for a, b in zip(speeds[:-1], speeds[1:], strict=True)) < 1e-4
    assert math.isclose(pos.reference_speed_m_per_s(0.0)[0], 0.0)
