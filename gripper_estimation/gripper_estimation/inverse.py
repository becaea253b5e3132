"""Full inverse of the gauge model: seven contact unknowns from the eight strains (SPEC §6).

ROS-free. With both fingers in contact the unknowns are
theta = (F_x, F_y, F_z, d_x1, d_y1, d_x2, d_y2): one contact force in finger 1's frame (finger 2
sees (F_x, -F_y, F_z), :func:`beam.finger2_force`) and each finger's contact location.

Observability. The forward model (eqs 4.34-4.44, :func:`beam.gripper_strains`) satisfies one
linear identity for every theta: both fingers' eq. 4.45 give the same F_z,

    n . eps = (eps2 - eps1) - (eps6 - eps5) = 0,

so the eight strains carry seven independent numbers and the one redundant equation is the
consistency of the two holding forces. The weighted least-squares estimate is therefore exact
in closed form: project the strains onto n . eps = 0 with the gauge covariance Sigma,
eps' = eps - Sigma n (n . eps) / (n' Sigma n), then solve the seven remaining equations
exactly (:func:`closed_form_parameters`). The chi^2 of the fit (one degree of freedom) is
(n . eps)^2 / (n' Sigma n), i.e. the F_z disagreement of the two fingers in units of its
standard deviation; it is evaluated from the forward model's residual all the same.

Residuals and Jacobians come from the forward model only. The model is at most bilinear in
theta (F_z d_y, F_x d_y, F_z d_x), so central differences through :func:`beam.gripper_strains`
give its Jacobian exactly (up to rounding); the covariance is (J' W J)^-1 with W = Sigma^-1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripper_driver.description import BeamParams
from gripper_estimation.beam import (
    BeamSections,
    finger2_force,
    finger_holding_forces_n,
    gripper_strains,
)

PARAMETER_NAMES = ('force_x_n', 'force_y_n', 'force_z_n', 'dx1_m', 'dy1_m', 'dx2_m', 'dy2_m')
PARAMETER_COUNT = len(PARAMETER_NAMES)
STRAIN_COUNT = 8


@dataclass(frozen=True)
class FaceExtent:
    """The finger face in beam coordinates: d_x in +-width/2, d_y in centre_y +- length/2."""

    length_m: float
    width_m: float
    centre_y_m: float

    @classmethod
    def from_params(cls, beam: BeamParams) -> FaceExtent:
        return cls(beam.face_length_m, beam.face_width_m, beam.face_centre_y_m)

    def distance_outside_y_m(self, dy_m):
        """How far d_y lies beyond the face's ends (0 on the face; NaN counts as far)."""
        beyond = np.abs(np.asarray(dy_m, dtype=float) - self.centre_y_m) - 0.5 * self.length_m
        return np.where(np.isfinite(beyond), np.maximum(beyond, 0.0), np.inf)


# Left null vector of the model's Jacobian: (eps2 - eps1) - (eps6 - eps5) = 0 (both eq. 4.45 agree).
CONSISTENCY_VECTOR = np.array([-1.0, 1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0])
# Steps of the central differences: exact for the bilinear model, so only scaled for rounding.
_STEPS = np.array([1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3, 1e-3])


def strain_sigma_vector(strain_sigma) -> np.ndarray:
    """Per-gauge standard deviation of the strain noise, shape (8,), from a scalar or 8 values."""
    sigma = np.broadcast_to(np.asarray(strain_sigma, dtype=float), (STRAIN_COUNT,)).copy()
    if not np.all(np.isfinite(sigma)) or np.any(sigma <= 0.0):
        raise ValueError(f'strain_sigma must be finite and > 0, got {sigma.tolist()}')
    return sigma


def parameters_to_contacts(theta) -> tuple[np.ndarray, np.ndarray]:
    """theta (..., 7) -> forces (..., 2, 3) in each finger's own frame and locations (..., 2, 2)."""
    theta = np.asarray(theta, dtype=float)
    force1 = theta[..., 0:3]
    forces = np.stack([force1, finger2_force(force1)], axis=-2)
    locations = np.stack([theta[..., 3:5], theta[..., 5:7]], axis=-2)
    return forces, locations


def contacts_to_parameters(force1_n, locations_m) -> np.ndarray:
    """Finger 1's force (..., 3) and both locations (..., 2, 2) -> theta (..., 7)."""
    force = np.asarray(force1_n, dtype=float)
    loc = np.asarray(locations_m, dtype=float)
    return np.concatenate([force, loc[..., 0, :], loc[..., 1, :]], axis=-1)


def model_strains(sections: BeamSections, theta) -> np.ndarray:
    """The eight strains the forward model predicts for theta (..., 7)."""
    forces, locations = parameters_to_contacts(theta)
    return gripper_strains(sections, forces, locations)


def model_strains_and_jacobian(sections: BeamSections, theta) -> tuple[np.ndarray, np.ndarray]:
    """Forward-model strains (..., 8) and d strain / d theta (..., 8, 7) in one batched call.

    Central differences are exact here: every term of eqs 4.34-4.44 is at most a product of
    two different unknowns, so the second derivatives along each axis vanish.
    """
    theta = np.asarray(theta, dtype=float)
    offsets = np.concatenate([np.zeros((1, PARAMETER_COUNT)), np.diag(_STEPS), -np.diag(_STEPS)])
    points = theta[..., None, :] + offsets  # (..., 15, 7)
    strains = model_strains(sections, points)  # (..., 15, 8)
    plus = strains[..., 1 : 1 + PARAMETER_COUNT, :]
    minus = strains[..., 1 + PARAMETER_COUNT :, :]
    jacobian = np.swapaxes((plus - minus) / (2.0 * _STEPS[:, None]), -1, -2)
    return strains[..., 0, :], jacobian


def project_consistent(strain, strain_sigma) -> np.ndarray:
    """Weighted projection onto n . eps = 0: eps' = eps - Sigma n (n . eps) / (n' Sigma n)."""
    eps = np.asarray(strain, dtype=float)
    variance = strain_sigma_vector(strain_sigma) ** 2
    n = CONSISTENCY_VECTOR
    mismatch = eps @ n
    return eps - (mismatch / float(n @ (variance * n)))[..., None] * (variance * n)


def closed_form_parameters(
    sections: BeamSections, consistent_strain, face: FaceExtent | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact solution of eqs 4.34-4.44 for theta from strains that satisfy n . eps = 0.

    Derivation (s F_y is the same on both fingers since finger 2 sees -F_y and s = -1;
    c = 1/A + d_z/S):

        F_z from eq. 4.45 (both fingers agree after the projection);
        eps1 = F_z d_y1 / S + c F_y,  eps5 = F_z d_y2 / S + c F_y       -> d_y1, d_y2 given F_y;
        eps4 + eps8 = F_x (eps1 - eps5) / F_z + 2 F_y / A               -> F_y given F_x;
        eps4 - eps8 = F_x [(eps1 + eps5 - 2 c F_y) / F_z + 2 d14 / S]
          => a2 F_x^2 + a1 F_x - (eps4 - eps8) = 0,
             a2 = c A (eps1 - eps5) / F_z^2,
             a1 = (eps1 + eps5 - c A (eps4 + eps8)) / F_z + 2 d14 / S,
             two real roots, and both fit the strains exactly;
        eps3, eps7 (eq. 4.44) are then affine in d_x1, d_x2 alone.

    The seven unknowns are thus not unique everywhere (the report says they are): the second
    root is rejected when it puts a contact off the face (``face`` given), otherwise the root
    with the smaller |(F_x, F_y)| is kept and the result is flagged ambiguous.

    Returns theta (..., 7), a flag (...) that is True where the quadratic had no real root
    (the discriminant was clamped to zero; the strains lie outside the model's image) and a
    flag that is True where both roots were admissible.
    NaN where F_z <= 0 (no contact: the locations are not defined).
    """
    eps = np.asarray(consistent_strain, dtype=float)
    s = sections
    c = 1.0 / s.axial_n + s.dz_m / s.bending_n_m
    e1, e3, e4, e5, e7, e8 = (eps[..., i] for i in (0, 2, 3, 4, 6, 7))
    with np.errstate(divide='ignore', invalid='ignore'):
        fz = finger_holding_forces_n(s, eps)[..., 0]
        fz = np.where(fz > 0.0, fz, np.nan)
        total, difference = e4 + e8, e4 - e8
        a2 = c * s.axial_n * (e1 - e5) / (fz * fz)
        a1 = (e1 + e5 - c * s.axial_n * total) / fz + 2.0 * s.d14_m / s.bending_n_m
        discriminant = a1 * a1 + 4.0 * a2 * difference
        clamped = discriminant < 0.0
        root = np.sqrt(np.maximum(discriminant, 0.0))
        # Both roots fit the strains exactly. Prefer the one whose contacts lie on the faces,
        # then the one with the smaller tangential force (the other comes with a large axial F_y).
        candidates = []
        for sign in (1.0, -1.0):
            denominator = a1 + sign * root
            fx_root = np.where(denominator != 0.0, 2.0 * difference / denominator, np.inf)
            fy_root = 0.5 * s.axial_n * (total - fx_root * (e1 - e5) / fz)
            off_face = np.zeros_like(fz)
            if face is not None:
                for lower in (e1, e5):
                    off_face = off_face + face.distance_outside_y_m(
                        s.bending_n_m * (lower - c * fy_root) / fz
                    )
            candidates.append((fx_root, fy_root, off_face))
        (fx_a, fy_a, off_a), (fx_b, fy_b, off_b) = candidates
        keep_a = (
            (off_a < off_b)
            | ((off_a == off_b) & (np.hypot(fx_a, fy_a) <= np.hypot(fx_b, fy_b)))
            | ~np.isfinite(fx_b)
        )
        ambiguous = np.isfinite(fx_b) & (off_a == off_b) & (root > 0.0)
        fx = np.where(keep_a, fx_a, fx_b)
        fy = np.where(keep_a, fy_a, fy_b)
        dy1 = s.bending_n_m * (e1 - c * fy) / fz
        dy2 = s.bending_n_m * (e5 - c * fy) / fz
        theta = np.stack([fx, fy, fz, np.zeros_like(fz), dy1, np.zeros_like(fz), dy2], axis=-1)
        # eps3, eps7 are affine in d_x1, d_x2: read value and slope off the forward model.
        theta_unit = theta.copy()
        theta_unit[..., 3] = 1.0
        theta_unit[..., 5] = 1.0
        both = model_strains(s, np.stack([theta, theta_unit], axis=-2))
        zero, unit = both[..., 0, :], both[..., 1, :]
        theta[..., 3] = (e3 - zero[..., 2]) / (unit[..., 2] - zero[..., 2])
        theta[..., 5] = (e7 - zero[..., 6]) / (unit[..., 6] - zero[..., 6])
    return theta, clamped, ambiguous


@dataclass(frozen=True)
class FullInverseEstimate:
    """Weighted least-squares estimate of theta with its uncertainty (arrays may be batched).

    ``theta`` (..., 7) in the order of :data:`PARAMETER_NAMES`; ``covariance`` (..., 7, 7) is
    (J' W J)^-1 from the gauge noise; ``normalised_residual`` is chi^2 / dof (about 1 when the
    readings are explained by the noise; dof = 1); ``finger_force_z_n`` (..., 2) are the two
    eq. 4.45 holding forces before the projection and ``force_z_mismatch_n`` their difference.
    """

    theta: np.ndarray
    covariance: np.ndarray
    residual_strain: np.ndarray
    chi2: np.ndarray
    dof: int
    finger_force_z_n: np.ndarray
    no_real_root: np.ndarray
    ambiguous: np.ndarray

    @property
    def stddev(self) -> np.ndarray:
        return np.sqrt(np.clip(np.diagonal(self.covariance, axis1=-2, axis2=-1), 0.0, None))

    @property
    def normalised_residual(self) -> np.ndarray:
        return self.chi2 / self.dof

    @property
    def force_n(self) -> np.ndarray:
        """(F_x, F_y, F_z) in finger 1's frame, (..., 3)."""
        return self.theta[..., 0:3]

    @property
    def locations_m(self) -> np.ndarray:
        """(d_x, d_y) of finger 1 and finger 2, (..., 2, 2)."""
        return parameters_to_contacts(self.theta)[1]

    @property
    def force_z_mismatch_n(self) -> np.ndarray:
        return self.finger_force_z_n[..., 0] - self.finger_force_z_n[..., 1]


def weighted_covariance(jacobian, strain_sigma) -> np.ndarray:
    """(J' W J)^-1 with W = diag(1 / sigma^2): the covariance of a least-squares estimate."""
    j = np.asarray(jacobian, dtype=float)
    sigma = np.asarray(strain_sigma, dtype=float)
    jw = j / sigma[..., :, None]
    information = np.swapaxes(jw, -1, -2) @ jw
    with np.errstate(invalid='ignore'):
        try:
            return np.linalg.inv(information)
        except np.linalg.LinAlgError:
            return np.linalg.pinv(information)


def gauss_newton_step(sections: BeamSections, strain, theta, strain_sigma) -> np.ndarray:
    """One weighted Gauss-Newton step from theta, residuals and Jacobian from the forward model."""
    sigma = strain_sigma_vector(strain_sigma)
    predicted, jacobian = model_strains_and_jacobian(sections, theta)
    jw = jacobian / sigma[:, None]
    rw = (np.asarray(strain, dtype=float) - predicted) / sigma
    jt = np.swapaxes(jw, -1, -2)
    step = np.linalg.solve(jt @ jw, (jt @ rw[..., None]))[..., 0]
    return np.asarray(theta, dtype=float) + step


def full_inverse(
    sections: BeamSections,
    strain,
    strain_sigma,
    face: FaceExtent | None = None,
    refine_iterations: int = 2,
) -> FullInverseEstimate:
    """Seven unknowns from eight strains, both fingers in contact (SPEC §6, general case).

    ``strain`` (..., 8) are gauges 1-8 after tare; ``strain_sigma`` the noise of each gauge
    (scalar or 8 values, already reduced if the strains were averaged); ``face`` selects
    between the two exact roots (:func:`closed_form_parameters`). The closed form after
    :func:`project_consistent` is the exact weighted least-squares estimate; where it had to
    clamp (no real root) ``refine_iterations`` Gauss-Newton steps through the forward model
    finish the fit.
    """
    sigma = strain_sigma_vector(strain_sigma)
    eps = np.asarray(strain, dtype=float)
    theta, clamped, ambiguous = closed_form_parameters(
        sections, project_consistent(eps, sigma), face
    )
    if refine_iterations > 0 and np.any(clamped & np.all(np.isfinite(theta), axis=-1)):
        rows = np.atleast_2d(theta).copy()
        select = np.atleast_1d(clamped) & np.all(np.isfinite(rows), axis=-1)
        refined, target = rows[select], np.atleast_2d(eps)[select]
        for _ in range(refine_iterations):
            refined = gauss_newton_step(sections, target, refined, sigma)
        rows[select] = refined
        theta = rows.reshape(theta.shape)
    predicted, jacobian = model_strains_and_jacobian(sections, theta)
    residual = eps - predicted
    chi2 = np.sum((residual / sigma) ** 2, axis=-1)
    return FullInverseEstimate(
        theta=theta,
        covariance=weighted_covariance(jacobian, sigma),
        residual_strain=residual,
        chi2=chi2,
        dof=STRAIN_COUNT - PARAMETER_COUNT,
        finger_force_z_n=finger_holding_forces_n(sections, eps),
        no_real_root=clamped,
        ambiguous=ambiguous,
    )
