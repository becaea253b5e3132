"""The inverse on a calibrated gauge model (gripper_estimation.calibrated_inverse)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gripper_estimation.calibrated_inverse import CalibratedSolver
from gripper_estimation.gauge_calibration import GaugeSensitivity, fit_sensitivity
from gripper_sim.gauges import GaugeImperfections, GaugeUnit

SIGMA = 0.2e-6


def _own(force1) -> np.ndarray:
    fx, fy, fz = force1
    return np.array([[fx, fy, fz], [fx, -fy, fz]])


CASES = [  # finger 1's force (N), both contact points (d_x, d_y) (m)
    ((0.0, 0.0, 12.0), ((0.0, 0.025), (0.0, 0.025))),
    ((0.0, 0.0, 5.0), ((2e-3, 0.031), (-2e-3, 0.019))),
    ((1.5, 0.0, 15.0), ((1e-3, 0.025), (-1e-3, 0.025))),
]
# Not yet here: tilted loads with F_y at unequal heights, where eqs 4.34-4.44 under SPEC's
# ruling have two exact roots and Gauss-Newton from F_t = 0 may find the other one (F_y 16.5
# N for (1.5, -2, 15) N); the root choice of the nominal solver (on the face, smaller F_t) is
# still to be brought to this one (issue 14).


@pytest.mark.parametrize('force1, locations', CASES)
def test_nominal_sensitivity_gives_back_the_contact(description, force1, locations):
    sensitivity = GaugeSensitivity.nominal(description.beam)
    strains = sensitivity.strains(_own(force1), np.array(locations))
    solution = CalibratedSolver(sensitivity, SIGMA).solve(strains)
    expected = [*force1, *locations[0], *locations[1]]
    # a tangential load is significant and reported (ML); none gives the MAP at F_t = 0
    assert solution.significant == (np.hypot(*force1[:2]) > 0.0)
    np.testing.assert_allclose(solution.theta, expected, rtol=0, atol=1e-6)
    assert np.all(np.isfinite(solution.stddev)) and np.all(solution.stddev > 0.0)


def test_a_calibrated_unit_is_read_right_where_the_nominal_model_is_not(description):
    spread = dataclasses.replace(GaugeImperfections(), patch_radius_m=0.0)
    unit = GaugeUnit.draw(description.beam, spread, np.random.default_rng(11))
    rng = np.random.default_rng(12)
    fz = rng.uniform(3.0, 25.0, 60)
    tangential = rng.uniform(-1.5, 1.5, (60, 2))
    forces = np.stack([np.column_stack([tangential, fz]),
                       np.column_stack([tangential * (1, -1), fz])], axis=1)
    locations = np.stack([rng.uniform([-4e-3, 0.015], [4e-3, 0.035], (60, 2))
                          for _ in range(2)], axis=1)
    readings = np.array([unit.strains(f, loc) for f, loc in zip(forces, locations, strict=True)])
    fitted = fit_sensitivity(forces, locations, readings, 1e-9)
    force1, points = (1.0, -1.2, 14.0), np.array([[1e-3, 0.021], [-1e-3, 0.029]])
    strains = unit.strains(_own(force1), points)
    calibrated = CalibratedSolver(fitted, SIGMA).solve(strains).theta
    np.testing.assert_allclose(calibrated[:3], force1, atol=0.02)
    np.testing.assert_allclose(calibrated[3:], points.reshape(-1), atol=0.05e-3)
    nominal = CalibratedSolver(GaugeSensitivity.nominal(description.beam), SIGMA).solve(strains)
    assert np.max(np.abs(nominal.theta[3:] - points.reshape(-1))) > 0.5e-3, \
        'the uncalibrated model misplaces the contact on this unit'
