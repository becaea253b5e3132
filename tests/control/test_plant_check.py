"""The drift check on ordinary moves (gripper_control.plant_check): its prediction includes the
speed's transient, and a stretch too short to average the speed estimate's noise does not
count. On the closed loop, short moves of a gripper that matches its model raise no alarm.
(test_identification.py checks the alarm on a drifted unit.)"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gripper_control.controller import GripperController
from gripper_control.plant_check import PlantCheck
from gripper_control.time_optimal import PlantModel
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from support.closed_loop import ClosedLoop

PERIOD_S = 0.002


def feed(check: PlantCheck, model: PlantModel, duration_s: float, speed_scale: float = 1.0,
         noise=None, start_s: float = 0.0) -> None:
    """One stretch at +U from rest: the model's own speed (eq. 2.16 under a constant voltage)
    times ``speed_scale``, plus ``noise(n)``; then a step at 0 V closes it."""
    times = start_s + np.arange(0.0, duration_s, PERIOD_S)
    steady = model.free_speed_m_per_s()
    speeds = speed_scale * steady * (1.0 - np.exp(-model.c2_per_s * (times - start_s)))
    if noise is not None:
        speeds = speeds + noise(times.size)
    for time_s, speed in zip(times, speeds, strict=True):
        check.update(float(time_s), model.max_voltage_v, float(speed), True)
    check.update(float(times[-1]) + PERIOD_S, 0.0, 0.0, True)


def test_a_short_stretch_on_the_model_reads_its_own_speed(description):
    model = PlantModel.from_description(description)
    check = PlantCheck(model)
    # 0.55 s: the speed is 0.25 s past settle_s, still 0.2-4 % short of c1 U / c2
    feed(check, model, 0.55)
    verdict = check.verdict()
    assert verdict.stretches == 1 and verdict.speed_ratio == pytest.approx(1.0, abs=1e-3), \
        verdict.text


def test_a_stretch_with_too_little_compared_does_not_count(description):
    model = PlantModel.from_description(description)
    check = PlantCheck(model)
    feed(check, model, 0.4, speed_scale=0.5)      # 0.1 s compared, of a half-speed plant
    assert check.verdict().stretches == 0 and not check.verdict().drifted
    feed(check, model, 1.0, speed_scale=0.5, start_s=1.0)
    assert check.verdict().drifted


def test_samples_weigh_alike_across_stretches(description):
    model = PlantModel.from_description(description)
    check = PlantCheck(model)
    feed(check, model, 0.6, speed_scale=0.7)                  # 150 samples compared
    feed(check, model, 3.3, speed_scale=1.0, start_s=1.0)     # 1500
    expected = (150 * 0.7 + 1500 * 1.0) / 1650
    assert check.verdict().speed_ratio == pytest.approx(expected, abs=2e-3)


def test_a_noisy_speed_estimate_averages_out_on_a_counted_stretch(description):
    model = PlantModel.from_description(description)
    check = PlantCheck(model)
    rng = np.random.default_rng(4)
    steady = model.free_speed_m_per_s()
    feed(check, model, 0.5 + 0.3, noise=lambda n: rng.normal(0.0, 0.2 * steady, n))
    ratio = check.verdict().speed_ratio
    # 0.2 s compared at 500 Hz: 100 samples of 20 % noise, a standard deviation of 2 %
    assert math.isfinite(ratio) and abs(ratio - 1.0) < 0.08


@pytest.mark.parametrize('distance_m', [0.0022, 0.0026, 0.004, 0.01])
def test_short_moves_of_a_matching_gripper_raise_no_alarm(description, distance_m):
    """The simulator on the description (10 N Coulomb, 2000 N s/m viscous friction: about
    6 % below c1 U / c2 at steady speed); one closing move each from 12 seeds."""
    alarms, ratios = [], []
    for seed in range(12):
        sim = Simulator(description, dataclasses.replace(
            load_scenario('none'), initial_opening_m=0.036 + distance_m), seed=seed)
        controller = GripperController(description)
        loop = ClosedLoop(sim, controller, record=False, description=description)
        loop.run(0.5)
        assert controller.set_opening(0.036).success
        loop.run(2.0 + 150.0 * distance_m)
        verdict = controller.plant_check.verdict()
        alarms += [verdict.text] if verdict.drifted else []
        ratios += [verdict.speed_ratio] if verdict.stretches else []
    assert not alarms, alarms
    # where a stretch counted, it reads the friction's few per cent and no more
    assert all(0.9 < ratio < 0.97 for ratio in ratios), ratios
    if distance_m >= 0.004:
        assert len(ratios) == 12, 'a 4 mm move has a stretch long enough to count'
