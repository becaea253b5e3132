"""Plant identification (gripper_control.identification) on simulated units it is not told.

The units come from gripper_sim.units (their own motor constants, friction and backlash, the
outside world); the record is what the driver would give: the simulator's potentiometer
through the driver's calibration, at 500 Hz, under the plan's voltages.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gripper_control.end_stops import PotentiometerCheck, StopReading
from gripper_control.identification import ExcitationPlan, fit_plant, simulate_openings
from gripper_control.time_optimal import PlantModel
from gripper_driver.calibration import Calibration
from gripper_sim.plant import PlantConfig
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from gripper_sim.units import PlantUnit, UnitSpread, scaled
from support.closed_loop import assert_refused_unchanged, unit_loop

PERIOD_S = 0.002


def record(unit: PlantUnit, description, seed: int, plan: ExcitationPlan | None = None,
           ideal_sensors: bool = False, line=None):
    """Run the plan open loop on the unit from 4 cm: (stamps, voltages, openings). The
    openings are read through ``line``, by default the unit's own potentiometer line, as
    after the end stops' check (tests/control/test_end_stops.py)."""
    plan = plan or ExcitationPlan()
    scenario = dataclasses.replace(load_scenario('none'), initial_opening_m=0.04)
    sim = Simulator(unit.description, scenario, seed=seed, plant_config=unit.plant)
    calibration = Calibration(line or unit.description.potentiometer, description.bridge)
    for _ in range(25):
        sim.advance(0.0, PERIOD_S)
    start_s = sim.time_s
    stamps, voltages, openings = [], [], []
    while (voltage := plan.voltage_at(sim.time_s - start_s)) is not None:
        sample = calibration.apply(sim.sample())
        stamps.append(sample.raw.stamp_s)
        voltages.append(voltage)
        openings.append(sim.truth.opening_m if ideal_sensors else sample.opening_m)
        sim.advance(voltage, PERIOD_S)
    return stamps, voltages, openings


def test_the_model_it_fits_is_eq_2_16_at_constant_voltage(description):
    """No friction, no backlash: the model's step response is eqs 3.22-3.23."""
    model = PlantModel.from_description(description)
    times = np.arange(0.0, 1.0, PERIOD_S)
    openings = simulate_openings(times, np.full(times.size, 12.0), model.c1_m_per_v_s2,
                                 model.c2_per_s, 0.0, 0.0, 0.04, 0.0)
    c1, c2, t = model.c1_m_per_v_s2, model.c2_per_s, times[-1]
    expected = 0.04 + c1 * 12.0 / c2 * (t - (1.0 - math.exp(-c2 * t)) / c2)
    assert openings[-1] == pytest.approx(expected, rel=1e-9)


def test_an_exact_record_gives_the_units_constants(description):
    unit = PlantUnit.draw(description, 11)
    truth = unit.truth()
    fit = fit_plant(*record(unit, description, 11, ideal_sensors=True),
                    PlantModel.from_description(description), resolution_m=1e-6)
    assert fit.c1_m_per_v_s2.value == pytest.approx(truth.c1_m_per_v_s2, rel=0.01)
    assert fit.c2_per_s.value == pytest.approx(truth.c2_per_s, rel=0.01)
    assert fit.friction_voltage_v.value == pytest.approx(truth.friction_voltage_v, rel=0.05)
    assert fit.backlash_m.value == pytest.approx(truth.backlash_m, abs=3e-6)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_units_that_differ_are_identified_from_the_potentiometer(description, seed):
    """Issue 19's goals on three units: c1 and c2 within 3 %, the friction within 10 %."""
    unit = PlantUnit.draw(description, seed)
    truth = unit.truth()
    nominal = PlantModel.from_description(description)
    fit = fit_plant(*record(unit, description, seed), nominal)
    assert fit.c1_m_per_v_s2.value == pytest.approx(truth.c1_m_per_v_s2, rel=0.03)
    assert fit.c2_per_s.value == pytest.approx(truth.c2_per_s, rel=0.03)
    assert fit.friction_voltage_v.value == pytest.approx(truth.friction_voltage_v, rel=0.10)
    assert fit.backlash_m.value == pytest.approx(truth.backlash_m, abs=10e-6)
    model = fit.model(nominal)
    assert model.c1_m_per_v_s2 == fit.c1_m_per_v_s2.value
    assert model.blocked_force_n_per_v == nominal.blocked_force_n_per_v


def test_a_unit_far_from_nominal_is_found(description):
    spread = UnitSpread(c1_fraction=0.0, c2_fraction=0.0)
    unit = dataclasses.replace(PlantUnit.draw(description, 4, spread),
                               plant=PlantConfig(12.0, 2500.0, 6e-5))
    far = dataclasses.replace(unit, description=dataclasses.replace(
        unit.description, motor=dataclasses.replace(
            unit.description.motor,
            rotor_inertia_kg_m2=unit.description.motor.rotor_inertia_kg_m2 * 1.25)))
    fit = fit_plant(*record(far, description, 4), PlantModel.from_description(description))
    assert fit.c1_m_per_v_s2.value == pytest.approx(far.truth().c1_m_per_v_s2, rel=0.03)


@pytest.mark.parametrize('bad', ['short', 'nan', 'order', 'shape'])
def test_a_bad_record_is_refused(description, bad):
    times = list(np.arange(0.0, 1.0, PERIOD_S))
    voltages, openings = [1.0] * len(times), [0.04] * len(times)
    if bad == 'short':
        times, voltages, openings = times[:10], voltages[:10], openings[:10]
    elif bad == 'nan':
        openings[5] = math.nan
    elif bad == 'order':
        times[5] = times[3]
    else:
        voltages = voltages[:-1]
    with pytest.raises(ValueError):
        fit_plant(times, voltages, openings, PlantModel.from_description(description))


def test_the_plan_says_how_far_it_moves(description):
    plan = ExcitationPlan()
    closing, opening = plan.travel_m(PlantModel.from_description(description))
    assert closing == pytest.approx(0.0, abs=1e-9) and 0.004 < opening < 0.01
    assert plan.voltage_at(0.0) == plan.step_voltages_v[0]
    assert plan.voltage_at(plan.duration_s + 1e-9) is None
    assert max(abs(v) for v, _ in plan.segments()) <= 24.0
    # the sweep follows the steps: whole periods of +/-24 V at each frequency
    steps_s = plan.step_s * len(plan.step_voltages_v)
    assert plan.voltage_at(steps_s + 0.1) == 24.0 and plan.voltage_at(steps_s + 0.6) == -24.0
    windows = plan.sweep_windows()
    assert [f for f, _, _ in windows] == list(plan.sweep_frequencies_hz)
    assert windows[-1][2] == pytest.approx(plan.duration_s)
    assert windows[0][1] == pytest.approx(steps_s + plan.sweep_settle_s)
    assert plan.duration_s == pytest.approx(steps_s + sum(
        c / f for f, c in zip(plan.sweep_frequencies_hz, plan.sweep_cycles, strict=True)))


# On the controller ------------------------------------------------------------------------

def test_the_controller_identifies_and_then_uses_the_result(description):
    from gripper_control.modes import Mode
    unit, loop = unit_loop(description)
    controller = loop.controller
    reply = controller.identify()
    assert reply.success, reply.message
    assert loop.step().state.mode == Mode.IDENTIFYING
    voltages = []
    loop.run(40.0, until=lambda r: voltages.append(r.voltage_v) or
             r.state.mode != Mode.IDENTIFYING)
    state = loop.last.state
    assert state.mode == Mode.IDLE and 'identification: done' in state.detail
    assert max(abs(v) for v in voltages) <= 24.0 and min(voltages) < -20.0
    run = controller.identification
    assert run.done and run.aborted is None and run.samples > 3000
    fit = run.fit(controller.model)
    truth = unit.truth()
    # the fingers end at a stop (the farther one from where the excitation ended), both
    # stops read; the line is the unit's
    assert loop.sim.truth.opening_m in (pytest.approx(description.stroke.min_opening_m),
                                        pytest.approx(description.stroke.max_opening_m))
    check = fit.potentiometer
    assert check.complete, check.summary()
    per_count, _, offset_m, _ = check.line()
    assert per_count == pytest.approx(truth.potentiometer.metres_per_count, rel=1e-3)
    assert offset_m == pytest.approx(truth.potentiometer.offset_m, abs=20e-6)
    nominal_error = description.potentiometer.opening_m(check.closed.counts) \
        - description.stroke.min_opening_m
    assert abs(nominal_error) > 0.2e-3, 'unit 0 misreads its closed stop on the nominal line'
    # read through the stops' line, c1 is the true one; the nominal line would make it 2 % off
    assert fit.c1_m_per_v_s2.value == pytest.approx(truth.c1_m_per_v_s2, rel=0.01)
    assert fit.c2_per_s.value == pytest.approx(truth.c2_per_s, rel=0.01)
    model = fit.model(controller.model, description.potentiometer)
    assert model.c1_m_per_v_s2 == pytest.approx(
        fit.c1_m_per_v_s2.value * description.potentiometer.metres_per_count / per_count)
    assert controller.use_model(model).success
    assert controller.model is model and controller.supervisor.model is model
    assert controller.set_opening(0.05).success, 'it moves on the new model'


def test_a_fit_on_the_nominal_line_converts_to_the_stops_line(description):
    """IdentifiedPlant.through: fitting what the nominal line read, then rescaling by the
    slopes' ratio, is fitting what the stops' line reads (eq. 5.47 is affine in the counts)."""
    unit = PlantUnit.draw(description, 2)
    true_line, nominal_line = unit.truth().potentiometer, description.potentiometer
    nominal = PlantModel.from_description(description)
    windows = ExcitationPlan().sweep_windows()
    stamps, voltages, read_nominal = record(unit, description, 2, line=nominal_line)
    _, _, read_true = record(unit, description, 2)
    stroke = description.stroke
    stops = [StopReading(x, true_line.counts(x), 0.05) for x in (stroke.min_opening_m,
                                                                  stroke.max_opening_m)]
    check = PotentiometerCheck(*stops, nominal_line)
    converted = fit_plant(stamps[:-1], voltages[:-1], read_nominal[:-1], nominal,
                          nominal_line.metres_per_count, windows).through(check)
    direct = fit_plant(stamps[:-1], voltages[:-1], read_true[:-1], nominal,
                       true_line.metres_per_count, windows)
    assert converted.potentiometer is check
    for name in ('c1_m_per_v_s2', 'c2_per_s', 'friction_voltage_v', 'backlash_m'):
        assert getattr(converted, name).value == pytest.approx(
            getattr(direct, name).value, rel=2e-3), name
    assert converted.sweep[0].gain_m_per_v == pytest.approx(direct.sweep[0].gain_m_per_v,
                                                            rel=1e-6)
    scale = true_line.metres_per_count / nominal_line.metres_per_count
    assert abs(scale - 1.0) > 0.01, 'unit 2 has a line to convert to'
    unconverted = converted.through(None)
    assert unconverted.c1_m_per_v_s2 == converted.c1_m_per_v_s2


@pytest.mark.parametrize('case', ['holding', 'in_contact', 'stroke_low', 'stroke_high',
                                  'busy'])
def test_identify_is_refused_with_the_reason_and_changes_nothing(description, case):
    from gripper_control.modes import Mode, Refusal
    opening = {'stroke_low': 0.0045, 'stroke_high': 0.07}.get(case, 0.036)
    scenario = 'centred' if case in ('holding', 'in_contact') else 'none'
    unit, loop = unit_loop(description, 0, 0.0299 if case == 'in_contact' else opening,
                           scenario)
    controller = loop.controller
    expected = {'holding': Refusal.BUSY, 'in_contact': Refusal.IN_CONTACT,
                'stroke_low': Refusal.TOO_LITTLE_STROKE,
                'stroke_high': Refusal.TOO_LITTLE_STROKE, 'busy': Refusal.BUSY}[case]
    if case == 'holding':
        assert controller.set_force(5.0, expected_width_m=0.03).success
        loop.run_until_mode((Mode.HOLDING,), 40.0)
    elif case == 'busy':
        assert controller.set_opening(0.01).success
        loop.run(0.2)
    assert_refused_unchanged(loop, controller.identify, expected,
                             lambda: controller.identification)


def test_a_command_during_the_excitation_ends_it(description):
    from gripper_control.modes import Mode
    _, loop = unit_loop(description)
    controller = loop.controller
    assert controller.identify().success
    loop.run(1.0)
    assert controller.set_opening(0.03).success
    assert loop.step().state.mode == Mode.POSITIONING
    run = controller.identification
    assert run.done and 'move to 0.0300 m' in run.aborted


# The drift check on ordinary moves ----------------------------------------------------------

def moves_on(description, unit: PlantUnit, model: PlantModel):
    """Two long moves of the unit (open end -> 2 cm -> 6 cm) under a controller on ``model``;
    the controller's plant check after them."""
    from gripper_control.controller import GripperController
    from support.closed_loop import ClosedLoop
    sim = Simulator(unit.description, load_scenario('none'), seed=0, plant_config=unit.plant)
    loop = ClosedLoop(sim, GripperController(description, model=model), record=False)
    loop.run(0.2)
    for target in (0.02, 0.06):
        assert loop.controller.set_opening(target).success
        loop.run(12.0)
    return loop.controller.plant_check.verdict()


def test_the_drift_check_is_quiet_on_a_matching_model_and_warns_on_a_drifted_one(description):
    nominal = PlantModel.from_description(description)
    matching = PlantUnit.draw(description, 2, UnitSpread(c1_fraction=0.0, c2_fraction=0.0))
    verdict = moves_on(description, matching, nominal)
    assert verdict.stretches == 2 and not verdict.drifted, verdict.text
    assert 0.9 < verdict.speed_ratio <= 1.0, 'friction takes a few per cent, no more'
    drifted = dataclasses.replace(matching, description=scaled(description, 1.0, 1.25))
    verdict = moves_on(description, drifted, nominal)
    assert verdict.drifted and verdict.speed_ratio < 0.85, verdict.text
    assert 'gripper identify' in verdict.text
