"""Closed-loop tests on the simulator (gripper_sim) through closed_loop.ClosedLoop."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gripper_control.controller import GripperController
from gripper_control.modes import Mode
from gripper_control.time_optimal import PlantModel, minimum_time_s
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from support.closed_loop import ClosedLoop

TOLERANCE_M = 0.5e-3
OVERSHOOT_M = 0.1e-3


def make_loop(description, scenario='none', *, ideal=False, c1_scale=1.0, c2_scale=1.0,
              initial_opening_m=None, stiffness=None, seed=0) -> ClosedLoop:
    sc = load_scenario(scenario)
    if stiffness is not None:
        sc = dataclasses.replace(sc, object=dataclasses.replace(
            sc.object, contact_stiffness_n_per_m=stiffness))
    if initial_opening_m is not None:
        sc = dataclasses.replace(sc, initial_opening_m=initial_opening_m)
    sim = Simulator(description, sc, ideal=ideal, seed=seed)
    model = PlantModel.from_description(description, c1_scale=c1_scale, c2_scale=c2_scale)
    loop = ClosedLoop(sim, GripperController(description, model=model))
    for _ in range(5):
        loop.step()
    return loop


def move(loop: ClosedLoop, target_m: float, duration_s: float) -> dict:
    start = loop.sim.truth.opening_m
    loop.trace = type(loop.trace)()
    assert loop.controller.set_opening(target_m).success
    loop.run(duration_s, until=lambda r: r.state.at_target, settle_s=0.1)
    x = np.asarray(loop.trace.opening_m)
    sign = np.sign(target_m - start)
    return {'overshoot': max(0.0, float(np.max(sign * (x - target_m)))),
            'error': abs(loop.sim.truth.opening_m - target_m),
            'state': loop.last.state}


@pytest.mark.parametrize('ideal', [True, False], ids=['ideal', 'default'])
@pytest.mark.parametrize('c1_scale, c2_scale', [(1.0, 1.0), (1.3, 1.3), (0.7, 0.7), (1.3, 0.7),
                                                (0.7, 1.3)])
def test_move_reaches_target_without_overshoot(description, ideal, c1_scale, c2_scale):
    loop = make_loop(description, ideal=ideal, c1_scale=c1_scale, c2_scale=c2_scale)
    start = loop.sim.truth.opening_m
    target = start - 0.01
    r = move(loop, target, 1.5 * minimum_time_s(0.01, description) + 1.0)
    assert r['state'].at_target, r['state'].detail
    assert r['error'] <= TOLERANCE_M
    assert r['overshoot'] <= OVERSHOOT_M


def test_opening_move_and_a_short_move(description):
    loop = make_loop(description, initial_opening_m=0.02)
    r = move(loop, 0.03, 3.0)
    assert r['error'] <= TOLERANCE_M and r['overshoot'] <= OVERSHOOT_M
    r = move(loop, 0.0295, 1.0)
    assert r['error'] <= TOLERANCE_M and r['overshoot'] <= OVERSHOOT_M


def test_new_target_mid_move(description):
    loop = make_loop(description)
    start = loop.sim.truth.opening_m
    assert loop.controller.set_opening(start - 0.02).success
    loop.run(0.8)                                   # moving at full speed
    second = start - 0.004                          # behind the fingers now: reverse
    r = move(loop, second, 3.0)
    assert r['state'].at_target
    assert abs(loop.sim.truth.opening_m - second) <= TOLERANCE_M
    x = np.asarray(loop.trace.opening_m)
    assert np.max(x - second) <= OVERSHOOT_M


def test_obstacle_stops_a_move(description):
    loop = make_loop(description, 'centred', initial_opening_m=0.034)
    assert loop.controller.set_opening(0.02).success
    result = loop.run_until_mode((Mode.STOPPED_ON_CONTACT,), 2.0)
    assert result.state.mode == Mode.STOPPED_ON_CONTACT, result.state.detail
    assert result.voltage_v == 0.0
    assert loop.sim.truth.opening_m == pytest.approx(0.03, abs=2e-4)
    assert all(loop.sim.truth.in_contact)


def test_goal_closing_on_an_object_stalls_and_holds(description):
    loop = make_loop(description, 'centred', initial_opening_m=0.0305, stiffness=1e5)
    assert loop.controller.command_gripper(0.02, 10.0).success
    loop.run(12.0, until=lambda r: loop.controller.goal_status().done)
    status = loop.controller.goal_status()
    assert status.done and status.stalled and not status.reached_goal


def band_crossings(force: np.ndarray, target: float, band: float) -> int:
    """Times the force leaves the band after first entering it (0 = entered and stayed)."""
    inside = np.abs(force - target) <= band
    if not inside.any():
        return -1
    first = int(np.argmax(inside))
    return int(np.count_nonzero(np.diff(inside[first:].astype(int)) != 0))


@pytest.mark.parametrize('scenario,target_n', [
    ('centred', 5.0), ('centred', 12.0), ('centred', 25.0),
    ('off_centre', 5.0), ('off_centre', 12.0), ('off_centre', 25.0)])
def test_grasp_settles_in_band_without_oscillation(description, scenario, target_n):
    loop = make_loop(description, scenario, initial_opening_m=0.042)
    assert loop.controller.set_force(target_n, expected_width_m=0.03).success
    loop.run(15.0, until=lambda r: r.state.mode == Mode.HOLDING, settle_s=0.3)
    assert loop.last.state.mode == Mode.HOLDING, loop.last.state.detail
    truth = loop.sim.truth
    error = abs(truth.holding_force_n - target_n)
    assert error <= max(0.03 * target_n, 0.3), (truth.holding_force_n, target_n)
    forces = np.asarray(loop.trace.force_n).mean(axis=1)
    assert forces.max() <= 1.1 * target_n
    assert band_crossings(forces, target_n, max(0.03 * target_n, 0.3)) <= 1


def test_goal_without_obstacle_reaches_goal(description):
    """A closing goal travels to approach_gap_m short of its opening, then at most at the
    search speed: done within T* of the travel plus the gap at that speed."""
    loop = make_loop(description, 'none', initial_opening_m=0.045)
    cfg = loop.controller.config
    start_s = loop.sim.time_s
    assert loop.controller.command_gripper(0.035, 10.0).success
    loop.run(20.0, until=lambda r: loop.controller.goal_status().done)
    status = loop.controller.goal_status()
    assert status.done and status.reached_goal and not status.stalled, status.detail
    model = PlantModel.from_description(description)
    budget_s = (minimum_time_s(0.01 - cfg.approach_gap_m, model)
                + cfg.approach_gap_m / cfg.search_speed_m_per_s + 1.5)
    assert loop.sim.time_s - start_s <= budget_s
    assert loop.sim.truth.opening_m == pytest.approx(0.035, abs=TOLERANCE_M)


@pytest.mark.parametrize('goal_m,max_force_n', [(0.028, 10.0), (0.029, 25.0)])
def test_force_limited_goal_meets_a_stiff_object_gently(description, goal_m, max_force_n):
    """A MoveIt-style close (the goal inside the 3 cm object, within approach_gap_m of its
    face) on a 1e6 N/m object from wide open: at travelling speed the impact was 213 N."""
    loop = make_loop(description, 'centred', initial_opening_m=0.06, stiffness=1e6)
    assert loop.controller.command_gripper(goal_m, max_force_n).success
    loop.run(40.0, until=lambda r: loop.controller.goal_status().done, settle_s=0.5)
    status = loop.controller.goal_status()
    assert status.done and status.stalled and not status.reached_goal, status.detail
    assert loop.last.state.mode == Mode.HOLDING, loop.last.state.detail
    peak_n = float(np.asarray(loop.trace.force_n).mean(axis=1).max())
    assert peak_n <= 1.2 * max_force_n
    assert loop.sim.truth.holding_force_n == pytest.approx(
        max_force_n, abs=max(0.03 * max_force_n, 0.3))


@pytest.mark.parametrize('delay_s', [0.02, 0.05, 0.1])
def test_moves_and_a_grasp_converge_through_a_slow_loop(description, delay_s):
    """20-100 ms from a sample to the voltage it causes (DDS, the serial link, a loaded CPU;
    the positioner is tuned for 6 ms): a short move settles at its target instead of
    chattering at +/-24 V around it, a 12 N grasp holds inside its band after at most the
    allowed re-grasps, and once the delay is gone clean moves give the delay schedule back
    (time_optimal and force_control docstrings, loop delay)."""
    loop = make_loop(description, 'centred', initial_opening_m=0.034)
    loop.delay_samples = round(delay_s / loop.period_s)
    positioner = loop.controller.supervisor.positioner
    doublings = []
    for target_m in (0.036, 0.040, 0.036):
        result = move(loop, target_m, 10.0)
        assert result['state'].at_target, result['state'].detail
        assert result['error'] < TOLERANCE_M
        doublings.append(positioner.delay_doublings)
    assert max(doublings) > 0, 'no overshoot seen: the test proves nothing'
    target_n = 12.0
    loop.trace = type(loop.trace)()
    assert loop.controller.set_force(target_n, expected_width_m=0.03).success
    loop.run(30.0, until=lambda r: r.state.mode == Mode.HOLDING, settle_s=0.5)
    assert loop.last.state.mode == Mode.HOLDING, loop.last.state.detail
    regulator = loop.controller.supervisor.regulator
    assert regulator.regrasps <= regulator.config.max_regrasps
    # Inside the band as the controller reads it (eq. 4.45 on the noisy gauges); the true
    # force may differ from that reading by its error, 0.1 N.
    band_n = regulator.hold_band()
    assert loop.last.state.holding_force_n == pytest.approx(target_n, abs=band_n)
    assert loop.sim.truth.holding_force_n == pytest.approx(target_n, abs=band_n + 0.1)
    assert np.asarray(loop.trace.force_n).mean(axis=1).max() <= 1.2 * target_n
    assert loop.controller.stop().success
    loop.delay_samples = 0
    for target_m in (0.040, 0.036, 0.040, 0.036):
        assert move(loop, target_m, 10.0)['state'].at_target
    assert positioner.delay_doublings == 0


@pytest.mark.parametrize('stiffness', [1e5, 5e6])
def test_grasp_without_expected_width_closes_at_the_derived_search_speed(description,
                                                                        stiffness):
    """No width given: the fingers close at the search speed derived for the target force
    (modes.ControllerConfig.search_speed_for_m_per_s) and the impact stays within the
    force goal (10 % over) on the softest and the stiffest object it is derived for."""
    loop = make_loop(description, 'centred', initial_opening_m=0.0306, stiffness=stiffness)
    target_n = 25.0
    speed = loop.controller.config.search_speed_for_m_per_s(
        target_n, loop.controller.model.reflected_mass_kg)
    loop.trace = type(loop.trace)()
    assert loop.controller.set_force(target_n).success
    loop.run(0.6e-3 / speed + 8.0, until=lambda r: r.state.mode == Mode.HOLDING, settle_s=0.3)
    assert loop.last.state.mode == Mode.HOLDING, loop.last.state.detail
    a = loop.trace.arrays()
    force = a['force_n'].mean(axis=1)
    touched = int(np.flatnonzero(force > 0.05)[0])
    before = a['velocity_m_per_s'][max(touched - 100, 0):touched]     # the last 0.2 s free
    assert float(np.mean(-before)) == pytest.approx(speed, rel=0.25)
    assert float(force.max()) <= 1.1 * target_n
    assert abs(loop.sim.truth.holding_force_n - target_n) <= 0.75


def test_stale_samples_in_the_loop_fault_and_zero_the_voltage(description):
    loop = make_loop(description)
    assert loop.controller.set_opening(0.05).success
    loop.run(0.2)
    frozen = loop.measurement
    repeats = int(loop.controller.config.stale_timeout_s / loop.period_s) + 5
    for _ in range(repeats):
        result = loop.step(frozen)
    assert result.state.mode == Mode.FAULT and result.voltage_v == 0.0
