import math

import numpy as np
import pytest
import scipy.optimize

from gripper_estimation.beam import decoupled_location_m, finger_holding_forces_n
from gripper_estimation.inverse import (
    contacts_to_parameters,
    full_inverse,
    model_strains,
    model_strains_and_jacobian,
)
from gripper_estimation.single_finger import decoupled_estimates, single_finger_estimate
from gripper_estimation.train import sample_contacts

CASES = [
    # (F_x, F_y, F_z) in finger 1's frame, finger 1 (d_x, d_y), finger 2 (d_x, d_y)
    ((0.0, 0.0, 10.0), (0.0, 0.025), (0.0, 0.025)),  # the degenerate point (F_x = 0, equal d_y)
    ((0.0, 0.0, 1.0), (0.004, 0.012), (-0.005, 0.038)),
    ((2.0, 0.0, 15.0), (0.001, 0.030), (-0.002, 0.020)),
    ((0.5, 2.0, 15.0), (0.0, 0.025), (0.003, 0.028)),
    ((-1.5, 1.0, 25.0), (-0.006, 0.011), (0.006, 0.039)),
    ((3.0, -2.5, 5.0), (0.002, 0.035), (0.001, 0.015)),
    ((0.5, 0.5, 2.0), (-0.003, 0.020), (0.0, 0.030)),
    # tilted: F_x and F_y both present
    ((1.0, 2.0, 10.0), (0.0, 0.025), (0.0, 0.025)),
    ((0.3, -1.0, 8.0), (0.002, 0.020), (-0.001, 0.030)),
    ((-0.8, 1.5, 12.0), (0.0, 0.033), (0.002, 0.018)),
    ((0.0, 2.0, 8.0), (0.001, 0.027), (-0.001, 0.022)),
]
# Where the Jacobian has rank 6 (F_x = 0 and d_y1 = d_y2): F_y is not observed at first order.
DEGENERATE = [case for case in CASES if case[0][0] == 0.0 and case[1][1] == case[2][1]]


@pytest.mark.parametrize('force, loc1, loc2', CASES)
def test_noiseless_round_trip(sections, face, force, loc1, loc2):
    theta = contacts_to_parameters(force, [loc1, loc2])
    estimate = full_inverse(sections, model_strains(sections, theta), 1e-7, face)
    np.testing.assert_allclose(estimate.force_n, force, atol=1e-9)
    np.testing.assert_allclose(estimate.locations_m, [loc1, loc2], atol=1e-12)
    assert estimate.normalised_residual < 1e-12


def other_root(sections, theta):
    """The second exact solution, from the derivation in ContactSolver.tangential_roots."""
    fx, fy, fz, dx1, dy1, dx2, dy2 = theta
    s = sections
    c = 1.0 / s.axial_n + s.dz_m / s.bending_n_m
    q = 1.0 / s.shear_n + s.dz_m / s.torsion_n_m
    reach = (dy1 + dy2 + 2.0 * s.d14_m) / s.bending_n_m  # a1 + a2
    w2 = c * s.axial_n * reach / fz
    gap = dy1 - dy2
    fx2 = -gap / (s.bending_n_m * w2)
    gap2 = -s.bending_n_m * w2 * fx
    fy2 = fy + s.axial_n * reach * fx / 2.0 + fz * gap / (2.0 * c * s.bending_n_m)
    shift = -q * s.torsion_n_m * (fx2 - fx) / fz  # eps3, eps7 keep q F_x + F_z d_x / T
    mean = 0.5 * (dy1 + dy2)
    return np.array([fx2, fy2, fz, dx1 + shift, mean + 0.5 * gap2, dx2 + shift,
                     mean - 0.5 * gap2])


@pytest.mark.parametrize('force, loc1, loc2', CASES)
def test_the_second_exact_root_is_the_derived_one(sections, face, force, loc1, loc2):
    """Both roots fit the eight strains exactly; flagged ambiguous where both lie on the face."""
    theta = contacts_to_parameters(force, [loc1, loc2])
    second = other_root(sections, theta)
    strain = model_strains(sections, theta)
    np.testing.assert_allclose(model_strains(sections, second), strain, rtol=1e-9, atol=1e-18)
    on_face = not np.any(face.distance_outside_y_m(second[[4, 6]]) > 0.0)
    distinct = np.max(np.abs(second - theta) / [1, 1, 1, 1e-3, 1e-3, 1e-3, 1e-3]) > 1e-6
    assert bool(full_inverse(sections, strain, 1e-7, face).ambiguous) == (on_face and distinct)


def test_noiseless_random_batch(sections, face):
    theta = sample_contacts(np.random.default_rng(3), 500, face, tangential_max_n=3.0)
    estimate = full_inverse(sections, model_strains(sections, theta), 1e-7, face)
    right = np.all(np.abs(estimate.theta - theta) < 1e-8, axis=-1)
    # Off the face the second root is rejected; on it the smaller |F_t| is kept, which is
    # right but for tilts whose second root happens to carry the smaller tangential force.
    assert np.all(right[~estimate.ambiguous])
    assert right.mean() > 0.97
    untangential = theta[:, 0] ** 2 + theta[:, 1] ** 2 == 0.0
    assert np.all(right[untangential])
    # The ruling's price: a proper grasp with unequal heights has a second exact root on the
    # face (equal heights, F_y = F_z (d_y1 - d_y2) / (2 c S)).
    assert np.all(estimate.ambiguous[untangential])


def test_jacobian_matches_finite_difference(sections):
    theta = contacts_to_parameters((1.0, -0.5, 8.0), [(0.001, 0.02), (-0.002, 0.03)])
    _, jacobian = model_strains_and_jacobian(sections, theta)
    for k, step in enumerate([1e-4] * 3 + [1e-7] * 4):
        delta = np.zeros(7)
        delta[k] = step
        numeric = (model_strains(sections, theta + delta) - model_strains(sections, theta)) / step
        np.testing.assert_allclose(jacobian[:, k], numeric, rtol=1e-4, atol=1e-12)


def test_closed_form_is_the_least_squares_optimum(sections, face, rng):
    theta = contacts_to_parameters((1.0, 0.5, 12.0), [(0.002, 0.022), (-0.001, 0.028)])
    sigma = np.full(8, 2e-7)
    noisy = model_strains(sections, theta) + rng.normal(0.0, 2e-7, 8)
    estimate = full_inverse(sections, noisy, sigma, face)
    fit = scipy.optimize.least_squares(
        lambda t: (noisy - model_strains(sections, t)) / sigma,
        estimate.theta + 1e-3,
        x_scale=[1, 1, 1, 1e-3, 1e-3, 1e-3, 1e-3],
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
    )
    assert estimate.chi2 <= 2.0 * fit.cost + 1e-9
    # judged in the estimate's own standard deviations: F_y lies along a direction the gauges
    # barely see (it trades against d_y1 - d_y2), where the numerical optimiser stops 2e-6
    # stddevs away (4e-5 of the value) on some CPUs; a wrong optimum is far off
    stddev = np.sqrt(np.diag(estimate.covariance))
    assert np.all(np.abs(estimate.theta - fit.x) <= 1e-3 * stddev), (
        (estimate.theta - fit.x) / stddev)


def test_noise_errors_inside_reported_uncertainty(sections, face):
    """The linear covariance holds where the noise is small against the distance between the
    two exact roots: here sd(F_y) is 0.18 N for roots 7 N apart. At 1e-7 per sample (one
    raw reading) sd(F_y) would be 2 N, the roots mix and a quarter of the quadratics have no
    real root; the estimator works on averaged strains (sigma / sqrt(250))."""
    rng = np.random.default_rng(7)
    theta = contacts_to_parameters((0.5, 0.3, 15.0), [(0.001, 0.026), (-0.002, 0.024)])
    clean = model_strains(sections, theta)
    sigma = 1e-8
    noisy = clean + rng.normal(0.0, sigma, (400, 8))
    estimate = full_inverse(sections, noisy, sigma, face)
    z = np.abs(estimate.theta - theta) / estimate.stddev
    within = np.mean(z <= 2.0, axis=0)
    assert np.all(within > 0.92), within
    assert 0.7 < np.mean(estimate.normalised_residual) < 1.3  # chi^2 with one dof


def test_tangential_force_is_unobserved_at_a_centred_proper_grasp(sections):
    """The ruling: F_y loads the fingers' front gauges with opposite signs, like a height
    difference, so at F_x = 0, d_y1 = d_y2 the Jacobian has the null direction
    d(F_x, F_y, d_y1, d_y2) = (-2 / (A K), 1, -c S / F_z, c S / F_z), d_x following."""
    fz = 10.0
    theta = contacts_to_parameters((0.0, 0.0, fz), [(0.0, 0.025), (0.0, 0.025)])
    _, jacobian = model_strains_and_jacobian(sections, theta)
    s = sections
    c = 1.0 / s.axial_n + s.dz_m / s.bending_n_m
    q = 1.0 / s.shear_n + s.dz_m / s.torsion_n_m
    reach = 2.0 * (0.025 + s.d14_m) / s.bending_n_m
    dfx = -2.0 / (s.axial_n * reach)
    ddx = -q * s.torsion_n_m * dfx / fz
    null = np.array([dfx, 1.0, 0.0, ddx, -c * s.bending_n_m / fz, ddx, c * s.bending_n_m / fz])
    assert np.max(np.abs(jacobian @ null)) < 1e-9 * np.max(np.abs(jacobian))
    # Away from it (unequal heights) F_y is observed, but far less well than F_x.
    tilted = contacts_to_parameters((0.0, 0.0, fz), [(0.0, 0.020), (0.0, 0.030)])
    _, jacobian = model_strains_and_jacobian(sections, tilted)
    assert np.linalg.matrix_rank(jacobian / 1e-7) == 7


def test_fz_consistency_is_the_residual(sections, face):
    theta = contacts_to_parameters((0.0, 0.0, 10.0), [(0.0, 0.025), (0.0, 0.025)])
    strain = model_strains(sections, theta)
    strain[5] += 1e-6  # finger 2 upper gauge: its eq. 4.45 disagrees with finger 1's
    estimate = full_inverse(sections, strain, 1e-7, face)
    assert estimate.normalised_residual > 25.0
    assert abs(estimate.force_z_mismatch_n) > 1.0
    np.testing.assert_allclose(
        estimate.force_n[2], np.mean(finger_holding_forces_n(sections, strain))
    )


@pytest.mark.parametrize(
    'loc1, loc2', [((0.0, 0.025), (0.0, 0.025)), ((0.004, 0.015), (-0.003, 0.035))]
)
def test_decoupled_round_trip(sections, loc1, loc2):
    theta = contacts_to_parameters((0.0, 0.0, 12.0), [loc1, loc2])
    strain = model_strains(sections, theta)
    first, second = decoupled_estimates(sections, strain, 1e-7)
    np.testing.assert_allclose(first.location_m, loc1, atol=1e-12)
    np.testing.assert_allclose(second.location_m, loc2, atol=1e-12)
    assert first.force_z_n == pytest.approx(12.0) and second.chi2 < 1e-12
    np.testing.assert_allclose(decoupled_location_m(sections, strain[:4], 1.0), loc1, atol=1e-12)


def test_single_finger_sees_its_holding_force_and_flags_tangential(sections):
    theta = contacts_to_parameters((0.0, 0.0, 6.0), [(0.002, 0.03), (0.0, 0.025)])
    strain = model_strains(sections, theta)
    strain[4:] = 0.0  # finger 2 not touching
    estimate = single_finger_estimate(sections, strain, 0, 1e-7)
    assert estimate.force_z_n == pytest.approx(6.0)
    np.testing.assert_allclose(estimate.location_m, (0.002, 0.03), atol=1e-12)
    # With a tangential load F_z is still exact (eq. 4.45), and the side gauge flags it.
    tilted = model_strains(
        sections, contacts_to_parameters((2.0, 0.0, 6.0), [(0.002, 0.03), (0, 0.025)])
    )
    tilted_estimate = single_finger_estimate(sections, tilted, 0, 1e-7)
    assert tilted_estimate.force_z_n == pytest.approx(6.0)
    assert tilted_estimate.normalised_residual > 100.0


# ContactSolver: the fast ML / MAP inverse behind method "model" ------------------------------

from gripper_estimation.inverse import ContactSolver  # noqa: E402


@pytest.mark.parametrize('force, loc1, loc2', CASES)
def test_solver_ml_is_exact_and_its_stddev_is_the_forward_models(sections, face, force, loc1,
                                                                  loc2):
    theta = contacts_to_parameters(force, [loc1, loc2])
    strain = model_strains(sections, theta)
    solution = ContactSolver(sections, 1e-7).solve(strain.tolist())  # no prior: plain ML
    np.testing.assert_allclose(solution.theta, theta, atol=1e-9)
    if (force, loc1, loc2) in DEGENERATE:  # (J' W J) singular: F_y and d_y unbounded
        assert all(solution.stddev[k] > 1e3 for k in (1, 4, 6)), solution.stddev
    else:
        reference = full_inverse(sections, strain, 1e-7, face).stddev  # (J' W J)^-1, beam.py
        np.testing.assert_allclose(solution.stddev, reference, rtol=1e-6)
    batched = ContactSolver(sections, 1e-7).solve(np.tile(strain, (3, 1)))
    np.testing.assert_allclose(np.stack(batched.theta, -1)[1], theta, atol=1e-9)


def test_map_matches_the_numerical_posterior(sections):
    """MAP with prior F_x, F_y ~ N(0, p^2): optimum and covariance of the same objective."""
    theta = contacts_to_parameters((0.05, 0.1, 6.0), [(0.001, 0.022), (-0.002, 0.028)])
    sigma, prior = 1e-7, 0.1
    noisy = model_strains(sections, theta) + np.random.default_rng(3).normal(0.0, sigma, 8)
    solution = ContactSolver(sections, sigma, prior, significance_k=1e9).solve(noisy.tolist())
    estimate = np.array(solution.theta)
    fit = scipy.optimize.least_squares(
        lambda t: np.concatenate([(noisy - model_strains(sections, t)) / sigma, t[:2] / prior]),
        estimate,
        x_scale=[1, 1, 1, 1e-3, 1e-3, 1e-3, 1e-3],
        xtol=1e-15, ftol=1e-15, gtol=1e-15,
    )
    _, jacobian = model_strains_and_jacobian(sections, fit.x)
    posterior = np.linalg.inv(
        jacobian.T @ jacobian / sigma**2 + np.diag([1 / prior**2] * 2 + [0.0] * 5))
    sd = np.sqrt(np.diag(posterior))
    np.testing.assert_array_less(np.abs(estimate - fit.x), 0.05 * sd)
    np.testing.assert_allclose(solution.stddev, sd, rtol=0.02)


def test_prior_sharpens_location_of_proper_grasps(sections):
    theta = contacts_to_parameters((0.0, 0.0, 3.0), [(0.0, 0.025), (0.0, 0.025)])
    strain = model_strains(sections, theta).tolist()
    plain = ContactSolver(sections, 1e-7).solve(strain).stddev
    with_prior = ContactSolver(sections, 1e-7, 0.05).solve(strain).stddev
    assert with_prior[4] < 0.3 * plain[4] and with_prior[1] <= 0.05  # d_y1, F_y


@pytest.mark.parametrize('force, expected', [((0.0, 0.0, 8.0), False), ((1.5, 1.5, 8.0), True),
                                             ((0.0, 2.0, 8.0), True)])
def test_significance_test_and_ml_when_significant(sections, force, expected):
    theta = contacts_to_parameters(force, [(0.001, 0.027), (-0.001, 0.022)])
    rng = np.random.default_rng(11)
    sigma = 2e-7 / np.sqrt(250)  # the estimator's long window
    noisy = model_strains(sections, theta) + rng.normal(0.0, sigma, 8)
    solution = ContactSolver(sections, sigma, 0.05, 4.0).solve(noisy.tolist())
    assert bool(solution.significant) == expected, solution.significance
    if expected:  # the ML estimate is reported, unbiased by the prior
        sd = np.array(solution.stddev[:2])
        # With F_x = 0 the side quadratic often has no real root (the ML sits at its vertex,
        # a fold where the linear covariance is unbounded): judge the value itself there.
        assert np.all(np.isfinite(sd)) or solution.no_real_root
        bound = np.where(np.isfinite(sd), 4.0 * sd, 0.5)
        assert np.all(np.abs(np.array(solution.theta[:2]) - force[:2]) <= bound), solution.theta


def test_map_errors_inside_reported_uncertainty_on_proper_grasps(sections):
    rng = np.random.default_rng(8)
    theta = contacts_to_parameters((0.0, 0.0, 4.0), [(0.001, 0.03), (-0.002, 0.02)])
    sigma = 2e-7 / np.sqrt(250)
    noisy = model_strains(sections, theta) + rng.normal(0.0, sigma, (500, 8))
    solution = ContactSolver(sections, sigma, 0.05, 4.0).solve(noisy)
    z = np.abs(np.stack(solution.theta, -1) - theta) / np.stack(solution.stddev, -1)
    assert np.all(np.mean(z <= 2.0, axis=0) > 0.92)
    assert np.mean(solution.significant) < 0.01


@pytest.mark.parametrize('prior, k', [(math.inf, 4.0), (0.05, 4.0), (0.05, 1e9), (0.05, 1e-9)])
def test_solver_one_sample_and_batch_agree(sections, prior, k):
    """The float path (one sample) and the array path (a batch) run the same algebra."""
    rng = np.random.default_rng(21)
    thetas = [contacts_to_parameters(force, [loc1, loc2]) for force, loc1, loc2 in CASES]
    strain = model_strains(sections, np.array(thetas)) + rng.normal(0.0, 2e-7, (len(CASES), 8))
    solver = ContactSolver(sections, 2e-7, prior, k)
    batched = solver.solve(strain, 0.5)
    for row in range(len(CASES)):
        one = solver.solve(strain[row].tolist(), 0.5)
        assert isinstance(one.theta[0], float) and isinstance(one.stddev[4], float)
        for name in ('theta', 'stddev', 'ml_tangential_n', 'ml_tangential_covariance'):
            np.testing.assert_allclose(np.stack(getattr(batched, name), -1)[row],
                                       getattr(one, name), rtol=1e-12, atol=0.0)
        assert bool(batched.significant[row]) == one.significant
        assert batched.chi2[row] == pytest.approx(one.chi2, rel=1e-12)
