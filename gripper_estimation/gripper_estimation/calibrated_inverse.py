"""The contact from the eight strains on a calibrated gauge model. ROS-free.

With a :class:`~gripper_estimation.gauge_calibration.GaugeSensitivity` the forward model is
eps(theta) = C phi(theta) (the offsets in C's first column), bilinear in
theta = (F_x, F_y, F_z, d_x1, d_y1, d_x2, d_y2): F in finger 1's frame, finger 2's own-frame
load (F_x, -F_y, F_z) (SPEC §6's ruling; the sensitivity is per finger's own frame). There is
no closed form for an arbitrary C, so the weighted least-squares estimate is found by
Gauss-Newton from a start the front gauges give (eq. 4.45 and eq. 5.49 read through C):

    theta <- theta + (J' W J + P)^-1 (J' W r - P (theta - theta_prior))

with W = Sigma^-1 the gauge noise and P the tangential prior's precision. As in the nominal
solver (:mod:`gripper_estimation.inverse`), the maximum-likelihood (ML) fit decides: its
tangential force is *significant* when its Mahalanobis distance from zero exceeds
``significance_k``, and is then reported; otherwise the MAP fit under the prior
N(0, ``tangential_prior_sigma_n``^2) on F_x and F_y is. The covariance is (J' W J + P)^-1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gripper_estimation.gauge_calibration import GAUGES_PER_FINGER, GaugeSensitivity

PARAMETER_COUNT = 7
ITERATIONS = 8
# Steps smaller than this (N for forces, m for locations, scaled) end the iteration.
CONVERGED = 1e-9


@dataclass(frozen=True)
class CalibratedSolution:
    theta: np.ndarray            # (7,) reported estimate (ML if significant, else MAP)
    stddev: np.ndarray           # (7,) its posterior standard deviations
    significant: bool            # the ML tangential force differs from zero
    significance: float          # its Mahalanobis distance from zero (2 dof)
    chi2: float                  # the ML fit's sum of squared normalised residuals (1 dof)


class CalibratedSolver:
    """Weighted least squares of the seven contact unknowns on a calibrated model."""

    def __init__(self, sensitivity: GaugeSensitivity, strain_sigma: float,
                 tangential_prior_sigma_n: float = 0.05, significance_k: float = 4.0) -> None:
        if not (math.isfinite(strain_sigma) and strain_sigma > 0.0):
            raise ValueError(f'strain_sigma must be finite and > 0, got {strain_sigma}')
        self.sensitivity = sensitivity
        self.strain_sigma = float(strain_sigma)
        self.prior_precision = 1.0 / tangential_prior_sigma_n ** 2
        self.significance_k = float(significance_k)
        c = sensitivity.coefficients
        self._blocks = (c[:GAUGES_PER_FINGER], c[GAUGES_PER_FINGER:])

    # the model ----------------------------------------------------------------------------
    def predict(self, theta) -> tuple[np.ndarray, np.ndarray]:
        """eps(theta) (8,) and d eps / d theta (8, 7), exactly (the model is bilinear)."""
        fx, fy, fz, dx1, dy1, dx2, dy2 = (float(v) for v in theta)
        strains, jacobian = np.empty(8), np.zeros((8, PARAMETER_COUNT))
        for finger, (fy_own, dx, dy, columns) in enumerate(
                ((fy, dx1, dy1, (3, 4)), (-fy, dx2, dy2, (5, 6)))):
            block = self._blocks[finger]
            phi = np.array([1.0, fz, fz * dy, fz * dx, fy_own, fx, fx * dy])
            # d phi / d (F_x, F_y, F_z, d_x, d_y), F_y through the finger's own frame
            dphi = np.array([[0, 0, 0, 0, 0, 1, dy],
                             [0, 0, 0, 0, 1 if finger == 0 else -1, 0, 0],
                             [0, 1, dy, dx, 0, 0, 0],
                             [0, 0, 0, fz, 0, 0, 0],
                             [0, 0, fz, 0, 0, 0, fx]], dtype=float)
            rows = slice(GAUGES_PER_FINGER * finger, GAUGES_PER_FINGER * (finger + 1))
            strains[rows] = block @ phi
            partial = block @ dphi.T            # (4, 5): F_x, F_y, F_z, d_x, d_y
            jacobian[rows, 0:3] = partial[:, 0:3]
            jacobian[rows, columns[0]] = partial[:, 3]
            jacobian[rows, columns[1]] = partial[:, 4]
        return strains, jacobian

    def start(self, eps: np.ndarray) -> np.ndarray:
        """F_z and d_y from the front gauges through C, F_x = F_y = d_x = 0 (eqs 4.45, 5.49
        with the calibrated sensitivities of F_z and F_z d_y)."""
        theta = np.zeros(PARAMETER_COUNT)
        products = []
        for finger in range(2):
            block = self._blocks[finger]
            lower, upper = eps[4 * finger] - block[0, 0], eps[4 * finger + 1] - block[1, 0]
            # lower = a0 F_z + a1 F_z d_y, upper = b0 F_z + b1 F_z d_y  (F_t = 0)
            matrix = np.array([[block[0, 1], block[0, 2]], [block[1, 1], block[1, 2]]])
            products.append(np.linalg.solve(matrix, [lower, upper]))   # (F_z, F_z d_y)
        fz = max(0.5 * (products[0][0] + products[1][0]), 1e-3)
        theta[2] = fz
        theta[4], theta[6] = products[0][1] / fz, products[1][1] / fz
        return theta

    # the fit ------------------------------------------------------------------------------
    def _fit(self, eps: np.ndarray, theta: np.ndarray, prior: bool) -> tuple[np.ndarray, ...]:
        weight = 1.0 / self.strain_sigma ** 2
        precision = np.zeros((PARAMETER_COUNT, PARAMETER_COUNT))
        if prior:
            precision[0, 0] = precision[1, 1] = self.prior_precision
        for _ in range(ITERATIONS):
            predicted, jacobian = self.predict(theta)
            residual = eps - predicted
            normal = weight * jacobian.T @ jacobian + precision
            gradient = weight * jacobian.T @ residual - precision @ theta
            step = np.linalg.solve(normal, gradient)
            theta = theta + step
            if np.max(np.abs(step)) < CONVERGED:
                break
        predicted, jacobian = self.predict(theta)
        normal = weight * jacobian.T @ jacobian + precision
        chi2 = float(np.sum((eps - predicted) ** 2) * weight)
        return theta, np.linalg.inv(normal), chi2

    def solve(self, strain) -> CalibratedSolution:
        """The contact of both fingers in contact from the eight strains (see module)."""
        eps = np.asarray(strain, dtype=float)
        start = self.start(eps)
        ml, ml_cov, chi2 = self._fit(eps, start, prior=False)
        tangential = ml[0:2]
        covariance = ml_cov[0:2, 0:2]
        significance = float(math.sqrt(max(tangential @ np.linalg.solve(covariance, tangential),
                                           0.0)))
        if significance > self.significance_k:
            theta, cov = ml, ml_cov
        else:
            theta, cov, _ = self._fit(eps, ml, prior=True)
        return CalibratedSolution(theta=theta, stddev=np.sqrt(np.diag(cov)),
                                  significant=significance > self.significance_k,
                                  significance=significance, chi2=chi2)
