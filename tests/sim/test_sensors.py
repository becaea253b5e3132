"""Sensor models: eq. 5.47 round trip, strain codes through the driver's Calibration, eq. 4.45."""
from __future__ import annotations

import numpy as np
import pytest

from gripper_description.description import GripperDescription
from gripper_driver.calibration import Calibration
from gripper_estimation.beam import BeamSections, finger_holding_forces_n
from gripper_sim.scenario import load_scenario
from gripper_sim.sensors import SensorConfig
from gripper_sim.simulator import Simulator

SPEC_STRAIN_PER_20N_AT_25MM = 18e-6   # SPEC §7, "about 18 microstrain"


@pytest.fixture(scope='module')
def description() -> GripperDescription:
    return GripperDescription.default()


@pytest.fixture(scope='module')
def calibration(description) -> Calibration:
    return Calibration(description.potentiometer, description.bridge)


def held_grasp(description, scenario: str = 'centred', *, force_n: float = 20.0,
               sensor_config: SensorConfig | None = None, seed: int = 0) -> Simulator:
    """An ideal-plant grasp at about ``force_n``, closed gently (at the blocked-force voltage)."""
    sim = Simulator(description, load_scenario(scenario), ideal=True, seed=seed,
                    sensor_config=sensor_config)
    sim.reset(0.031)
    sim.advance(-force_n / description.blocked_force_n_per_v, 4.0)
    sim.advance(0.0, 0.5)
    return sim


@pytest.mark.parametrize('opening_m', [0.0038, 0.01, 0.0301, 0.05, 0.0743])
def test_potentiometer_counts_round_trip(description, opening_m):
    sim = Simulator(description, load_scenario('none'), sensor_config=SensorConfig.ideal())
    sim.reset(opening_m)
    counts = sim.sample().potentiometer_counts
    assert 0 <= counts <= description.potentiometer.counts_max
    half_count_m = 0.5 * description.potentiometer.metres_per_count
    assert description.potentiometer.opening_m(counts) == pytest.approx(
        sim.truth.opening_m, abs=half_count_m + 1e-12)


def test_potentiometer_clips_at_full_scale(description):
    sim = Simulator(description, load_scenario('none'), sensor_config=SensorConfig.ideal())
    sim.reset(description.stroke.max_opening_m)
    assert sim.sample().potentiometer_counts == description.potentiometer.counts_max


def test_potentiometer_noise_is_as_configured(description):
    sim = Simulator(description, load_scenario('none'), seed=3)
    sim.reset(0.04)
    counts = np.array([sim.sample().potentiometer_counts for _ in range(2000)])
    expected = description.potentiometer.counts(0.04)
    assert counts.mean() == pytest.approx(expected, abs=0.1)
    # 0.5 count RMS noise plus 1/12 count^2 of rounding.
    assert counts.std() == pytest.approx(np.sqrt(0.5 ** 2 + 1 / 12), rel=0.1)


def test_about_18_microstrain_for_20n_at_25mm(description):
    """SPEC §7: 20 N at d_y = 2.5 cm (the face centre) strains gauge 1 by about 18 ue."""
    sim = held_grasp(description)
    truth = sim.truth
    assert truth.location_m[0, 1] == pytest.approx(0.025)
    per_20n = truth.strain[0] * 20.0 / truth.force_n[0, 2]
    assert per_20n == pytest.approx(SPEC_STRAIN_PER_20N_AT_25MM, rel=0.02)
    assert 15.0 < truth.force_n[0, 2] < 30.0   # the gentle approach overshoots a little


@pytest.mark.parametrize('scenario', ['centred', 'tilted', 'edge_contact', 'off_centre',
                                      'one_finger'])
def test_eq_4_45_recovers_holding_force(description, scenario):
    """F_z = S (eps2 - eps1) / d12 for each finger, whatever the tangential force or location."""
    sim = held_grasp(description, scenario)
    truth = sim.truth
    recovered = finger_holding_forces_n(BeamSections.from_params(description.beam), truth.strain)
    np.testing.assert_allclose(recovered, truth.force_n[:, 2], atol=1e-9)
    assert truth.force_n[:, 2].max() > 10.0


def test_noisy_codes_calibrate_back_to_noiseless_strain(description, calibration):
    config = SensorConfig()
    sim = held_grasp(description, sensor_config=config)
    truth = sim.truth
    strains = []
    for _ in range(500):
        sim.advance(0.0, 0.002)
        strains.append(calibration.apply(sim.sample()).strain)
    strains = np.array(strains)
    np.testing.assert_allclose(sim.truth.strain, truth.strain)  # self-locked: unchanged
    # Mean within 4 sigma/sqrt(N) of the noise plus the 1 s drift and the A/D's half step.
    step = description.bridge.strain_from_voltage(description.bridge.adc_step_v)
    drift = 4.0 * config.strain_drift_per_sqrt_s * np.sqrt(1.5)
    tolerance = 4.0 * config.strain_noise / np.sqrt(len(strains)) + drift + 0.5 * step
    np.testing.assert_allclose(strains.mean(axis=0), truth.strain, atol=tolerance)
    np.testing.assert_allclose(strains.std(axis=0), config.strain_noise, rtol=0.15)


def test_ideal_sensors_quantise_only(description, calibration):
    sim = held_grasp(description, sensor_config=SensorConfig.ideal())
    strain = calibration.apply(sim.sample()).strain
    step = description.bridge.strain_from_voltage(description.bridge.adc_step_v)
    np.testing.assert_allclose(strain, sim.truth.strain, atol=0.5 * step + 1e-15)


def test_slow_release_after_force_removed(description, calibration):
    """The gauges keep reporting most of a removed force for a short time (report §4.3)."""
    config = SensorConfig(strain_noise=0.0, strain_drift_per_sqrt_s=0.0,
                          release_time_constant_s=0.15)
    sim = held_grasp(description, sensor_config=config)
    sim.sample()
    loaded = calibration.apply(sim.sample()).strain[0]
    sim.advance(12.0, 0.1)   # open: contact gone within the first few ms
    assert sim.truth.in_contact == (False, False)
    sim.sample()
    reported = calibration.apply(sim.sample()).strain[0]
    assert 0.3 * loaded < reported < 0.7 * loaded
    sim.advance(0.0, 1.5)
    assert abs(calibration.apply(sim.sample()).strain[0]) < 1e-3 * loaded


def test_gauge_errors_scale_readings(description, calibration):
    config = SensorConfig.ideal()
    sim = held_grasp(description, sensor_config=SensorConfig(
        strain_noise=0.0, strain_drift_per_sqrt_s=0.0, release_time_constant_s=0.0,
        potentiometer_noise_counts=0.0, misalignment_rad=0.05, transverse_sensitivity=0.02))
    assert config.misalignment_rad == 0.0
    reading = calibration.apply(sim.sample()).strain
    ratio = reading[:2] / sim.truth.strain[:2]
    assert np.all(ratio < 1.0) and np.all(ratio > 0.98)
