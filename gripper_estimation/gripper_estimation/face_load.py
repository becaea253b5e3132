"""Slip warning: the load along the finger faces against the friction the grip gives (ROS-free).

A held object slides when the load along the faces passes mu (N_1 + N_2). The eight strains
cannot tell that load from a move of the contacts (SPEC §6: an outside pull along y is outside
the 7-unknown model, and the model fits it exactly with other contact points). They can
while the object is held still, because then its contact points do not move. So
:class:`FaceLoadTracker` locks the contact points (d_x, d_y) of both fingers once a grasp
has settled. From then on the strains are linear in the six force components at those
points (eqs 4.34-4.44): per finger F_x, F_y, F_z in its own frame. One least-squares product
per sample gives them, and with them

- the face load L = F_y1 + F_y2 (own frames, + towards the tips), counted from the lock; a
  tilt (F_y2 = -F_y1 in own frames) adds nothing to it, a pull (gravity, a drag) all;
- the friction use rho = |L| / (F_z1 + F_z2): the least friction coefficient that still
  holds the object.

Why this signal, and not the others a slip gives:

- a slide *reads as more load*: contacts moving by s along the faces raise the front gauges
  as a load F_z s / (S/A + d_z) would (about 0.37 N per mm at 10 N), in the direction of the
  slide, so rho rises whether the object is about to slide or already does;
- the rate of the load or of the apparent contact point separates nothing the level does not:
  a pull ramps as smoothly as a slow slide;
- the vibration of a slide (stick-slip at kHz) lies above the gauges' sample rate and
  the beams' quasi-static model.

The warning comes at ``warning_fraction`` of ``friction_coefficient``, the least friction
coefficient of the objects the gripper is to hold (SlipConfig). That is early enough to grip
harder before the object moves: once it slides, an object of 0.1 kg leaves a 3 cm face in
tens of milliseconds. The slip probability is P(rho > that level) under the estimate's
noise, the gauge noise over the window plus the zero drift since the lock (the drift is a
random walk per gauge; a long hold becomes less sure, never more alarmed).

What it cannot see: a load present before the lock (an object grasped hanging by its
weight) is read into the locked contact points and counts as none. A slide that stops
leaves its offset in L (3.7 % of rho per mm slid).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gripper_description.description import GAUGE_COUNT
from gripper_estimation.beam import BeamSections, gripper_strains
from gripper_estimation.windows import RunningWindow

# Own-frame force components per finger, in the order of the least-squares unknowns.
_FORCE_COMPONENTS = 3
_TANGENTIAL_Y, _NORMAL_Z = 1, 2


@dataclass(frozen=True)
class SlipConfig:
    """``friction_coefficient``: the least static friction coefficient of the objects to be
    held (rubber pads 0.6-1, metal on metal 0.15-0.4); ``warning_fraction``: the share of it
    at which the friction use counts as slip; ``min_probability``: how sure the estimate must
    be before ``slipping`` is reported; ``filter_samples``: the load's moving-average window
    at the sensor rate; ``min_normal_force_n``: below it no friction use is computed;
    ``lock_steady_fraction``: the contact points are locked once the holding force of the
    last readings is within this share of its mean over the location window (the grasp has
    settled: the locations then come from the force held, not from the first light touch)."""

    friction_coefficient: float = 0.3
    warning_fraction: float = 0.7
    min_probability: float = 0.95
    filter_samples: int = 50
    min_normal_force_n: float = 0.5
    lock_steady_fraction: float = 0.05

    def check(self) -> str | None:
        """Why this configuration is unusable, or None."""
        if not (math.isfinite(self.friction_coefficient) and
                0.0 < self.friction_coefficient <= 2.0):
            return f'slip friction_coefficient={self.friction_coefficient} must be in (0, 2]'
        if not (math.isfinite(self.warning_fraction) and 0.0 < self.warning_fraction <= 1.0):
            return f'slip warning_fraction={self.warning_fraction} must be in (0, 1]'
        if not (math.isfinite(self.min_probability) and 0.5 <= self.min_probability < 1.0):
            return f'slip min_probability={self.min_probability} must be in [0.5, 1)'
        if self.filter_samples < 1:
            return f'slip filter_samples={self.filter_samples} must be >= 1'
        if not (math.isfinite(self.min_normal_force_n) and self.min_normal_force_n > 0.0):
            return f'slip min_normal_force_n={self.min_normal_force_n} must be > 0'
        if not (math.isfinite(self.lock_steady_fraction) and
                0.0 < self.lock_steady_fraction <= 1.0):
            return f'slip lock_steady_fraction={self.lock_steady_fraction} must be in (0, 1]'
        return None

    @property
    def warning_level(self) -> float:
        """The friction use at which slip is warned."""
        return self.warning_fraction * self.friction_coefficient


@dataclass(frozen=True)
class SlipReport:
    """One sample's slip estimate; NaNs and no slip while nothing is locked."""

    tracking: bool
    face_load_n: float
    face_load_stddev_n: float
    friction_use: float
    slipping: bool
    probability: float

    @classmethod
    def none(cls) -> SlipReport:
        return cls(False, math.nan, math.nan, math.nan, False, 0.0)


def locked_force_rows(sections: BeamSections, locations_m) -> tuple[np.ndarray, np.ndarray]:
    """The rows that give L = F_y1 + F_y2 and N = F_z1 + F_z2 (own frames) from the eight
    strains, least squares over the six force components at the fixed contact points
    ``locations_m`` ((2, 2): (d_x, d_y) per finger, beam coordinates)."""
    locations = np.asarray(locations_m, dtype=float).reshape(2, 2)
    jacobian = np.empty((GAUGE_COUNT, 2 * _FORCE_COMPONENTS))
    for column in range(2 * _FORCE_COMPONENTS):
        unit = np.zeros((2, _FORCE_COMPONENTS))
        unit[divmod(column, _FORCE_COMPONENTS)] = 1.0
        jacobian[:, column] = gripper_strains(sections, unit, locations)   # linear in F
    solve = np.linalg.pinv(jacobian)
    load_row = solve[_TANGENTIAL_Y] + solve[_FORCE_COMPONENTS + _TANGENTIAL_Y]
    normal_row = solve[_NORMAL_Z] + solve[_FORCE_COMPONENTS + _NORMAL_Z]
    return load_row, normal_row


class FaceLoadTracker:
    """The face load and friction use of a held object (module docstring).

    :meth:`lock` when a grasp has settled (both fingers in contact, locations determined),
    then :meth:`update` with every sample's zeroed strains; :meth:`unlock` when a finger lets
    go or the zero changes."""

    def __init__(self, sections: BeamSections, config: SlipConfig, strain_sigma: float,
                 drift_per_sqrt_s: float) -> None:
        reason = config.check()
        if reason:
            raise ValueError(reason)
        self.sections = sections
        self.config = config
        self.strain_sigma = strain_sigma
        self.drift_per_sqrt_s = drift_per_sqrt_s
        self._window = RunningWindow(config.filter_samples, GAUGE_COUNT)
        self._rows: tuple[np.ndarray, np.ndarray] | None = None
        self._load_gain2 = 0.0           # |load row|^2: the load's variance per gauge variance
        self._load_at_lock_n = 0.0
        self._lock_s = 0.0
        self._lock_variance_n2 = 0.0     # the lock's own share of the load's variance

    @property
    def locked(self) -> bool:
        return self._rows is not None

    def lock(self, stamp_s: float, locations_m, strain_mean, samples: int) -> None:
        """Fix the contact points; the load is counted from ``strain_mean`` (the mean of
        ``samples`` zeroed readings at these points), taken as no load along the faces."""
        self._rows = locked_force_rows(self.sections, locations_m)
        load_row = self._rows[0]
        self._load_gain2 = float(load_row @ load_row)
        self._load_at_lock_n = float(load_row @ np.asarray(strain_mean, dtype=float))
        self._lock_variance_n2 = self._load_gain2 * self.strain_sigma ** 2 / max(samples, 1)
        self._lock_s = float(stamp_s)
        self._window.reset()

    def unlock(self) -> None:
        self._rows = None
        self._window.reset()

    def update(self, stamp_s: float, strain) -> SlipReport:
        """One sample of zeroed strains (gauges 1-8)."""
        if self._rows is None:
            return SlipReport.none()
        self._window.append(np.asarray(strain, dtype=float))
        mean = self._window.mean()
        load_row, normal_row = self._rows
        load_n = float(load_row @ mean) - self._load_at_lock_n
        normal_n = float(normal_row @ mean)
        drift_variance = self.drift_per_sqrt_s ** 2 * max(float(stamp_s) - self._lock_s, 0.0)
        per_gauge_variance = self.strain_sigma ** 2 / len(self._window) + drift_variance
        load_sd_n = math.sqrt(self._load_gain2 * per_gauge_variance + self._lock_variance_n2)
        if normal_n < self.config.min_normal_force_n:
            return SlipReport(True, load_n, load_sd_n, math.nan, False, 0.0)
        use = abs(load_n) / normal_n
        margin_sd = (use - self.config.warning_level) * normal_n / load_sd_n
        probability = 0.5 * math.erfc(-margin_sd / math.sqrt(2.0))
        return SlipReport(True, load_n, load_sd_n, use,
                          probability >= self.config.min_probability, probability)
