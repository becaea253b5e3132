"""The contact from the eight strains on a calibrated gauge model. ROS-free.

With a :class:`~gripper_estimation.gauge_calibration.GaugeSensitivity` the forward model is
eps(theta) = C phi(theta) (the offsets in C's first column), bilinear in
theta = (F_x, F_y, F_z, d_x1, d_y1, d_x2, d_y2): F in finger 1's frame, finger 2's own-frame
load (F_x, -F_y, F_z) (SPEC §6's ruling; the sensitivity is per finger's own frame). There is
no closed form for an arbitrary C, so the weighted least-squares estimate is found by
Gauss-Newton from a start the front gauges give (eq. 4.45 and eq. 5.49 read through C):

    theta <- theta + (J' W J + P)^-1 (J' W r - P (theta - theta_prior))

with W = Sigma^-1 and P the tangential prior's precision. Sigma is diagonal: each gauge's
noise over the window averaged plus its model error (:meth:`GaugeSensitivity.model_variance`:
how far real loads on the bench fell from the bilinear form beyond the noise - a contact
patch, the bridge's nonlinearity, a coefficient's error - a constant part and a part
proportional to the load, taken at the load the iteration starts from), so that a long
window does not claim a precision the model does not have, and a light touch is not judged
with the model error of a heavy one. As in the nominal solver
(:mod:`gripper_estimation.inverse`), the decision is a test on the data: the tangential force
is *significant* when the likelihood ratio of the maximum-likelihood (ML) fit against the
best fit with F_x = F_y = 0, sqrt(chi2_0 - chi2_ML) (2 dof), exceeds ``significance_k``; the
ML estimate is then reported, otherwise the MAP fit under the prior
N(0, ``tangential_prior_sigma_n``^2) on F_x and F_y. The covariance is (J' W J + P)^-1.

Where the iteration starts decides which root it finds: under SPEC §6's ruling the side
equations have two exact roots for a tilted load at unequal heights (see
:meth:`gripper_estimation.inverse.ContactSolver.tangential_roots`). The caller passes the
nominal solver's choice (the root on the face with the smaller |F_t|) as ``start``; the
calibrated model differs from the nominal one by a few per cent, so Gauss-Newton moves to the
calibrated model's root next to it. More ML fits start from the best fit without
tangential force and from ``alternative`` (the caller's nominal root on the current window),
so a start (or the window before) that sat by the far root does not keep it: of two fits that
explain the strains alike (chi2 within ``ROOT_TIE_CHI2``) the one with its contacts on the
face (``face``), then the smaller |F_t|, is kept, the nominal solver's rule; otherwise the
better fit, except that a fit with a contact off its face must be better by ``OFF_FACE_CHI2``
to displace one with both on them (a contact cannot be off the face; the far root's small
edge in chi2 is the unit's model error, not evidence).
At a centred grasp the first-order Jacobian has rank 6
(F_y trades against d_y1 - d_y2 and eps_4 + eps_8 = 0): the ML fit's steps are damped
(Levenberg-Marquardt) so they stay finite along that direction, and its covariance carries a
weak prior N(0, ``ML_PRIOR_SIGMA_N``^2), far wider than any load the gripper takes, so it
says the fit is undetermined there rather than failing.

The offsets are the tare's, not the bench's: the estimator subtracts the tracked zero before
calling, so the coefficients' offset column is set to zero here (:meth:`without_offsets`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from gripper_estimation.gauge_calibration import GAUGES_PER_FINGER, GaugeSensitivity
from gripper_estimation.inverse import FaceExtent

PARAMETER_COUNT = 7
ITERATIONS = 20
# Levenberg-Marquardt damping of each step, relative to the information's diagonal.
DAMPING = 1.0e-6
# Steps smaller than this (N for forces, m for locations, scaled) end the iteration.
CONVERGED = 1e-9
# The ML fit's weak prior on F_x, F_y: four times the rated 25 N, no information in range.
ML_PRIOR_SIGMA_N = 100.0
# The fit with F_x = F_y = 0 of the significance test: a prior this tight holds them there.
NO_TANGENTIAL_SIGMA_N = 1.0e-6
# Two ML fits whose chi2 differ by less than this fit the strains alike (the two exact roots
# of SPEC §6's ruling, within the noise): the one on the face, then with the smaller |F_t|,
# is kept (CalibratedSolver._preferred).
ROOT_TIE_CHI2 = 1.0
# A fit that puts a contact more than OFF_FACE_M beyond its face (a contact cannot be there)
# displaces one with both contacts on their faces only if it explains the strains better by
# more than this chi2 (5 sigma): the data must insist on it.
OFF_FACE_M = 1.0e-3
OFF_FACE_CHI2 = 25.0


@dataclass(frozen=True)
class FrontForces:
    """:meth:`CalibratedSolver.front_forces`: each finger's F_z from its front gauges."""

    finger_force_z_n: np.ndarray  # (2,)
    force_z_n: float              # their inverse-variance mean, the holding force
    force_z_stddev_n: float       # its standard deviation
    chi2: float                   # (f1 - f2)^2 / var(f1 - f2), 1 dof: both hold the same F_z


@dataclass(frozen=True)
class CalibratedSolution:
    theta: np.ndarray            # (7,) reported estimate (ML if significant, else MAP)
    stddev: np.ndarray           # (7,) its posterior standard deviations
    significant: bool            # the ML tangential force differs from zero
    significance: float          # sqrt(chi2 with F_t = 0 - chi2 of the ML fit), 2 dof
    chi2: float                  # the ML fit's sum of squared normalised residuals (1 dof)
    ml: np.ndarray               # (7,) the ML fit, and the fit with F_t = 0: warm starts
    untilted: np.ndarray         # for the next window (:meth:`CalibratedSolver.solve`)


class CalibratedSolver:
    """Weighted least squares of the seven contact unknowns on a calibrated model."""

    def __init__(self, sensitivity: GaugeSensitivity, strain_sigma: float,
                 tangential_prior_sigma_n: float = 0.05, significance_k: float = 4.0,
                 face: FaceExtent | None = None) -> None:
        if not (math.isfinite(strain_sigma) and strain_sigma > 0.0):
            raise ValueError(f'strain_sigma must be finite and > 0, got {strain_sigma}')
        self.sensitivity = sensitivity
        self.strain_sigma = float(strain_sigma)
        self.prior_precision = (0.0 if math.isinf(tangential_prior_sigma_n)
                                else 1.0 / tangential_prior_sigma_n ** 2)
        self.significance_k = float(significance_k)
        self.face = face
        c = sensitivity.coefficients
        self._blocks = (c[:GAUGES_PER_FINGER], c[GAUGES_PER_FINGER:])

    def variances(self, scale: float, load_n: float) -> np.ndarray:
        """Each gauge's variance (8,): noise of a ``scale``-weighted window plus the model
        error under a load of magnitude ``load_n`` (N)."""
        return self.strain_sigma ** 2 * scale + self.sensitivity.model_variance(load_n)

    @classmethod
    def without_offsets(cls, sensitivity: GaugeSensitivity, *args, **kwargs) -> CalibratedSolver:
        """A solver on ``sensitivity`` with its offsets zeroed: for strains the tare zeroed."""
        coefficients = sensitivity.coefficients.copy()
        coefficients[:, 0] = 0.0
        return cls(replace(sensitivity, coefficients=coefficients), *args, **kwargs)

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

    def _front_row(self, finger: int, known) -> tuple[np.ndarray, float, float]:
        """(weights w, with (F_z, F_z d_y) = W (eps_front - known terms); and the known
        terms of the lower and upper gauge) of one finger, the rest of its load known."""
        block = self._blocks[finger]
        fx, fy, _, dx1, dy1, dx2, dy2 = (float(v) for v in known)
        dx, dy, fy_own = (dx1, dy1, fy) if finger == 0 else (dx2, dy2, -fy)
        # gauge = F_z (c_Fz + c_Fzdx d_x) + (F_z d_y) c_Fzdy + c_Fy F_y + c_Fx F_x + c_Fxdy F_x d_y
        matrix = np.array([[block[g, 1] + block[g, 3] * dx, block[g, 2]] for g in (0, 1)])
        rest = [block[g, 0] + block[g, 4] * fy_own + block[g, 5] * fx + block[g, 6] * fx * dy
                for g in (0, 1)]
        return np.linalg.inv(matrix), rest[0], rest[1]

    def front_forces(self, eps, scale: float = 1.0, known=None) -> FrontForces:
        """Each finger's F_z from its lower and upper gauge through C (eq. 4.45 with the
        calibrated sensitivities), the rest of its load (d_x, F_y, F_x, F_x d_y) taken from
        ``known`` (a theta; None: zero, eq. 4.45's assumption); ``scale`` multiplies the
        variances (1 / samples averaged)."""
        known = np.zeros(PARAMETER_COUNT) if known is None else known
        forces, rows = np.empty(2), []
        for finger in range(2):
            inverse, lower_rest, upper_rest = self._front_row(finger, known)
            front = np.array([eps[4 * finger] - lower_rest, eps[4 * finger + 1] - upper_rest])
            forces[finger] = inverse[0] @ front
            rows.append(inverse[0])
        load_n = math.sqrt(max(np.mean(forces), 0.0) ** 2 + known[0] ** 2 + known[1] ** 2)
        gauge_variance = self.variances(scale, load_n)
        variances = np.array([float(np.square(rows[finger])
                                    @ gauge_variance[4 * finger:4 * finger + 2])
                              for finger in range(2)])
        weights = (1.0 / variances) / np.sum(1.0 / variances)
        mismatch = forces[0] - forces[1]
        return FrontForces(forces, float(weights @ forces),
                           float(math.sqrt(1.0 / np.sum(1.0 / variances))),
                           float(mismatch ** 2 / np.sum(variances)))

    def start(self, eps: np.ndarray) -> np.ndarray:
        """F_z and d_y from the front gauges through C, F_x = F_y = d_x = 0 (eqs 4.45, 5.49
        with the calibrated sensitivities of F_z and F_z d_y)."""
        theta = np.zeros(PARAMETER_COUNT)
        products = []
        for finger in range(2):
            inverse, lower_rest, upper_rest = self._front_row(finger, theta)
            products.append(inverse @ [eps[4 * finger] - lower_rest,
                                       eps[4 * finger + 1] - upper_rest])
        fz = max(0.5 * (products[0][0] + products[1][0]), 1e-3)
        theta[2] = fz
        theta[4], theta[6] = products[0][1] / fz, products[1][1] / fz
        return theta

    # the fit ------------------------------------------------------------------------------
    def _fit(self, eps: np.ndarray, theta: np.ndarray, scale: float, load_n: float,
             prior_precision: float) -> tuple[np.ndarray, ...]:
        """Gauss-Newton under the prior N(0, 1 / prior_precision) on F_x and F_y (0: none,
        the ML fit). Steps are Levenberg-Marquardt damped (``DAMPING``), which keeps them
        finite along an unobservable direction without moving the fixed point; the
        covariance carries at least the ML prior (``ML_PRIOR_SIGMA_N``); the model error is
        taken at ``load_n``."""
        weight = 1.0 / self.variances(scale, load_n)
        precision = np.zeros((PARAMETER_COUNT, PARAMETER_COUNT))
        precision[0, 0] = precision[1, 1] = prior_precision
        for _ in range(ITERATIONS):
            predicted, jacobian = self.predict(theta)
            residual = eps - predicted
            information = jacobian.T @ (weight[:, None] * jacobian)
            normal = information + precision + DAMPING * np.diag(np.diag(information))
            gradient = jacobian.T @ (weight * residual) - precision @ theta
            step = np.linalg.solve(normal, gradient)
            theta = theta + step
            if np.max(np.abs(step)) < CONVERGED:
                break
        predicted, jacobian = self.predict(theta)
        floor = np.zeros_like(precision)
        floor[0, 0] = floor[1, 1] = max(prior_precision, 1.0 / ML_PRIOR_SIGMA_N ** 2)
        covariance = np.linalg.inv(jacobian.T @ (weight[:, None] * jacobian) + floor)
        chi2 = float(np.sum((eps - predicted) ** 2 * weight))
        return theta, covariance, chi2

    def _preferred(self, candidate: tuple, incumbent: tuple) -> bool:
        """Whether the ML fit ``candidate`` (theta, covariance, chi2) beats ``incumbent``:
        a chi2 lower by more than ``ROOT_TIE_CHI2`` (``OFF_FACE_CHI2`` when one of the two
        puts a contact off its face, ``OFF_FACE_M``, and the other does not); within it (two
        exact roots), the contacts nearer the face (``face``), then the smaller |F_t|."""
        rank_candidate, rank_incumbent = (self._root_rank(candidate[0]),
                                          self._root_rank(incumbent[0]))
        margin = ROOT_TIE_CHI2
        if (rank_candidate[0] > OFF_FACE_M) != (rank_incumbent[0] > OFF_FACE_M):
            margin = OFF_FACE_CHI2
        if candidate[2] < incumbent[2] - margin:
            return True
        if candidate[2] > incumbent[2] + margin:
            return False
        return rank_candidate < rank_incumbent

    def _root_rank(self, theta) -> tuple[float, float]:
        off_m = 0.0 if self.face is None else float(
            self.face.distance_outside_y_m(theta[4]) + self.face.distance_outside_y_m(theta[6]))
        return off_m, float(np.hypot(theta[0], theta[1]))

    def solve(self, strain, scale: float = 1.0, start=None,
              previous: CalibratedSolution | None = None, alternative=None) -> CalibratedSolution:
        """The contact of both fingers in contact from the eight strains (see module);
        ``scale`` multiplies the variances (1 / samples averaged), ``start`` a theta to
        iterate from (the nominal solver's root; None: :meth:`start`); ``previous`` the
        solution of the window before (the same contact): its fits are the starts, which
        keeps the root and takes one or two iterations; ``alternative`` another theta to
        start an ML fit from (the nominal solver's root on this window), kept if it is
        preferred (:meth:`_preferred`), as is the fit started from the best fit without
        tangential force."""
        eps = np.asarray(strain, dtype=float)
        if previous is not None:
            first, untilted = previous.ml, previous.untilted
        else:
            first = self.start(eps) if start is None else np.asarray(start, dtype=float)
            untilted = first.copy()
            untilted[0:2] = 0.0
        # one weighting for all fits (the test compares their chi2): at the start's load
        load_n = float(np.linalg.norm(first[0:3]))
        best = self._fit(eps, first, scale, load_n, 0.0)
        untilted, _, chi2_untilted = self._fit(eps, untilted, scale, load_n,
                                               1.0 / NO_TANGENTIAL_SIGMA_N ** 2)
        # other roots: where the start (or the window before) sat by the far one
        for other in (untilted,) if alternative is None else (untilted, alternative):
            other = np.asarray(other, dtype=float)
            if not np.all(np.isfinite(other)):  # a nominal root that does not exist
                continue
            candidate = self._fit(eps, other, scale, load_n, 0.0)
            if self._preferred(candidate, best):
                best = candidate
        ml, ml_cov, chi2 = best
        significance = float(math.sqrt(max(chi2_untilted - chi2, 0.0)))
        significant = significance > self.significance_k
        if significant or self.prior_precision == 0.0:
            theta, cov = ml, ml_cov
        else:
            theta, cov, _ = self._fit(eps, ml, scale, load_n, self.prior_precision)
        return CalibratedSolution(theta=theta, stddev=np.sqrt(np.diag(cov)),
                                  significant=significant, significance=significance, chi2=chi2,
                                  ml=ml, untilted=untilted)
