"""The plant against the derived numbers of SPEC §3-4 (report eqs 2.11-2.16, 3.22-3.23)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gripper_description.description import GripperDescription
from gripper_sim.plant import PlantConfig
from gripper_sim.scenario import ObjectSpec, Scenario, load_scenario
from gripper_sim.simulator import Simulator

# SPEC §3-4 "derived" figures: the oracles these tests compare the simulation with.
SPEC_FREE_SPEED_M_PER_S = 8.86e-3
SPEC_TIME_CONSTANT_S = 0.091
SPEC_BLOCKED_FORCE_N_PER_V = 18.07
SPEC_BRAKING_DISTANCE_M = 0.25e-3
MID_STROKE_M = 0.035


@pytest.fixture(scope='module')
def description() -> GripperDescription:
    return GripperDescription.default()


@pytest.fixture
def free_sim(description):
    """Ideal plant, nothing to grasp, at rest mid-stroke."""
    sim = Simulator(description, load_scenario('none'), ideal=True)
    sim.reset(MID_STROKE_M)
    return sim


def run_until(sim: Simulator, voltage_v: float, condition, limit_s: float) -> float:
    """Advance step by step until ``condition(truth)``; return the elapsed time."""
    start = sim.time_s
    while not condition(sim.truth):
        if sim.time_s - start > limit_s:
            raise AssertionError(f'condition not met within {limit_s} s')
        sim.advance(voltage_v, sim.step_s)
    return sim.time_s - start


@pytest.mark.parametrize('sign', [1.0, -1.0])
def test_free_speed_at_full_voltage(free_sim, description, sign):
    free_sim.advance(sign * description.motor.max_voltage_v, 1.0)
    speed = sign * free_sim.truth.velocity_m_per_s
    assert speed == pytest.approx(SPEC_FREE_SPEED_M_PER_S, rel=0.01)
    assert speed == pytest.approx(description.free_speed_m_per_s, rel=1e-4)


def test_mechanical_time_constant(free_sim, description):
    final = description.free_speed_m_per_s
    elapsed = run_until(free_sim, description.motor.max_voltage_v,
                        lambda t: t.velocity_m_per_s >= (1.0 - math.exp(-1.0)) * final, 1.0)
    assert elapsed == pytest.approx(SPEC_TIME_CONSTANT_S, rel=0.02)


def test_braking_distance_from_free_speed(free_sim, description):
    u = description.motor.max_voltage_v
    free_sim.advance(u, 1.0)
    start = free_sim.truth.opening_m
    run_until(free_sim, -u, lambda t: t.motor_velocity_m_per_s <= 0.0, 1.0)
    distance = free_sim.truth.opening_m - start
    assert distance == pytest.approx(SPEC_BRAKING_DISTANCE_M, rel=0.03)
    # And exactly the model's: v_inf (1 - ln 2) / c2.
    assert distance == pytest.approx(
        description.free_speed_m_per_s * (1.0 - math.log(2.0)) / description.c2_per_s, rel=0.01)


@pytest.mark.parametrize('voltage_v', [24.0, 10.0, -5.0])
def test_positional_solution_eq_3_22(free_sim, description, voltage_v):
    """Eqs 3.22-3.23: x1(t) = x0 + (c1 u / c2) t + (c1 u / c2^2) (exp(-c2 t) - 1),
    x2(t) = (c1 u / c2) (1 - exp(-c2 t)), on the ideal plant."""
    c1, c2 = description.c1_m_per_v_s2, description.c2_per_s
    x0 = free_sim.truth.opening_m
    for t_s in (0.02, 0.05, 0.1, 0.3, 0.8):
        free_sim.advance(voltage_v, t_s - free_sim.time_s)
        x1 = x0 + c1 * voltage_v / c2 * t_s + c1 * voltage_v / c2 ** 2 * (math.exp(-c2 * t_s) - 1)
        x2 = c1 * voltage_v / c2 * (1.0 - math.exp(-c2 * t_s))
        # The model neglects L_a; the simulator's only difference is the armature's 0.29 ms
        # lag tau_e = L_a/R_a, worth about x2 tau_e in opening and c1 u tau_e in velocity.
        tau_e = description.motor.armature_inductance_h / description.motor.armature_resistance_ohm
        assert free_sim.truth.opening_m == pytest.approx(x1, abs=1.5 * abs(x2) * tau_e + 1e-9)
        assert free_sim.truth.velocity_m_per_s == pytest.approx(
            x2, abs=1.5 * abs(c1 * voltage_v) * tau_e)


def blocked_sim(description, stiffness_n_per_m: float, ideal: bool) -> Simulator:
    """Fingers just touching a bolted centred object, at rest."""
    width = 0.03
    scenario = Scenario('blocked', object=ObjectSpec(width_m=width,
                                                     contact_stiffness_n_per_m=stiffness_n_per_m),
                        initial_opening_m=width)
    return Simulator(description, scenario, ideal=ideal)


@pytest.mark.parametrize('voltage_v', [2.0, 12.0])
def test_blocked_force_per_volt(description, voltage_v):
    """Quasi-static ramp onto a stiff bolted object, then hold: F_z = 18.07 N/V at standstill."""
    sim = blocked_sim(description, 5e6, ideal=True)
    ramp_steps = 200
    for k in range(1, ramp_steps + 1):
        sim.advance(-voltage_v * k / ramp_steps, 0.03)
    sim.advance(-voltage_v, 1.0)
    truth = sim.truth
    assert truth.in_contact == (True, True)
    per_volt = truth.force_n[:, 2] / voltage_v
    np.testing.assert_allclose(per_volt, SPEC_BLOCKED_FORCE_N_PER_V, rtol=0.015)
    assert -truth.motor_force_n / voltage_v == pytest.approx(SPEC_BLOCKED_FORCE_N_PER_V, rel=0.002)


def grasp(sim: Simulator, voltage_v: float = -3.0, duration_s: float = 8.0) -> None:
    """Close on the scenario's object and let it settle."""
    sim.advance(voltage_v, duration_s)


@pytest.mark.parametrize('ideal', [True, False])
def test_self_locking_holds_force_at_zero_voltage(description, ideal):
    sim = Simulator(description, load_scenario('centred'), ideal=ideal)
    sim.reset(0.034)
    grasp(sim)
    held = sim.truth.force_n[:, 2].copy()
    assert np.all(held > 20.0)
    for _ in range(30):
        sim.advance(0.0, 0.1)
        np.testing.assert_allclose(sim.truth.force_n[:, 2], held, atol=0.05)
    assert sim.truth.current_a == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize('ideal', [True, False])
def test_small_reverse_voltage_moves_only_as_the_motor_drives(description, ideal):
    """The compressed contact does not back-drive the screw: opening under +V from a held grasp
    is no faster than the same plant opening from rest in free space."""
    def opening_gain(scenario_name: str) -> float:
        sim = Simulator(description, load_scenario(scenario_name), ideal=ideal)
        sim.reset(0.034)
        grasp(sim)
        sim.advance(0.0, 1.0)
        start = sim.truth.opening_m
        sim.advance(1.0, 0.5)
        return sim.truth.opening_m - start

    loaded, free = opening_gain('centred'), opening_gain('none')
    assert free > 0.0
    assert loaded <= free * 1.001 + 1e-9


def test_below_friction_voltage_does_not_move(description):
    """With the default plant a voltage below F_c / (18.07 N/V) leaves the fingers still."""
    sim = Simulator(description, load_scenario('none'))
    sim.reset(MID_STROKE_M)
    small = 0.5 * PlantConfig().coulomb_friction_n / description.blocked_force_n_per_v
    sim.advance(small, 1.0)
    assert sim.truth.opening_m == MID_STROKE_M


@pytest.mark.parametrize('sign', [1.0, -1.0])
def test_end_stops_hold(description, sign):
    sim = Simulator(description, load_scenario('none'))
    sim.reset(MID_STROKE_M)
    sim.advance(sign * description.motor.max_voltage_v, 6.0)
    stop = description.stroke.max_opening_m if sign > 0 else description.stroke.min_opening_m
    assert sim.truth.opening_m == stop
    sim.advance(sign * description.motor.max_voltage_v, 1.0)
    assert sim.truth.opening_m == stop
    assert sim.truth.velocity_m_per_s == 0.0
    # Stalled: the current is the stall current e / R_a.
    assert sim.truth.current_a == pytest.approx(
        sign * description.motor.max_voltage_v / description.motor.armature_resistance_ohm,
        rel=0.01)


def test_default_plant_is_a_bit_slower_than_the_model(description):
    """Friction lowers the measured gain a little (report Fig. 1)."""
    sim = Simulator(description, load_scenario('none'))
    sim.reset(MID_STROKE_M)
    sim.advance(description.motor.max_voltage_v, 1.0)
    ratio = sim.truth.velocity_m_per_s / description.free_speed_m_per_s
    assert 0.85 < ratio < 0.98


def test_overvoltage_is_applied_and_counted(free_sim, description):
    over = 1.25 * description.motor.max_voltage_v
    free_sim.advance(over, 1.0)
    truth = free_sim.truth
    assert truth.voltage_v == over
    assert truth.overvoltage_count == 1
    assert truth.peak_voltage_v == over
    assert truth.velocity_m_per_s == pytest.approx(1.25 * description.free_speed_m_per_s, rel=1e-3)
    free_sim.advance(description.motor.max_voltage_v, 0.1)
    assert free_sim.truth.overvoltage_count == 1


@pytest.mark.parametrize('stiffness_n_per_m', [1e5, 1e6, 5e6])
def test_contact_stiffness_range_is_stable(description, stiffness_n_per_m):
    """Closing at full speed onto the object: a bounded impact of order v sqrt(k M), then a
    steady, locked grasp."""
    scenario = Scenario('stiff', object=ObjectSpec(contact_stiffness_n_per_m=stiffness_n_per_m),
                        initial_opening_m=0.034)
    sim = Simulator(description, scenario)
    forces = []
    for _ in range(800):
        sim.advance(-description.motor.max_voltage_v, 0.005)
        forces.append(sim.truth.force_n[0, 2])
    stall_n = description.blocked_force_n_per_v * description.motor.max_voltage_v
    impact_n = description.free_speed_m_per_s * math.sqrt(
        0.5 * stiffness_n_per_m * description.reflected_mass_kg)
    assert max(forces) < stall_n + 1.5 * impact_n
    assert np.all(np.isfinite(forces))
    assert forces[-1] == pytest.approx(forces[-50], rel=0.01)
    assert forces[-1] > 0.8 * stall_n


def test_step_size_does_not_change_free_motion(description):
    """The ZOH discretisation is exact for the linear part: coarse and fine steps agree."""
    result = []
    for step_s in (5e-4, 5e-5):
        sim = Simulator(description, load_scenario('none'), ideal=True, step_s=step_s)
        sim.reset(MID_STROKE_M)
        sim.advance(12.0, 0.3)
        result.append(sim.truth.opening_m)
    assert result[0] == pytest.approx(result[1], abs=1e-9)
