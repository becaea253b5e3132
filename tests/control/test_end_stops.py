"""The potentiometer's check against the end stops, and the sweep's frequency response.

gripper_control.end_stops on the simulator's plant (the outside world: its hard stops and its
unit's own potentiometer line, gripper_sim.units) and on hand-made samples for the cases the
simulator does not make (a driver that refuses, a stop never met). The sweep of
gripper_control.identification against the linear model of the unit's own constants.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gripper_control.end_stops import EndStopSearch, PotentiometerCheck, StopReading
from gripper_control.identification import ExcitationPlan, fit_plant, fundamental
from gripper_control.time_optimal import PlantModel
from gripper_driver.calibration import Calibration
from gripper_sim.plant import PlantConfig
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from gripper_sim.units import PlantUnit, UnitSpread

PERIOD_S = 0.002


def unit_sim(description, seed: int, opening_m: float, plant: PlantConfig | None = None):
    unit = PlantUnit.draw(description, seed)
    scenario = dataclasses.replace(load_scenario('none'), initial_opening_m=opening_m)
    sim = Simulator(unit.description, scenario, seed=seed,
                    plant_config=plant or unit.plant)
    return unit, sim


def search_on(sim, description, search: EndStopSearch, limit_s: float = 40.0):
    """Run the search open loop on the simulator through the nominal calibration; the
    voltages it asked for."""
    calibration = Calibration(description.potentiometer, description.bridge)
    voltage, voltages = 0.0, []
    while sim.time_s < limit_s:
        sample = calibration.apply(sim.sample())
        asked = search.voltage(sample.raw.stamp_s, sample.opening_m,
                               sample.raw.potentiometer_counts, voltage)
        if asked is None:
            return voltages
        voltage = asked
        voltages.append(voltage)
        sim.advance(voltage, PERIOD_S)
    raise AssertionError(f'the search did not end: {search.detail}')


@pytest.mark.parametrize('seed, start_m', [(0, 0.02), (5, 0.06)])
def test_both_stops_give_the_units_line(description, seed, start_m):
    unit, sim = unit_sim(description, seed, start_m)
    search = EndStopSearch(description.stroke, description.potentiometer, start_m)
    voltages = search_on(sim, description, search)
    check = search.check
    assert check.complete, check.summary()
    truth = unit.truth().potentiometer
    per_count, per_count_sd, offset_m, offset_sd = check.line()
    assert per_count == pytest.approx(truth.metres_per_count, rel=1e-3)
    assert offset_m == pytest.approx(truth.offset_m, abs=20e-6)
    assert 0.0 < per_count_sd < 1e-3 * per_count and 0.0 < offset_sd < 20e-6
    # the nearer stop first; the fingers end at the other, and never beyond +/-24 V
    first = -1.0 if start_m < 0.04 else 1.0
    assert np.sign(voltages[0]) == first
    far = description.stroke.max_opening_m if first < 0 else description.stroke.min_opening_m
    assert sim.truth.opening_m == pytest.approx(far)
    assert max(abs(v) for v in voltages) <= 24.0
    for stop in (check.closed, check.open):
        assert abs(check.nominal_error_m(stop)) > 0.1e-3, 'these units misread their stops'
    assert 'closed stop reads' in check.summary() and 'open stop reads' in check.summary()


def test_the_fingers_arrive_at_creeping_speed(description):
    """Full voltage stops short of the stop by the creep zone, whatever the line's error."""
    _, sim = unit_sim(description, 2, 0.02)
    search = EndStopSearch(description.stroke, description.potentiometer, 0.02)
    calibration = Calibration(description.potentiometer, description.bridge)
    voltage, arrival_speed = 0.0, None
    while True:
        sample = calibration.apply(sim.sample())
        asked = search.voltage(sample.raw.stamp_s, sample.opening_m,
                               sample.raw.potentiometer_counts, voltage)
        if asked is None:
            break
        speed = abs(sim.truth.velocity_m_per_s)
        voltage = asked
        sim.advance(voltage, PERIOD_S)
        if arrival_speed is None and sim.truth.opening_m <= description.stroke.min_opening_m:
            arrival_speed = speed
    model = PlantModel.from_description(description)
    assert arrival_speed is not None
    assert arrival_speed < 1.5 * model.free_speed_m_per_s(search.config.creep_voltage_v)


def feed(search: EndStopSearch, samples):
    """Hand-made samples (stamp, opening, counts, applied V); the voltages asked."""
    return [search.voltage(*sample) for sample in samples]


def test_a_driver_that_refuses_leaves_that_stop_unread(description):
    stroke, line = description.stroke, description.potentiometer
    search = EndStopSearch(stroke, line, stroke.min_opening_m + 1e-3)     # already in the zone
    counts = line.counts(stroke.min_opening_m + 1e-3)
    asked = feed(search, [(k * PERIOD_S, stroke.min_opening_m + 1e-3, round(counts), 0.0)
                          for k in range(60)])
    assert asked[0] == -search.config.creep_voltage_v
    assert not search.check.closed.read
    assert 'refuses' in search.check.closed.note
    assert search.direction == 1.0 and asked[-1] == 24.0, 'on to the open stop'


def test_a_stop_never_met_and_missing_counts_are_reported(description):
    stroke, line = description.stroke, description.potentiometer
    search = EndStopSearch(stroke, line, 0.02)
    creep_zone = stroke.min_opening_m + 1e-3
    # creeping, applied, closing a count every 5 samples: never stalls
    samples = [(k * PERIOD_S, creep_zone, 1000 - k // 5, -5.0) for k in range(4000)]
    feed(search, samples)
    assert 'no stall' in search.check.closed.note
    assert search.voltage(9.0, 0.02, None, 0.0) is None, 'no counts: both stops given up'
    check = search.check
    assert not check.complete and 'raw counts' in check.open.note
    assert all(math.isnan(v) for v in check.line())
    with pytest.raises(ValueError, match='not checked'):
        check.checked_line()


def test_the_line_through_two_stops_is_exact(description):
    stroke, line = description.stroke, description.potentiometer
    closed = StopReading(stroke.min_opening_m, 10.0, 0.05)
    opened = StopReading(stroke.max_opening_m, 1010.0, 0.05)
    checked = PotentiometerCheck(closed, opened, line).checked_line()
    assert checked.opening_m(10.0) == pytest.approx(stroke.min_opening_m, abs=1e-12)
    assert checked.opening_m(1010.0) == pytest.approx(stroke.max_opening_m, abs=1e-12)
    assert checked.counts_max == line.counts_max


# The sweep (report Fig. 1) ----------------------------------------------------------------

def test_fundamental_reads_a_sine_exactly():
    t = np.arange(0.0, 2.0, PERIOD_S)               # three periods of 1.5 Hz
    values = 3.0 * np.cos(2 * math.pi * 1.5 * t - 0.4) + 0.2 * t + 1.0
    response = fundamental(t, values, 1.5)
    assert abs(response) == pytest.approx(3.0, rel=1e-3)
    assert np.angle(response) == pytest.approx(-0.4, abs=1e-3)


def sweep_record(unit: PlantUnit, description, plant: PlantConfig):
    plan = ExcitationPlan()
    sim = Simulator(unit.description, dataclasses.replace(load_scenario('none'),
                                                          initial_opening_m=0.04),
                    seed=1, plant_config=plant)
    calibration = Calibration(unit.description.potentiometer, description.bridge)
    stamps, voltages, openings = [], [], []
    start_s = sim.time_s
    while (voltage := plan.voltage_at(sim.time_s - start_s)) is not None:
        sample = calibration.apply(sim.sample())
        stamps.append(sample.raw.stamp_s)
        voltages.append(voltage)
        openings.append(sample.opening_m)
        sim.advance(voltage, PERIOD_S)
    windows = [(f, a - (stamps[0] - start_s), b - (stamps[0] - start_s))
               for f, a, b in plan.sweep_windows()]
    return fit_plant(stamps, voltages, openings, PlantModel.from_description(description),
                     sweep_windows=windows)


def linear_gain(truth, frequency_hz: float) -> float:
    w = 2.0 * math.pi * frequency_hz
    return truth.c1_m_per_v_s2 / (w * math.hypot(w, truth.c2_per_s))


def test_an_ideal_unit_answers_as_its_linear_model(description):
    unit = PlantUnit.draw(description, 3, UnitSpread())
    fit = sweep_record(unit, description, PlantConfig.ideal())
    ideal_truth = dataclasses.replace(unit, plant=PlantConfig.ideal()).truth()
    assert [p.frequency_hz for p in fit.sweep] == [1.0, 2.0, 4.0, 8.0]
    for point in fit.sweep[:3]:     # at 8 Hz the swing is under a count
        assert point.gain_m_per_v == pytest.approx(linear_gain(ideal_truth, point.frequency_hz),
                                                   rel=0.05)
        assert point.model_gain_m_per_v == pytest.approx(point.gain_m_per_v, rel=0.05)


def test_backlash_spoils_the_response_above_3_hz(description):
    """Fig. 1: the model holds at low frequency; with the gear backlash the high-frequency
    response falls below the linear model, and the identified model (with its play) says so."""
    unit = PlantUnit.draw(description, 0)
    truth = unit.truth()
    fit = sweep_record(unit, description, dataclasses.replace(unit.plant, backlash_m=100e-6))
    by_frequency = {p.frequency_hz: p for p in fit.sweep}
    low, mid, high = by_frequency[1.0], by_frequency[4.0], by_frequency[8.0]
    assert low.gain_m_per_v == pytest.approx(linear_gain(truth, 1.0), rel=0.05)
    assert mid.gain_m_per_v < 0.9 * linear_gain(truth, 4.0)
    assert mid.model_gain_m_per_v == pytest.approx(mid.gain_m_per_v, rel=0.1)
    assert high.gain_m_per_v < 0.5 * linear_gain(truth, 8.0)
