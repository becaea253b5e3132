"""The estimator on a calibration file (ContactEstimatorConfig.calibration_file): a drawn unit
of the truth model (gripper_sim.gauges), calibrated on a bench of known loads, is read right
where the report's nominal coefficients misplace the contact."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gripper_estimation.estimator import ContactEstimator, ContactEstimatorConfig
from gripper_estimation.gauge_calibration import fit_sensitivity
from gripper_estimation.grasp import GraspClass
from gripper_sim.gauges import GaugeImperfections, GaugeUnit

SIGMA = 0.2e-6
OPEN_M = 0.07


def _bench(unit, rng, loads=80):
    fz = rng.uniform(3.0, 25.0, loads)
    tangential = rng.uniform(-1.0, 1.0, (loads, 2))
    forces = np.stack([np.column_stack([tangential, fz]),
                       np.column_stack([tangential * (1, -1), fz])], axis=1)
    locations = np.stack([rng.uniform([-4e-3, 0.015], [4e-3, 0.035], (loads, 2))
                          for _ in range(2)], axis=1)
    readings = np.array([unit.strains(f, p) for f, p in zip(forces, locations, strict=True)])
    return fit_sensitivity(forces, locations, readings, 0.02e-6)


def _hold(estimator, unit, rng, force_n, points, samples=400):
    """The fingers open and free (the tare), then the load; returns the last result."""
    free = unit.strains(np.zeros((2, 3)), points)
    for k in range(300):
        estimator.update(0.002 * k, free + rng.normal(0.0, SIGMA, 8), OPEN_M)
    ok, reply = estimator.tare()
    assert ok, reply
    loaded = unit.strains(np.array([force_n, (force_n[0], -force_n[1], force_n[2])]), points)
    result = None
    for k in range(samples):
        result = estimator.update(0.6 + 0.002 * k, loaded + rng.normal(0.0, SIGMA, 8), 0.03)
    return result


@pytest.fixture(scope='module')
def unit_and_file(tmp_path_factory, description):
    spread = dataclasses.replace(GaugeImperfections(), patch_radius_m=0.0)
    unit = GaugeUnit.draw(description.beam, spread, np.random.default_rng(11))
    path = tmp_path_factory.mktemp('calibration') / 'unit.npz'
    _bench(unit, np.random.default_rng(12)).save(path)
    return unit, path


def test_calibrated_estimator_places_the_contact(unit_and_file, description):
    unit, path = unit_and_file
    points = np.array([[1.5e-3, 0.019], [-1.0e-3, 0.030]])
    face_points = points - (0.0, 0.025)
    errors = {}
    for label, calibration in (('nominal', None), ('calibrated', path)):
        estimator = ContactEstimator(ContactEstimatorConfig(strain_sigma=SIGMA,
                                                            calibration_file=calibration),
                                     description)
        result = _hold(estimator, unit, np.random.default_rng(5), (0.0, 0.0, 12.0), points)
        assert result.valid, result.invalid_reason
        errors[label] = max(np.max(np.abs(f.location_m - p))
                            for f, p in zip(result.fingers, face_points, strict=True))
        if label == 'calibrated':
            assert result.grasp == GraspClass.PROPER, result.grasp_detail
            assert result.holding_force_n == pytest.approx(12.0, abs=0.1)
    assert errors['calibrated'] < 0.3e-3, errors
    assert errors['nominal'] > 3 * errors['calibrated'], errors


def test_a_bad_calibration_file_is_named(tmp_path):
    path = tmp_path / 'unit.npz'
    path.write_bytes(b'not a calibration')
    with pytest.raises(ValueError, match='unit.npz'):
        ContactEstimator(ContactEstimatorConfig(calibration_file=path))
