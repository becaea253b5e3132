"""A contact that is not one must not crush the object (closed loop, no ROS).

A 1 kHz soak held a 30 mm object at 116 N after "contact at 0.0444 m": the controller took a
force peak for a contact 14 mm from the object, and its force loop, finding no force, raised
the drive until the fingers met the object at speed. Two causes, two defences:

- the gauges' zero drifts (report §4.2); untracked, after minutes it lifts the measured force
  by 1-2 N, so noise crosses the 2 N contact threshold: the controller now tracks its force
  zeros while the fingers are free (ControllerConfig.force_zero);
- whatever the cause, fingers that close ``free_travel_m`` past the detected contact with
  little force go back to the approach (ControllerConfig.free_travel_m).
"""
from __future__ import annotations

import dataclasses

import pytest

from gripper_control.controller import GripperController
from gripper_control.modes import Mode
from gripper_sim.scenario import load_scenario
from gripper_sim.sensors import SensorConfig
from gripper_sim.simulator import Simulator
from support.closed_loop import ClosedLoop

TARGET_N = 12.0     # MEDIUM


def _loop(description, sensor_config: SensorConfig | None = None, seed: int = 1,
          rate_hz: float = 1000.0) -> ClosedLoop:
    scenario = dataclasses.replace(load_scenario('centred'), initial_opening_m=0.045)
    sim = Simulator(description, scenario, seed=seed, sensor_config=sensor_config)
    return ClosedLoop(sim, GripperController(description), sample_rate_hz=rate_hz, record=False)


def _grasp(loop: ClosedLoop, duration_s: float, peak_at_m: float | None = None,
           peak_n: float = 6.0, peak_s: float = 0.002) -> float:
    """MEDIUM grasp with the width known; with ``peak_at_m``, both fingers read ``peak_n``
    for ``peak_s`` once the fingers pass that opening (the contact filter's 4 ms lets a
    2 ms peak of 6 N cross the 2 N threshold). Returns the largest true finger force."""
    assert loop.controller.set_force(level='MEDIUM', expected_width_m=0.03).success
    largest_n, peak_from_s = 0.0, None
    for _ in range(int(duration_s / loop.period_s)):
        measurement = loop.measure()
        if peak_at_m is not None and peak_from_s is None and measurement.opening_m <= peak_at_m:
            peak_from_s = loop.sim.time_s
        if peak_from_s is not None and loop.sim.time_s - peak_from_s < peak_s:
            measurement = dataclasses.replace(measurement, finger_forces_n=(peak_n, peak_n))
        loop.step(measurement)
        largest_n = max(largest_n, float(loop.sim.truth.force_n[:, 2].max()))
    assert peak_at_m is None or peak_from_s is not None
    return largest_n


@pytest.mark.parametrize('peak_at_m', [0.0444, 0.036, 0.033])
def test_one_force_peak_far_from_the_object_does_not_crush_it(description, peak_at_m):
    """Without the two defences: 115 N (peak at 44.4 mm), 73 N (36 mm), 51 N (33 mm)."""
    loop = _loop(description)
    largest_n = _grasp(loop, 15.0, peak_at_m)
    assert largest_n <= 1.1 * TARGET_N, f'{largest_n:.1f} N on the object'
    assert loop.last.state.mode == Mode.HOLDING, loop.last.state.detail
    assert loop.sim.truth.holding_force_n == pytest.approx(TARGET_N, abs=0.5)


@pytest.mark.parametrize('seed', [0, 1])
def test_gauge_drift_does_not_bias_the_held_force(description, seed):
    """Two minutes idle with 3x the default gauge drift (as much drift as 18 min at the
    default): the zeros wander by up to 1.8 N; the held true force stays within 0.3 N
    (without force_zero: 11.39 N and 13.04 N)."""
    loop = _loop(description, SensorConfig(strain_drift_per_sqrt_s=0.03e-6), seed=seed,
                 rate_hz=500.0)
    loop.run(120.0)
    largest_n = _grasp(loop, 12.0)
    assert loop.last.state.mode == Mode.HOLDING, loop.last.state.detail
    assert loop.sim.truth.holding_force_n == pytest.approx(TARGET_N, abs=0.3)
    assert largest_n <= 1.1 * TARGET_N
