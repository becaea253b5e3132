"""Full inverse of the gauge model: seven contact unknowns from the eight strains (SPEC §6).

ROS-free. With both fingers in contact the unknowns are
theta = (F_x, F_y, F_z, d_x1, d_y1, d_x2, d_y2): one contact force F in finger 1's frame and
each finger's contact location. Both fingers' formulas take that F, finger 2's with s = -1
(the SPEC §6 ruling, :mod:`beam`); finger 2's own-frame force (F_x, -F_y, F_z)
(:func:`beam.finger2_force`) is what is reported for it and what
:func:`beam.gripper_strains` takes (:func:`parameters_to_contacts`), never a second flip.

Observability. The forward model (eqs 4.34-4.44, :func:`beam.gripper_strains`) satisfies one
linear identity for every theta: both fingers' eq. 4.45 give the same F_z,

    n . eps = (eps2 - eps1) - (eps6 - eps5) = 0,

so the eight strains carry at most seven independent numbers and the one redundant equation
is the consistency of the two holding forces. The weighted least-squares estimate is therefore
exact in closed form: project the strains onto n . eps = 0 with the gauge covariance Sigma,
eps' = eps - Sigma n (n . eps) / (n' Sigma n), then solve the seven remaining equations
exactly (:func:`closed_form_parameters`). The chi^2 of the fit (one degree of freedom) is
(n . eps)^2 / (n' Sigma n), i.e. the F_z disagreement of the two fingers in units of its
standard deviation; it is evaluated from the forward model's residual all the same.

Where the seven are not determined (a consequence of the ruling). F_y loads the two fingers'
front gauges with opposite signs, as a difference of contact heights does, and the side
gauges' 2 F_y / A with F_x's bending: at F_x = 0 and d_y1 = d_y2 (a proper, centred grasp)
the Jacobian has rank 6, with the null direction
d(F_x, F_y, d_y1, d_y2) = (-2 / (A K), 1, -c S / F_z, c S / F_z) (d_x following;
K = (d_y1 + d_y2 + 2 d14) / S, c = 1/A + d_z/S): F_y is seen there only at second order.
Elsewhere the side equations have two exact roots (:meth:`ContactSolver.tangential_roots`);
the face and the tangential prior choose between them.

Residuals and Jacobians come from the forward model only. The model is at most bilinear in
theta (F_z d_y, F_x d_y, F_z d_x), so central differences through :func:`beam.gripper_strains`
give its Jacobian exactly (up to rounding); the covariance is (J' W J)^-1 with W = Sigma^-1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from gripper_description.description import BeamParams
from gripper_estimation.beam import (
    BeamSections,
    finger2_force,
    finger_holding_forces_n,
    gripper_strains,
    holding_force_n,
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

    The algebra is :meth:`ContactSolver.tangential_roots` (derivation there): F_z from
    eq. 4.45, the lower gauges' m1 = F_z d_y1 / S + c F_y and m2 = F_z d_y2 / S - c F_y, then
    (F_x, F_y) from the two side gauges, a quadratic in F_x with two real roots that both fit
    the strains exactly, and d_x1, d_x2 from the 45-degree gauges. The seven unknowns are thus
    not unique everywhere (the report says they are): a root that puts a contact off the face
    (``face`` given) is rejected; between admissible roots the one with the smaller
    F_x^2 + F_y^2 is kept (the choice of the tangential prior, :class:`ContactSolver`: both
    fit exactly) and the result is flagged ambiguous.

    Returns theta (..., 7), a flag (...) that is True where the quadratic had no real root
    (the discriminant was clamped to zero; the strains lie outside the model's image) and a
    flag that is True where two distinct roots were admissible.
    NaN where F_z <= 0 (no contact: the locations are not defined).
    """
    eps = np.asarray(consistent_strain, dtype=float)
    solver = ContactSolver(sections, 1.0)
    columns = np.moveaxis(eps, -1, 0)
    with np.errstate(divide='ignore', invalid='ignore'):
        front = solver.front_fit(columns, 1.0)
        fz = np.where(front.force_z_n > 0.0, front.force_z_n, np.nan)
        m1, m2 = front.m1, front.m2
        small, large, clamped, double = solver.tangential_roots(
            fz, m1, m2, columns[3], columns[7])
        if face is not None:
            off = [
                face.distance_outside_y_m(solver.heights_m(fz, m1, m2, root[1])[0])
                + face.distance_outside_y_m(solver.heights_m(fz, m1, m2, root[1])[1])
                for root in (small, large)
            ]
        else:
            off = [np.zeros_like(fz), np.zeros_like(fz)]
        finite_large = np.isfinite(large[0]) & np.isfinite(large[1])
        take_large = finite_large & (
            (off[1] < off[0]) | ((off[1] == off[0]) & _smaller_tangential(large, small)))
        ambiguous = finite_large & (off[0] == off[1]) & ~clamped & ~double
        fx = np.where(take_large, large[0], small[0])
        fy = np.where(take_large, large[1], small[1])
        theta = np.stack(solver.parameters(fz, m1, m2, fx, fy, columns[2], columns[6]), axis=-1)
    return theta, clamped, ambiguous


# Floats or arrays -------------------------------------------------------------------------
# The solver's algebra is written once in + - * / and abs, which Python floats and numpy
# arrays share. The few steps that differ (sqrt, the element-wise choice between ML and MAP,
# stripping numpy scalars, the final broadcast) go through one of these two namespaces,
# chosen once per call by _arithmetic. Floats keep the per-sample path (the estimator's)
# free of numpy's per-operation overhead: the same algebra on numpy scalars takes about
# twice as long per sample, on a batch of one more than ten times as long.


class _FloatArithmetic:
    """One sample as Python floats."""

    sqrt = staticmethod(math.sqrt)
    native = staticmethod(float)

    @staticmethod
    def select(condition, if_true, if_false):
        return if_true if condition else if_false

    @staticmethod
    def shaped(values: tuple, like) -> tuple:
        return values


class _ArrayArithmetic:
    """A batch as numpy arrays, element by element."""

    sqrt = staticmethod(np.sqrt)

    @staticmethod
    def native(value):
        return value

    @staticmethod
    def select(condition, if_true, if_false):
        """np.where leaf by leaf through equally nested tuples (NamedTuples keep their type)."""
        if not isinstance(if_true, tuple):
            return np.where(condition, if_true, if_false)
        picked = [_ArrayArithmetic.select(condition, a, b)
                  for a, b in zip(if_true, if_false, strict=True)]
        return if_true._make(picked) if hasattr(if_true, '_make') else tuple(picked)

    @staticmethod
    def shaped(values: tuple, like) -> tuple:
        return tuple(np.broadcast_to(v, np.shape(like)) for v in values)


def _arithmetic(sample) -> type[_FloatArithmetic] | type[_ArrayArithmetic]:
    """Floats for a float sample (np.float64 included), arrays otherwise."""
    return _FloatArithmetic if isinstance(sample, float) else _ArrayArithmetic


# 2x2 algebra: general matrices as (a11, a12, a21, a22), symmetric ones as (s11, s12, s22) ----


def _reciprocal(x):
    """1 / x for floats and arrays alike, with an exact 0 read as 1e-300.

    A singular 2x2 occurs where the model is degenerate (F_x = 0 and d_y1 = d_y2 under the
    ruling, :class:`ContactSolver`): the float path must not raise there, and the huge
    result is read as an unbounded variance (:func:`_stddev`).
    """
    return 1.0 / (x + (x == 0.0) * 1e-300)


def _stddev(variance, arithmetic):
    """sqrt(|variance|), inf where it is NaN (inf - inf of an unbounded covariance)."""
    magnitude = abs(variance)
    return arithmetic.select(magnitude == magnitude, arithmetic.sqrt(magnitude), math.inf)


def _smaller_tangential(first: tuple, second: tuple):
    """True where F_x^2 + F_y^2 of ``first`` is smaller (NaN or inf in it: False)."""
    first_sq = first[0] * first[0] + first[1] * first[1]
    return first_sq < second[0] * second[0] + second[1] * second[1]


def _inverse_2x2(a: tuple) -> tuple:
    a11, a12, a21, a22 = a
    inv_det = _reciprocal(a11 * a22 - a12 * a21)
    return a22 * inv_det, -a12 * inv_det, -a21 * inv_det, a11 * inv_det


def _inverse_symmetric(s: tuple) -> tuple:
    s11, s12, s22 = s
    inv_det = _reciprocal(s11 * s22 - s12 * s12)
    return s22 * inv_det, -s12 * inv_det, s11 * inv_det


def _congruence(a: tuple, s: tuple) -> tuple:
    """A S A' (symmetric) for a general A and a symmetric S."""
    a11, a12, a21, a22 = a
    s11, s12, s22 = s
    return (
        a11 * a11 * s11 + 2.0 * a11 * a12 * s12 + a12 * a12 * s22,
        a11 * a21 * s11 + (a11 * a22 + a12 * a21) * s12 + a12 * a22 * s22,
        a21 * a21 * s11 + 2.0 * a21 * a22 * s12 + a22 * a22 * s22,
    )


# Intermediate results of ContactSolver -----------------------------------------------------


class FrontFit(NamedTuple):
    """:meth:`ContactSolver.front_fit`: the front gauges after the consistency projection.

    ``force_z_n`` F_z (eq. 4.45 of both fingers, inverse-variance mean); ``m1``, ``m2`` the
    lower gauges after the projection, m1 = F_z d_y1 / S + c F_y, m2 = F_z d_y2 / S - c F_y
    (:class:`ContactSolver`); ``chi2`` the projection's
    chi^2 (1 dof); ``finger_force_z_n`` each finger's own eq. 4.45 before the projection.
    """

    force_z_n: object
    m1: object
    m2: object
    chi2: object
    finger_force_z_n: tuple


class _SideQuadratic(NamedTuple):
    """w2 F_x^2 + w1 F_x - s = 0 from the side gauges (:meth:`ContactSolver.tangential_roots`)."""

    reach: object  # a1 + a2 = (d_y1 + d_y2 + 2 d14) / S
    difference: object  # t = eps4 - eps8
    small_fx: object  # the root of smaller |F_x|
    large_fx: object  # the other root
    clamped: object  # the discriminant was < 0 (no real root): both are the vertex -w1 / (2 w2)
    double: object  # the two roots coincide (to rounding)
    rho: float  # 1 / A

    def fy(self, fx):
        """F_y = A (t - F_x (a1 + a2)) / 2 for a root F_x."""
        return 0.5 * (self.difference - fx * self.reach) / self.rho

    def roots(self) -> tuple[tuple, tuple]:
        """(F_x, F_y) of the small root and of the large one."""
        return (self.small_fx, self.fy(self.small_fx)), (self.large_fx, self.fy(self.large_fx))


class _SideLinearisation(NamedTuple):
    """The side equations at one (F_x, F_y): :meth:`_SideGauges.at`."""

    residual: tuple  # (eps4 - g4, eps8 - g8)
    jacobian: tuple  # J = d(g4, g8) / d(F_x, F_y), general 2x2
    noise: tuple  # M = V + K C_f K', symmetric: the gauges' and the front fit's noise in g
    front_coupling: tuple  # K C_f: rows g4, g8 over (F_z, m1, m2)


class _Tangential(NamedTuple):
    """A tangential estimate (ML or MAP) and what the location covariances need from it."""

    force_n: tuple  # (F_x, F_y)
    covariance: tuple  # (var F_x, cov, var F_y)
    gain: tuple  # G = d(F_x, F_y) / d(eps4, eps8), general 2x2
    front_coupling: tuple  # K C_f where G was taken


class _SideGauges:
    """The side gauges' equations in (F_x, F_y) for one front fit (or a batch of them):

        g4 =  F_x (a1 - beta F_y) + rho F_y,   g8 = -F_x (a2 + beta F_y) - rho F_y,

    with a_i = m_i / F_z + d14 / S, beta = c / F_z, rho = 1 / A: the side-gauge rows of
    eqs 4.34-4.44 (SPEC §6, s = -1 on finger 2 with the same F) written in m_i
    (:class:`ContactSolver`).
    """

    __slots__ = ('eps', 'a', 'm', 'beta', 'rho', 'c', 'inv_fz', 'front_cov', 'variance')

    def __init__(self, solver: ContactSolver, front: FrontFit, front_cov, eps48, var48):
        fz = front.force_z_n
        self.eps, self.variance, self.front_cov = eps48, var48, front_cov
        self.a = (front.m1 / fz + solver.h, front.m2 / fz + solver.h)
        self.m = (front.m1, front.m2)
        self.beta, self.rho, self.c = solver.c / fz, solver.rho, solver.c
        self.inv_fz = 1.0 / fz

    def at(self, fx, fy) -> _SideLinearisation:
        """Residual, Jacobian J and noise M = V + K C_f K' at (F_x, F_y).

        J = [[a1 - beta F_y, rho - beta F_x], [-(a2 + beta F_y), -(rho + beta F_x)]], with
        det J = -(rho (d_y1 - d_y2) / S + beta F_x (a1 + a2)): singular at F_x = 0 and
        d_y1 = d_y2. K = d(g4, g8) / d(F_z, m1, m2), rows
        (-F_x (m1 - c F_y) / F_z^2, F_x / F_z, 0) and (F_x (m2 + c F_y) / F_z^2, 0, -F_x / F_z),
        carries the front fit's covariance C_f into the side equations;
        V = diag(var eps4, var eps8).
        """
        (e4, e8), (a1, a2), (m1, m2) = self.eps, self.a, self.m
        beta, rho, c, inv_fz = self.beta, self.rho, self.c, self.inv_fz
        czz, cz1, cz2, c11, c12, c22 = self.front_cov
        r4 = e4 - (fx * (a1 - beta * fy) + rho * fy)
        r8 = e8 + (fx * (a2 + beta * fy) + rho * fy)
        j11, j12 = a1 - beta * fy, rho - beta * fx
        j21, j22 = -(a2 + beta * fy), -(rho + beta * fx)
        k4z, k41 = -fx * (m1 - c * fy) * inv_fz * inv_fz, fx * inv_fz  # K, row g4 (no m2)
        k8z, k82 = fx * (m2 + c * fy) * inv_fz * inv_fz, -fx * inv_fz  # K, row g8 (no m1)
        kc4 = (k4z * czz + k41 * cz1, k4z * cz1 + k41 * c11, k4z * cz2 + k41 * c12)
        kc8 = (k8z * czz + k82 * cz2, k8z * cz1 + k82 * c12, k8z * cz2 + k82 * c22)
        m44 = self.variance[0] + kc4[0] * k4z + kc4[1] * k41
        m88 = self.variance[1] + kc8[0] * k8z + kc8[2] * k82
        m48 = kc4[0] * k8z + kc4[2] * k82
        return _SideLinearisation((r4, r8), (j11, j12, j21, j22), (m44, m48, m88), (kc4, kc8))


def _significance(side: _SideGauges, sqrt):
    """How far the side gauges are from what F_t = 0 predicts (zero), 2 dof:

        sqrt(eps4^2 / var eps4 + eps8^2 / var eps8).

    The likelihood-ratio statistic of F_t = 0 against the ML estimate, which fits the side
    gauges exactly (the front fit is the same under both, and at F_t = 0 it does not enter
    the side equations, K = 0; where the quadratic had no real root this slightly overstates
    it). To first order it is the ML F_t's Mahalanobis distance from zero, sqrt(F_t' C^-1 F_t);
    unlike that it does not inherit the ML's poor conditioning near F_x = 0, d_y1 = d_y2, where
    F_y is not observed at first order and a noise-driven ML F_t along the weak direction
    would be taken for a tilt.
    """
    e4, e8 = side.eps
    v4, v8 = side.variance
    return sqrt(e4 * e4 / v4 + e8 * e8 / v8)


def _cross_covariance(tangential: _Tangential) -> tuple[tuple, tuple]:
    """cov(F_x, (F_z, m1, m2)) and cov(F_y, (F_z, m1, m2)) = -G K C_f.

    The tangential estimate moves by G times the side residual, which moves by -K per unit of
    the front fit.
    """
    g11, g12, g21, g22 = tangential.gain
    kc4, kc8 = tangential.front_coupling
    cross_x = tuple(-(g11 * a + g12 * b) for a, b in zip(kc4, kc8, strict=True))
    cross_y = tuple(-(g21 * a + g22 * b) for a, b in zip(kc4, kc8, strict=True))
    return cross_x, cross_y


def _propagate(gradient: tuple, variances: tuple, covariances: tuple, independent=0.0):
    """g' C g for g = (g_z, g_m, g_t) over (F_z, m_i, F_t), plus an independent term.

    ``variances`` = (var F_z, var m_i, var F_t), ``covariances`` = (cov(F_z, m_i),
    cov(F_z, F_t), cov(m_i, F_t)); ``independent`` = g_e^2 var eps_e of a gauge that enters
    only here (the 45-degree gauge of d_x).
    """
    gz, gm, gt = gradient
    czz, cmm, ctt = variances
    czm, czt, cmt = covariances
    return (gz * gz * czz + gm * gm * cmm + gt * gt * ctt + independent
            + 2.0 * (gz * gm * czm + gz * gt * czt + gm * gt * cmt))


@dataclass(frozen=True)
class ContactSolution:
    """:meth:`ContactSolver.solve`: the contact, its standard deviations and the test.

    Every field is a float (one sample) or an array (batched). ``theta`` is the reported
    estimate (order :data:`PARAMETER_NAMES`): the maximum-likelihood (ML) estimate where the
    tangential force is significant, the MAP estimate under the tangential prior otherwise;
    ``stddev`` its posterior standard deviations. ``ml_tangential_n`` = (F_x, F_y) of the ML
    estimate and ``ml_tangential_covariance`` = (var F_x, cov, var F_y) of it;
    ``significance`` the side gauges' distance from F_t = 0 (:func:`_significance`, 2 dof);
    ``chi2`` the ML fit's chi^2 (1 dof: the two holding forces' disagreement).
    """

    theta: tuple
    stddev: tuple
    ml_tangential_n: tuple
    ml_tangential_covariance: tuple
    significance: object
    significant: object
    chi2: object
    no_real_root: object


class ContactSolver:
    """Closed-form ML and MAP inverse of eqs 4.34-4.44, both fingers touching (SPEC §6).

    Reparametrisation. Both fingers' formulas take the same F = (F_x, F_y, F_z), finger 2's
    with s = -1 (the SPEC §6 ruling, :mod:`beam`). With c = 1/A + d_z/S, q = 1/Q + d_z/T,
    m1 = F_z d_y1 / S + c F_y and m2 = F_z d_y2 / S - c F_y (s c F_y: opposite on the two
    fingers), the eight strains read

        front:  eps1 = m1, eps2 = m1 + F_z d12 / S, eps5 = m2, eps6 = m2 + F_z d12 / S
        side:   eps4 =   F_x (m1 / F_z + d14 / S - c F_y / F_z) + F_y / A
                eps8 = -[F_x (m2 / F_z + d14 / S + c F_y / F_z) + F_y / A]
        45 deg: eps3 = (m1 + F_z d13 / S - q F_x - F_z d_x1 / T) / 2
                eps7 = (m2 + F_z d13 / S + q F_x + F_z d_x2 / T) / 2

    (eps7 = [F_z (d_y2 + d13) / S - c F_y + q F_x + F_z d_x2 / T] / 2, the -c F_y taken into
    m2), so (F_z, m1, m2) are a linear weighted fit of the four front gauges (eq. 4.45 on both
    fingers, combined by inverse variance), (F_x, F_y) follow from the two side gauges given
    them, d_x1, d_x2 from the 45-degree gauges, and d_y1 = S (m1 - c F_y) / F_z,
    d_y2 = S (m2 + c F_y) / F_z. Those last relations are the weakness of the inverse: a
    wrong F_y moves the two d_y apart by 2 S c / F_z per newton (54 mm N / F_z), and the side
    gauges see F_y only as 2 F_y / A in eps4 - eps8, next to F_x's bending there, while
    eps4 + eps8 = F_x (d_y1 - d_y2) / S. At F_x = 0, d_y1 = d_y2 (a centred proper grasp)
    F_y is not observed at first order (the module docstring); near there the ML estimate
    is poorly conditioned and the MAP one carries the prior's information on F_y.

    Estimates. ML: the side equations solved exactly (of the two roots of a quadratic, see
    :meth:`tangential_roots`, the one with the smaller |F_t|). MAP: the side equations
    fitted under a gaussian prior F_x, F_y ~ N(0, ``tangential_prior_sigma_n``^2) (proper
    grasps dominate; inf = no prior) by Gauss-Newton from F_t = 0, weighted by the side
    gauges' noise plus the front fit's uncertainty propagated through them (no prior: the
    MAP is the ML). Decision: the tangential force is *significant* when the side gauges'
    Mahalanobis distance from what F_t = 0 predicts exceeds ``significance_k``
    (:func:`_significance`); then the ML estimate is reported (the prior would bias it),
    otherwise the MAP one (best conditioned: it borrows the prior's information on F_y, and
    so on d_y).

    Covariances are linear propagation through the closed forms (posterior H^-1 for the MAP
    tangential part), checked against (J' W J + P)^-1 of the forward model in the tests. All
    arithmetic works on floats (one sample, no numpy overhead) and on arrays (batched); the
    choice is made once per call (:func:`_arithmetic`).
    """

    def __init__(
        self,
        sections: BeamSections,
        strain_sigma,
        tangential_prior_sigma_n: float = math.inf,
        significance_k: float = 4.0,
    ) -> None:
        s = sections
        self.sections = s
        sigma = strain_sigma_vector(strain_sigma)
        self.variance = [float(v) for v in sigma * sigma]
        self.prior_precision = (
            0.0 if math.isinf(tangential_prior_sigma_n) else 1.0 / tangential_prior_sigma_n**2
        )
        self.significance_k = float(significance_k)
        self.c = 1.0 / s.axial_n + s.dz_m / s.bending_n_m
        self.q = 1.0 / s.shear_n + s.dz_m / s.torsion_n_m
        self.rho = 1.0 / s.axial_n
        self.h = s.d14_m / s.bending_n_m
        self.g13 = s.d13_m / s.bending_n_m
        v = self.variance
        lower_upper = (v[0] + v[1], v[4] + v[5])
        total = lower_upper[0] + lower_upper[1]
        self.weights = (lower_upper[1] / total, lower_upper[0] / total)
        self.gains = (v[0] / total, v[4] / total)
        self.mismatch_variance = total
        # Linear map eps -> (F_z, m1, m2) and its covariance at unit variance scale.
        k = s.bending_n_m / s.d12_m
        w1, w2 = self.weights
        g1, g5 = self.gains
        rows = np.array([
            [-k * w1, k * w1, 0, 0, -k * w2, k * w2, 0, 0],
            [1 - g1, g1, 0, 0, g1, -g1, 0, 0],
            [g5, -g5, 0, 0, 1 - g5, g5, 0, 0],
        ], dtype=float)
        self.front_map = rows
        front = rows @ np.diag(v) @ rows.T
        self.front_covariance = tuple(tuple(float(x) for x in row) for row in front)
        f = self.front_covariance  # its upper triangle, the order the solver unpacks
        self._front_upper = (f[0][0], f[0][1], f[0][2], f[1][1], f[1][2], f[2][2])

    # Pieces (also used by closed_form_parameters) ------------------------------------------

    def front_fit(self, eps, scale) -> FrontFit:
        """Projection onto the consistency constraint n . eps = 0 (:data:`CONSISTENCY_VECTOR`).

        F_z is the inverse-variance mean of the two fingers' eq. 4.45; m1 = eps1 + g1 (d1 - d2),
        m2 = eps5 - g5 (d1 - d2), with d_i the upper-minus-lower difference of finger i and
        g = variance of the lower gauge / var(d1 - d2); chi^2 = (d1 - d2)^2 / var(d1 - d2).
        ``eps`` is indexable by gauge (8 floats, or 8 arrays); ``scale`` multiplies the variances.
        """
        e1, e2, e5, e6 = eps[0], eps[1], eps[4], eps[5]
        native = _arithmetic(e1).native
        f1 = native(holding_force_n(self.sections, e1, e2))
        f2 = native(holding_force_n(self.sections, e5, e6))
        mismatch = (e2 - e1) - (e6 - e5)
        fz = self.weights[0] * f1 + self.weights[1] * f2
        m1 = e1 + self.gains[0] * mismatch
        m2 = e5 - self.gains[1] * mismatch
        chi2 = mismatch * mismatch / (self.mismatch_variance * scale)
        return FrontFit(fz, m1, m2, chi2, (f1, f2))

    def _side_quadratic(self, fz, m1, m2, e4, e8, arithmetic) -> _SideQuadratic:
        """The side gauges as a quadratic in F_x given (F_z, m1, m2) (:meth:`tangential_roots`)."""
        a1 = m1 / fz + self.h
        a2 = m2 / fz + self.h
        beta_a = self.c / (fz * self.rho)
        total, difference = e4 + e8, e4 - e8
        reach = a1 + a2
        quad = beta_a * reach
        lin = a1 - a2 - beta_a * difference
        disc = lin * lin + 4.0 * quad * total
        clamped = disc < 0.0
        root = arithmetic.sqrt(0.5 * (disc + abs(disc)))
        far = lin + root * (2.0 * (lin >= 0.0) - 1.0)  # |far| = |l| + sqrt(disc): no cancellation
        vertex = -lin * _reciprocal(2.0 * quad)
        small = arithmetic.select(clamped, vertex, 2.0 * total * _reciprocal(far))
        large = arithmetic.select(clamped, vertex, -far * _reciprocal(2.0 * quad))
        double = disc <= 1e-12 * (lin * lin + abs(4.0 * quad * total))
        return _SideQuadratic(reach, difference, small, large, clamped, double, self.rho)

    def tangential_roots(self, fz, m1, m2, e4, e8):
        """Both exact solutions (F_x, F_y) of the side gauges given (F_z, m1, m2) (arrays).

        With a_i = m_i / F_z + d14 / S, beta = c / F_z, rho = 1 / A, s = eps4 + eps8 and
        t = eps4 - eps8, the side rows of the class docstring read

            s = F_x (a1 - a2) - 2 beta F_x F_y,   t = F_x (a1 + a2) + 2 rho F_y

        (a1 + a2 = (d_y1 + d_y2 + 2 d14) / S whatever F_y). So F_y = A (t - F_x (a1 + a2)) / 2
        and w2 F_x^2 + w1 F_x - s = 0 with w2 = beta A (a1 + a2), w1 = a1 - a2 - beta A t.
        At the true contact w1 = (d_y1 - d_y2) / S - w2 F_x, and the two roots are the true F_x
        and F_x' = -(d_y1 - d_y2) / (S w2): the other exact solution has the contact height
        difference and F_x traded, (d_y1 - d_y2)' = -S w2 F_x, with
        F_y' = F_y + A (a1 + a2) F_x / 2 + F_z (d_y1 - d_y2) / (2 c S). Neither is the
        physical one everywhere (a proper grasp with unequal heights has F_x' small and
        F_y' = F_z (d_y1 - d_y2) / (2 c S)); the caller chooses. They coincide where
        d_y1 - d_y2 = -S w2 F_x, F_x = 0 with equal heights included. Computed without
        cancellation: small F_x = 2 s / (w1 + sgn(w1) sqrt(w1^2 + 4 w2 s)), large
        F_x = -(w1 + sgn(w1) sqrt(...)) / (2 w2).

        Returns (small root, large root, clamped, double): clamped where the discriminant was
        < 0 (both roots are then the vertex -w1 / (2 w2)), double where the roots coincide.
        """
        with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
            quadratic = self._side_quadratic(fz, m1, m2, e4, e8, _ArrayArithmetic)
            small, large = quadratic.roots()
        return small, large, quadratic.clamped, quadratic.double

    def heights_m(self, fz, m1, m2, fy):
        """d_y1 = S (m1 - c F_y) / F_z, d_y2 = S (m2 + c F_y) / F_z."""
        scale = self.sections.bending_n_m / fz
        return scale * (m1 - self.c * fy), scale * (m2 + self.c * fy)

    def parameters(self, fz, m1, m2, fx, fy, e3, e7):
        """theta from the reduced unknowns and the 45-degree gauges (see the class docstring)."""
        dy1, dy2 = self.heights_m(fz, m1, m2, fy)
        arm = self.sections.torsion_n_m / fz
        dx1 = arm * (m1 + fz * self.g13 - fx * self.q - 2.0 * e3)
        dx2 = arm * (2.0 * e7 - m2 - fz * self.g13 - fx * self.q)
        return fx, fy, fz, dx1, dy1, dx2, dy2

    # The estimate --------------------------------------------------------------------------

    def solve(self, eps, scale=1.0, map_iterations: int = 3) -> ContactSolution:
        """Estimate from eight strains: a sequence of 8 floats, or an array (..., 8).

        ``scale`` multiplies every gauge variance (1 / window length for averaged strains).
        F_z must be > 0 (the caller checks contact first; batched rows with F_z <= 0 give NaN).

        Steps: the front fit, i.e. F_z (eq. 4.45) and the projection onto n . eps = 0
        (:meth:`front_fit`); the ML tangential force from the side gauges and its significance
        (:meth:`_ml_tangential`, :func:`_significance`); the MAP one under the prior
        (:meth:`_map_tangential`); the choice between them; d_x, d_y from the closed forms
        (:meth:`parameters`) and all standard deviations (:meth:`_location_variances`).
        Where the ML's Jacobian is singular (a double root, or the vertex of a quadratic with
        no real root) its covariance is unbounded: inf standard deviations.
        """
        eps = np.moveaxis(eps, -1, 0) if isinstance(eps, np.ndarray) else eps
        arithmetic = _arithmetic(eps[0])
        if arithmetic is _ArrayArithmetic:  # floats overflow to inf silently; arrays warn
            with np.errstate(over='ignore', invalid='ignore', divide='ignore'):
                return self._solve(eps, scale, map_iterations, arithmetic)
        return self._solve(eps, scale, map_iterations, arithmetic)

    def _solve(self, eps, scale, map_iterations: int, arithmetic) -> ContactSolution:
        """:meth:`solve` on gauge-indexed strains with the arithmetic chosen."""
        front = self.front_fit(eps, scale)
        front_cov = tuple(x * scale for x in self._front_upper)
        variance = [v * scale for v in self.variance]
        side = _SideGauges(self, front, front_cov, (eps[3], eps[7]), (variance[3], variance[7]))
        ml, _, clamped = self._ml_tangential(front, side, eps, arithmetic)
        significance = _significance(side, arithmetic.sqrt)
        significant = significance > self.significance_k
        if self.prior_precision == 0.0:  # no prior: the MAP is the ML
            estimate = ml
        else:
            estimate = arithmetic.select(
                significant, ml, self._map_tangential(side, front.force_z_n, map_iterations)
            )
        theta = self.parameters(
            front.force_z_n, front.m1, front.m2, *estimate.force_n, eps[2], eps[6]
        )
        variances = self._location_variances(front, front_cov, estimate, theta,
                                             (variance[2], variance[6]))
        cxx, _, cyy = estimate.covariance
        stddev = tuple(_stddev(v, arithmetic) for v in (cxx, cyy, front_cov[0], *variances))
        return ContactSolution(
            theta=theta,
            stddev=arithmetic.shaped(stddev, front.force_z_n),
            ml_tangential_n=ml.force_n,
            ml_tangential_covariance=ml.covariance,
            significance=significance,
            significant=significant,
            chi2=front.chi2,
            no_real_root=clamped,
        )

    def _ml_tangential(self, front: FrontFit, side: _SideGauges, eps, arithmetic):
        """ML (F_x, F_y): the side equations solved exactly, C = J^-1 M J^-T.

        Of the two exact roots (:meth:`tangential_roots`) the one with the smaller
        F_x^2 + F_y^2, the tangential prior's choice between equal likelihoods. Returns the
        estimate, the side equations linearised there, and the no-real-root flag.
        """
        fz, m1, m2 = front.force_z_n, front.m1, front.m2
        quadratic = self._side_quadratic(fz, m1, m2, eps[3], eps[7], arithmetic)
        small, large = quadratic.roots()
        fx, fy = arithmetic.select(_smaller_tangential(large, small), large, small)
        at = side.at(fx, fy)
        gain = _inverse_2x2(at.jacobian)
        estimate = _Tangential((fx, fy), _congruence(gain, at.noise), gain, at.front_coupling)
        return estimate, at, quadratic.clamped

    def _map_tangential(self, side: _SideGauges, fz, iterations: int) -> _Tangential:
        """MAP (F_x, F_y) under the prior N(0, sigma_t^2 I): Gauss-Newton from F_t = 0.

        Minimises r' W r + p |F_t|^2 over the side residuals r, W = M^-1, p = 1 / sigma_t^2.
        Posterior covariance H^-1 with H = J' W J + p I, and the estimate's gain on the side
        gauges H^-1 J' W, both at the last linearisation point.
        """
        fx, fy = 0.0 * fz, 0.0 * fz
        for _ in range(max(iterations, 1)):
            at = side.at(fx, fy)
            jtw, hessian, (fx, fy) = self._gauss_newton_step(at, fx, fy)
        covariance = _inverse_symmetric(hessian)
        xx, xy, yy = covariance
        a11, a12, a21, a22 = jtw
        gain = (xx * a11 + xy * a21, xx * a12 + xy * a22, xy * a11 + yy * a21, xy * a12 + yy * a22)
        return _Tangential((fx, fy), covariance, gain, at.front_coupling)

    def _gauss_newton_step(self, at: _SideLinearisation, fx, fy):
        """F_t += H^-1 (J' W r - p F_t) with H = J' W J + p I. Returns J' W, H and the new F_t."""
        p = self.prior_precision
        r4, r8 = at.residual
        j11, j12, j21, j22 = at.jacobian
        w44, w48, w88 = _inverse_symmetric(at.noise)
        a11 = j11 * w44 + j21 * w48  # A = J' W
        a12 = j11 * w48 + j21 * w88
        a21 = j12 * w44 + j22 * w48
        a22 = j12 * w48 + j22 * w88
        h11 = a11 * j11 + a12 * j21 + p  # H = A J + p I
        h12 = a11 * j12 + a12 * j22
        h22 = a21 * j12 + a22 * j22 + p
        g1 = a11 * r4 + a12 * r8 - p * fx  # A r - p F_t
        g2 = a21 * r4 + a22 * r8 - p * fy
        inv_det = _reciprocal(h11 * h22 - h12 * h12)  # H singular: no prior, degenerate point
        fx = fx + (h22 * g1 - h12 * g2) * inv_det
        fy = fy + (h11 * g2 - h12 * g1) * inv_det
        return (a11, a12, a21, a22), (h11, h12, h22), (fx, fy)

    def _location_variances(self, front: FrontFit, front_cov, estimate: _Tangential, theta,
                            var37) -> tuple:
        """var d_x1, d_y1, d_x2, d_y2 by linear propagation through the closed forms:

            d_y1 = S (m1 - c F_y) / F_z, d_y2 = S (m2 + c F_y) / F_z over (F_z, m_i, F_y)
            d_x1 = T (m1 + F_z d13 / S - q F_x - 2 eps3) / F_z    over (F_z, m1, F_x; eps3)
            d_x2 = T (2 eps7 - m2 - F_z d13 / S - q F_x) / F_z    over (F_z, m2, F_x; eps7)

        with the front fit's covariance C_f, the tangential covariance and cov(F_t, C_f) from
        :func:`_cross_covariance`.
        """
        inv_fz = 1.0 / front.force_z_n
        czz, cz1, cz2, c11, c12, c22 = front_cov
        cxx, _, cyy = estimate.covariance
        cross_x, cross_y = _cross_covariance(estimate)
        _, _, _, dx1, dy1, dx2, dy2 = theta
        s_fz = self.sections.bending_n_m * inv_fz
        t_fz = self.sections.torsion_n_m * inv_fz
        offset = self.sections.torsion_n_m * self.g13
        gy, gx, g3 = -(self.c * s_fz), -self.q * t_fz, -2.0 * t_fz
        return (
            _propagate(((-dx1 + offset) * inv_fz, t_fz, gx), (czz, c11, cxx),
                       (cz1, cross_x[0], cross_x[1]), g3 * g3 * var37[0]),
            _propagate((-dy1 * inv_fz, s_fz, gy), (czz, c11, cyy), (cz1, cross_y[0], cross_y[1])),
            _propagate(((-dx2 - offset) * inv_fz, -t_fz, gx), (czz, c22, cxx),
                       (cz2, cross_x[0], cross_x[2]), g3 * g3 * var37[1]),
            _propagate((-dy2 * inv_fz, s_fz, -gy), (czz, c22, cyy), (cz2, cross_y[0], cross_y[2])),
        )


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
    step = (np.linalg.pinv(jt @ jw) @ (jt @ rw[..., None]))[..., 0]  # pinv: degenerate rows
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
