"""The inverse on a calibrated gauge model (gripper_estimation.calibrated_inverse)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gripper_estimation.beam import BeamSections
from gripper_estimation.calibrated_inverse import CalibratedSolver
from gripper_estimation.gauge_calibration import GaugeSensitivity, fit_sensitivity
from gripper_estimation.inverse import ContactSolver, FaceExtent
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
TILTED = ((1.5, -2.0, 15.0), ((1e-3, 0.021), (-1e-3, 0.029)))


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


def test_tilted_load_at_unequal_heights_from_the_nominal_root(description):
    """Eqs 4.34-4.44 under SPEC's ruling have two exact roots here; started from F_t = 0
    Gauss-Newton may find the far one, from the nominal solver's choice it finds the load."""
    force1, locations = TILTED
    sensitivity = GaugeSensitivity.nominal(description.beam)
    strains = sensitivity.strains(_own(force1), np.array(locations))
    nominal = ContactSolver(BeamSections.from_params(description.beam), SIGMA).solve(
        strains.tolist())
    solution = CalibratedSolver(sensitivity, SIGMA).solve(strains, start=nominal.theta)
    assert solution.significant
    np.testing.assert_allclose(solution.theta, [*force1, *locations[0], *locations[1]],
                               rtol=0, atol=1e-6)


def test_a_window_warm_started_at_the_far_root_goes_back_to_the_load(description):
    """Started from F_t = 0 this tilted load converges to the other exact root (|F_t| 16 N,
    contacts off the face); a warm start keeps it, unless a rival start (the nominal root of
    the current window, here the load itself slightly off) is fitted too: both explain the
    strains exactly, and the one on the face with the smaller |F_t| is kept."""
    force1, locations = TILTED
    truth = np.array([*force1, *np.array(locations).reshape(-1)])
    sensitivity = GaugeSensitivity.nominal(description.beam)
    strains = sensitivity.strains(_own(force1), np.array(locations))
    solver = CalibratedSolver(sensitivity, SIGMA, face=FaceExtent.from_params(description.beam))
    far = solver.solve(strains, 1.0 / 250)
    assert np.hypot(*far.theta[:2]) > 10.0, 'the far root, as from F_t = 0'
    assert solver.solve(strains, 1.0 / 250, previous=far).theta[1] == pytest.approx(
        far.theta[1], abs=1e-6), 'a warm start alone keeps the root it had'
    rival = truth + [0.3, 0.3, 0.0, 0.0, 1e-3, 0.0, -1e-3]
    back = solver.solve(strains, 1.0 / 250, previous=far, alternative=rival)
    np.testing.assert_allclose(back.theta, truth, rtol=0, atol=1e-6)


def test_significance_is_a_test_on_the_data(description):
    """On the estimator's 250-sample window: no tangential load gives a likelihood ratio
    against F_t = 0 of noise size (not significant); 0.5 N of F_x at 10 N is far beyond it.
    (At a centred grasp F_x reaches the gauges mostly through eps_4 - eps_8, one sample
    does not show it.)"""
    sensitivity = GaugeSensitivity.nominal(description.beam)
    rng = np.random.default_rng(3)
    solver = CalibratedSolver(sensitivity, SIGMA)
    window = 250
    points = np.array(((0.0, 0.025), (0.0, 0.025)))
    quiet = [solver.solve(sensitivity.strains(_own((0.0, 0.0, 10.0)), points)
                          + rng.normal(0.0, SIGMA / np.sqrt(window), 8), 1.0 / window)
             for _ in range(20)]
    assert not any(s.significant for s in quiet)
    assert max(s.significance for s in quiet) < 4.0
    tilted = solver.solve(sensitivity.strains(_own((0.5, 0.0, 10.0)), points), 1.0 / window)
    assert tilted.significant and tilted.significance > 10.0


def test_the_model_error_is_a_floor_that_grows_with_the_load(description):
    """A window's noise falls with its length; the model error the bench measured does not,
    and its proportional part is smaller under a light load than under a heavy one."""
    sensitivity = GaugeSensitivity.nominal(description.beam)
    floored = dataclasses.replace(sensitivity, model_error_strain=np.full(8, 0.05e-6),
                                  model_error_per_n=np.full(8, 0.01e-6))
    np.testing.assert_allclose(CalibratedSolver(sensitivity, SIGMA).variances(1e-6, 20.0),
                               SIGMA ** 2 * 1e-6)
    for load_n in (2.0, 20.0):
        np.testing.assert_allclose(
            CalibratedSolver(floored, SIGMA).variances(1e-6, load_n),
            0.05e-6 ** 2 + (0.01e-6 * load_n) ** 2 + SIGMA ** 2 * 1e-6)


def test_a_fit_off_the_face_must_be_much_better_to_displace_one_on_it(description):
    """A contact cannot be off its face: a fit that puts one there (5 mm past the top edge)
    wins over one on the face only if its chi2 is lower by more than OFF_FACE_CHI2; between
    two fits on the face a chi2 lower by ROOT_TIE_CHI2 decides."""
    from gripper_estimation.calibrated_inverse import OFF_FACE_CHI2, ROOT_TIE_CHI2
    solver = CalibratedSolver(GaugeSensitivity.nominal(description.beam), SIGMA,
                              face=FaceExtent.from_params(description.beam))
    on = np.array([0.3, 0.5, 10.0, 0.0, 0.030, 0.0, 0.020])
    off = np.array([0.3, 16.0, 10.0, 0.0, 0.045, 0.0, 0.005])
    other_on = np.array([0.3, 0.6, 10.0, 0.0, 0.031, 0.0, 0.019])
    cov = np.eye(7)

    def fit(theta, chi2):
        return theta, cov, chi2

    assert not solver._preferred(fit(off, 10.0 - 0.5 * OFF_FACE_CHI2), fit(on, 10.0))
    assert solver._preferred(fit(off, 10.0 - 1.5 * OFF_FACE_CHI2), fit(on, 10.0))
    assert solver._preferred(fit(on, 10.0 + 0.5 * OFF_FACE_CHI2), fit(off, 10.0))
    assert not solver._preferred(fit(on, 10.0 + 1.5 * OFF_FACE_CHI2), fit(off, 10.0))
    assert solver._preferred(fit(other_on, 10.0 - 2.0 * ROOT_TIE_CHI2), fit(on, 10.0))
    assert not solver._preferred(fit(other_on, 10.0 + 2.0 * ROOT_TIE_CHI2), fit(on, 10.0))
