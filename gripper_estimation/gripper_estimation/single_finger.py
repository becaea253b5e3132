"""One finger's contact from its own four gauges, assuming no tangential force (SPEC §6).

ROS-free. What one finger's gauges determine without the other finger:

- F_z by eq. 4.45, ``F_z = S (eps2 - eps1) / d12``, for any tangential force and location;
- (d_x, d_y) only if F_x = F_y = 0 is *assumed* (eqs 5.49-5.51,
  :func:`beam.decoupled_location_m`). That assumption is not checked by the lower three gauges;
  the side gauge, which reads s [F_x (d_y + d14) / S + F_y / A] and so reads zero under it, is
  the one redundant equation: its chi^2 (one degree of freedom) is the residual.

The same estimate on both fingers is the report's decoupled method ("decoupled"): valid when
the grasp is proper (F_x = F_y = 0), and it then needs no common F_z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripper_estimation.beam import (
    FINGER_SIGNS,
    GAUGES_PER_FINGER,
    LOWER,
    SIDE,
    UPPER,
    BeamSections,
    decoupled_location_m,
    finger_strains,
    holding_force_n,
)
from gripper_estimation.inverse import strain_sigma_vector, weighted_covariance

# Central-difference steps for (F_z, d_x, d_y); exact for the bilinear model.
_STEPS = np.array([1.0, 1e-3, 1e-3])


@dataclass(frozen=True)
class SingleFingerEstimate:
    """One finger: F_z (eq. 4.45) and the location assuming F_x = F_y = 0.

    ``location_m`` is (d_x, d_y) in beam coordinates; the stddevs are from the gauge noise
    (for the location under the assumption). ``chi2`` is the side gauge's misfit (dof 1).
    """

    finger: int
    force_z_n: float
    force_z_stddev_n: float
    location_m: np.ndarray
    location_stddev_m: np.ndarray
    chi2: float
    dof: int = 1

    @property
    def normalised_residual(self) -> float:
        return self.chi2 / self.dof


def finger_block(strain, finger: int) -> np.ndarray:
    """The four strains of ``finger`` (0 or 1) out of the eight (..., 8) -> (..., 4)."""
    start = GAUGES_PER_FINGER * finger
    return np.asarray(strain, dtype=float)[..., start : start + GAUGES_PER_FINGER]


def single_finger_estimate(
    sections: BeamSections, strain, finger: int, strain_sigma
) -> SingleFingerEstimate:
    """Estimate the contact on ``finger`` from its gauges alone (one sample, strain (8,))."""
    sigma = finger_block(strain_sigma_vector(strain_sigma), finger)
    eps = finger_block(strain, finger)
    sign = FINGER_SIGNS[finger]
    fz = float(holding_force_n(sections, eps[LOWER], eps[UPPER]))
    fz_sigma = sections.bending_n_m / sections.d12_m * float(np.hypot(sigma[LOWER], sigma[UPPER]))
    location = decoupled_location_m(sections, eps, sign)
    side = float((eps[SIDE] / sigma[SIDE]) ** 2)
    if not (fz > 0.0 and np.all(np.isfinite(location))):
        return SingleFingerEstimate(finger, fz, fz_sigma, np.zeros(2), np.full(2, np.inf), side)
    # Covariance of (F_z, d_x, d_y) from the forward model's Jacobian, F_x = F_y = 0.
    point = np.array([fz, location[0], location[1]])
    points = point + np.concatenate([np.diag(_STEPS), -np.diag(_STEPS)])
    forces = np.column_stack([np.zeros((6, 2)), points[:, 0]])
    strains = finger_strains(sections, forces, points[:, 1:], sign)
    jacobian = ((strains[:3] - strains[3:]) / (2.0 * _STEPS[:, None])).T
    rows = [LOWER, UPPER, 2]  # the side gauge does not depend on (F_z, d_x, d_y) here
    covariance = weighted_covariance(jacobian[rows], sigma[rows])
    stddev = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    return SingleFingerEstimate(finger, fz, fz_sigma, location, stddev[1:], side)


def decoupled_estimates(
    sections: BeamSections, strain, strain_sigma
) -> tuple[SingleFingerEstimate, SingleFingerEstimate]:
    """The report's decoupled inverse (eqs 4.45, 5.49-5.51) on both fingers, F_x = F_y = 0."""
    return (
        single_finger_estimate(sections, strain, 0, strain_sigma),
        single_finger_estimate(sections, strain, 1, strain_sigma),
    )
