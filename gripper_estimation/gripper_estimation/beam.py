"""Finger beam mechanics: the eight gauge strains from the contact, and closed-form inverses.

ROS-free. This module is the estimator's and the controller's one implementation of the
equations of SPEC §6 (report §4.1): the estimator inverts :func:`gripper_strains`, and the
controller's holding force is :func:`holding_force_n` (eq. 4.45). The simulator's gauges are
its own (gripper_sim.gauges, from the beam's stresses): a world built from these equations
would prove nothing about real gauges.

Conventions. Each finger carries an equivalent point force at (d_x, d_y): F_z is the holding
force, normal to the face; d_y is measured along the beam from the finger's lower front gauge,
d_x is the horizontal offset (the torsion arm). Gauges are indexed 0-7 here for gauges 1-8 of
the report.

Sign convention (the ruling of SPEC §6). The formulas of :func:`finger_strains` take ONE set of
force variables, F = (F_x, F_y, F_z), the force on finger 1 in finger 1's frame, for both
fingers; finger 2's formulas are the same F with s = -1 (s = +1 for finger 1). The one flip
between the fingers is that s, and only s. Finger 2's force in its own frame is
(F_x, -F_y, F_z) (:func:`finger2_force`): that is what callers pass to
:func:`gripper_strains` and what the estimator reports for finger 2, and
:func:`gripper_strains` turns it back into F exactly once before applying s = -1. So F_y
enters gauges 1, 2 with +F_y (1/A + d_z/S) and gauges 5, 6 with -F_y (1/A + d_z/S), and the
side gauges 4, 8 with +F_y / A and -F_y / A.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from gripper_description.description import BeamParams

GAUGES_PER_FINGER = 4
FINGER_SIGNS = (1.0, -1.0)
# Index of each gauge within its finger's block of four (report order 1-4 and 5-8).
LOWER, UPPER, DIAGONAL, SIDE = 0, 1, 2, 3


@dataclass(frozen=True)
class BeamSections:
    """Section moduli of the rectangular finger beam (SPEC §6, eqs 4.30-4.33).

    S = b a^2 E / 6 (bending), A = a b E (axial), T = 0.235 b a^2 G (torsion),
    Q = 2 a b G / 3 (shear from non-uniform bending); all in newtons (times metres for S, T).
    """

    bending_n_m: float
    axial_n: float
    torsion_n_m: float
    shear_n: float
    d12_m: float
    d13_m: float
    d14_m: float
    dz_m: float

    @classmethod
    def from_params(cls, beam: BeamParams) -> BeamSections:
        a, b = beam.width_m, beam.depth_m
        e, g = beam.youngs_modulus_pa, beam.shear_modulus_pa
        return cls(
            bending_n_m=b * a * a * e / 6.0,
            axial_n=a * b * e,
            torsion_n_m=0.235 * b * a * a * g,
            shear_n=2.0 * a * b * g / 3.0,
            d12_m=beam.gauge_spacing_12_m,
            d13_m=beam.gauge_spacing_13_m,
            d14_m=beam.gauge_spacing_14_m,
            dz_m=beam.contact_plane_offset_m,
        )


def finger_strains(sections: BeamSections, force_n, location_m, sign: float) -> np.ndarray:
    """Strains of one finger's four gauges (eqs 4.34-4.44).

    ``force_n`` is F = (F_x, F_y, F_z), the force on finger 1 in finger 1's frame, for either
    finger (module docstring: not finger 2's own-frame force); ``sign`` is that finger's s;
    ``location_m`` is the finger's (d_x, d_y). Both may carry leading batch dimensions. With
    S, A, T, Q of :class:`BeamSections`::

        eps_lower = F_z d_y / S           + s F_y (1/A + d_z/S)
        eps_upper = F_z (d_y + d12) / S   + s F_y (1/A + d_z/S)
        eps_side  = s [F_x (d_y + d14) / S + F_y / A]
        eps_45    = 1/2 [F_z (d_y + d13) / S + s F_y (1/A + d_z/S)
                         - s (F_x / Q + (F_z d_x + F_x d_z) / T)]
    """
    force = np.asarray(force_n, dtype=float)
    location = np.asarray(location_m, dtype=float)
    fx, fy, fz = force[..., 0], force[..., 1], force[..., 2]
    dx, dy = location[..., 0], location[..., 1]
    s = sections
    tangential = sign * fy * (1.0 / s.axial_n + s.dz_m / s.bending_n_m)
    lower = fz * dy / s.bending_n_m + tangential
    upper = fz * (dy + s.d12_m) / s.bending_n_m + tangential
    side = sign * (fx * (dy + s.d14_m) / s.bending_n_m + fy / s.axial_n)
    diagonal = 0.5 * (fz * (dy + s.d13_m) / s.bending_n_m + tangential
                      - sign * (fx / s.shear_n + (fz * dx + fx * s.dz_m) / s.torsion_n_m))
    return np.stack([lower, upper, diagonal, side], axis=-1)


def finger2_force(force_finger1_n) -> np.ndarray:
    """The force finger 2 sees in its own frame when finger 1 sees (F_x, F_y, F_z).

    (F_x, -F_y, F_z). The map is its own inverse: applied to finger 2's own-frame force it
    gives back F, the force the formulas of :func:`finger_strains` take.
    """
    force = np.array(force_finger1_n, dtype=float)
    force[..., 1] *= -1.0
    return force


def gripper_strains(sections: BeamSections, forces_n, locations_m) -> np.ndarray:
    """The eight strains, gauges 1-8, from each finger's force (own frame) and location.

    ``forces_n`` and ``locations_m`` have shape (..., 2, 3) and (..., 2, 2): index 0 is
    finger 1, index 1 finger 2. A finger out of contact has zero force. Finger 2's own-frame
    force is turned back into F (F_y -> -F_y, once) before its s = -1 formulas.
    """
    forces = np.asarray(forces_n, dtype=float)
    locations = np.asarray(locations_m, dtype=float)
    common = (forces[..., 0, :], finger2_force(forces[..., 1, :]))
    return np.concatenate([
        finger_strains(sections, common[i], locations[..., i, :], FINGER_SIGNS[i])
        for i in range(2)], axis=-1)


def holding_force_n(sections: BeamSections, strain_lower, strain_upper):
    """Eq. 4.45: F_z = S (eps2 - eps1) / d12 (also = S (eps6 - eps5) / d12 for finger 2).

    The tangential terms of the two front gauges are equal and cancel, so this holds for any
    F_x, F_y and contact location.
    """
    difference = np.asarray(strain_upper) - np.asarray(strain_lower)
    return sections.bending_n_m * difference / sections.d12_m


def finger_holding_forces_n(sections: BeamSections, strain) -> np.ndarray:
    """Eq. 4.45 for both fingers from the eight strains (shape (..., 8)) -> shape (..., 2).

    One product with :func:`holding_force_matrix` (eq. 4.45 is linear in the strains): the
    estimator and the controller call it on every sample, and the eight-element slicing it
    replaced cost 28 us a call."""
    return np.asarray(strain, dtype=float) @ holding_force_matrix(sections).T


@functools.lru_cache(maxsize=8)
def holding_force_matrix(sections: BeamSections) -> np.ndarray:
    """The (2, 8) matrix of eq. 4.45: row i gives finger i + 1's F_z from gauges 1-8, built
    from :func:`holding_force_n` itself (read-only)."""
    matrix = np.zeros((2, 8))
    unit = np.eye(8)
    for i in range(2):
        matrix[i] = holding_force_n(sections, unit[4 * i + LOWER], unit[4 * i + UPPER])
    matrix.setflags(write=False)
    return matrix


def decoupled_location_m(sections: BeamSections, finger_strain, sign: float):
    """Eqs 5.49-5.51: (d_x, d_y) of one finger when F_x = F_y = 0.

    d_y = d12 eps1 / (eps2 - eps1)
    d_x = s 1.41 G (eps1 (d12 - d13) + d13 eps2 - 2 d12 eps3) / (E (eps2 - eps1))

    where 1.41 G / E = T / S exactly (S / T = E / (6 * 0.235 G)); the factor s makes it hold
    for finger 2 too. Returns an array (..., 2) of (d_x, d_y); NaN where eps2 = eps1.
    """
    eps = np.asarray(finger_strain, dtype=float)
    e1, e2, e3 = eps[..., LOWER], eps[..., UPPER], eps[..., DIAGONAL]
    s = sections
    with np.errstate(divide='ignore', invalid='ignore'):
        difference = np.where(e2 - e1 == 0.0, np.nan, e2 - e1)
        dy = s.d12_m * e1 / difference
        dx = sign * (s.torsion_n_m / s.bending_n_m) * (
            e1 * (s.d12_m - s.d13_m) + s.d13_m * e2 - 2.0 * s.d12_m * e3) / difference
    return np.stack([dx, dy], axis=-1)
