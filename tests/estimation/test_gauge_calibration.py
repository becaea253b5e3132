"""Gauge calibration from known loads (gripper_estimation.gauge_calibration), against the
simulator's gauges (gripper_sim.gauges): two implementations written apart."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gripper_estimation.gauge_calibration import (
    CalibrationRefused,
    GaugeSensitivity,
    fit_sensitivity,
)
from gripper_sim.gauges import GaugeImperfections, GaugeUnit


def _loads(rng, n: int, tangential_n: float = 1.5):
    """Known loads as a bench gives them: F_z 2-25 N at points over each face, tangential
    loads both ways; finger 2 sees (F_x, -F_y, F_z) of finger 1."""
    fz = rng.uniform(2.0, 25.0, n)
    ft = rng.uniform(-tangential_n, tangential_n, (n, 2))
    force1 = np.column_stack([ft, fz])
    forces = np.stack([force1, force1 * (1.0, -1.0, 1.0)], axis=1)
    locations = np.stack([rng.uniform([-4e-3, 0.015], [4e-3, 0.035], (n, 2)) for _ in range(2)],
                         axis=1)
    return forces, locations


def test_nominal_sensitivity_is_the_simulators_exact_model(description):
    rng = np.random.default_rng(0)
    forces, locations = _loads(rng, 50)
    exact = GaugeUnit.exact(description.beam)
    expected = np.array([exact.strains(f, loc) for f, loc in zip(forces, locations, strict=True)])
    nominal = GaugeSensitivity.nominal(description.beam)
    np.testing.assert_allclose(nominal.strains(forces, locations), expected, rtol=0, atol=1e-15)


def test_fit_recovers_an_imperfect_unit(description, tmp_path):
    spread = dataclasses.replace(GaugeImperfections(), patch_radius_m=0.0)   # a point load
    unit = GaugeUnit.draw(description.beam, spread, np.random.default_rng(4))
    rng = np.random.default_rng(1)
    forces, locations = _loads(rng, 60)
    noise = 0.1e-6
    readings = np.array([unit.strains(f, loc) for f, loc in zip(forces, locations, strict=True)])
    readings += rng.normal(0.0, noise, readings.shape)
    fitted = fit_sensitivity(forces, locations, readings, noise)
    np.testing.assert_allclose(fitted.offsets, unit.zero_offset, atol=5 * noise)
    test_forces, test_locations = _loads(np.random.default_rng(2), 20)
    truth = np.array([unit.strains(f, loc)
                      for f, loc in zip(test_forces, test_locations, strict=True)])
    assert np.max(np.abs(fitted.strains(test_forces, test_locations) - truth)) < 3 * noise
    nominal = GaugeSensitivity.nominal(description.beam).strains(test_forces, test_locations)
    assert np.max(np.abs(nominal - truth)) > 10 * noise, 'the unit differs from the report'
    path = tmp_path / 'unit.npz'
    fitted.save(path)
    loaded = GaugeSensitivity.load(path)
    np.testing.assert_array_equal(loaded.coefficients, fitted.coefficients)
    assert loaded.samples == 60


def test_loads_without_tangential_force_are_refused(description):
    forces, locations = _loads(np.random.default_rng(3), 40, tangential_n=0.0)
    readings = GaugeSensitivity.nominal(description.beam).strains(forces, locations)
    with pytest.raises(CalibrationRefused, match='never excite F_y, F_x, F_x d_y'):
        fit_sensitivity(forces, locations, readings, 0.1e-6)


def test_a_broken_gauge_is_named(description):
    forces, locations = _loads(np.random.default_rng(5), 40)
    readings = GaugeSensitivity.nominal(description.beam).strains(forces, locations)
    readings[::3, 5] += 20e-6          # gauge 6 reads wrong on every third recording
    with pytest.raises(CalibrationRefused, match='gauge 6: residual'):
        fit_sensitivity(forces, locations, readings, 0.1e-6)


def test_a_file_that_is_not_a_calibration_is_refused(tmp_path):
    path = tmp_path / 'other.npz'
    np.savez(path, something=np.zeros(3))
    with pytest.raises(ValueError, match='not a gauge calibration file'):
        GaugeSensitivity.load(path)


def test_the_model_error_is_split_into_a_constant_and_a_per_newton_part(description, tmp_path):
    """A load the bilinear form lacks, growing with the load (as a contact patch's does), is
    found per newton, not as a floor that would swamp a light touch; noise is not counted."""
    forces, locations = _loads(np.random.default_rng(6), 400)
    rng = np.random.default_rng(7)
    noise, per_n = 0.1e-6, 0.02e-6
    readings = GaugeSensitivity.nominal(description.beam).strains(forces, locations)
    load_n = np.linalg.norm(forces[:, 0, :], axis=1)
    readings += rng.normal(0.0, noise, readings.shape)
    readings += rng.normal(0.0, 1.0, readings.shape) * per_n * load_n[:, None]
    fitted = fit_sensitivity(forces, locations, readings, noise, max_residual_factor=10.0)
    np.testing.assert_allclose(fitted.model_error_per_n, per_n, rtol=0.25)
    assert np.all(fitted.model_error_strain < noise)
    light, heavy = fitted.model_variance(2.0), fitted.model_variance(20.0)
    assert np.all(heavy > 5 * light)
    path = tmp_path / 'unit.npz'
    fitted.save(path)
    loaded = GaugeSensitivity.load(path)
    np.testing.assert_array_equal(loaded.model_error_per_n, fitted.model_error_per_n)
    np.testing.assert_array_equal(loaded.model_error_strain, fitted.model_error_strain)


def test_a_format_1_file_reads_its_residual_as_a_constant_model_error(description, tmp_path):
    nominal = GaugeSensitivity.nominal(description.beam)
    path = tmp_path / 'old.npz'
    residual = np.full(8, 0.3e-6)
    np.savez(path, format='gripper-gauge-sensitivity-1', coefficients=nominal.coefficients,
             stddev=nominal.stddev, residual_rms=residual, samples=60)
    loaded = GaugeSensitivity.load(path)
    np.testing.assert_array_equal(loaded.model_error_strain, residual)
    np.testing.assert_array_equal(loaded.model_error_per_n, np.zeros(8))
    np.savez(path, format='gripper-gauge-sensitivity-9', coefficients=nominal.coefficients)
    with pytest.raises(ValueError, match='format gripper-gauge-sensitivity-9, expected'):
        GaugeSensitivity.load(path)
