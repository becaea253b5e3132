"""ContactEstimator: the combining core behind the contact_estimator node (ROS-free).

Per sample: validate the eight strains (NaN/inf, saturated, stuck gauge), subtract the tare
offsets, average over a short window at the sensor rate, detect contact per finger on F_z
(eq. 4.45) with hysteresis, then estimate by ``method``:

- "model": both fingers touching, the full inverse of eqs 4.34-4.44 (:mod:`inverse`);
- "decoupled": eqs 4.45 and 5.49-5.51 per finger, F_x = F_y = 0 assumed (:mod:`single_finger`);
- "nn": the trained one-hidden-layer network (:mod:`neural`).

One finger touching: that finger's F_z (eq. 4.45) and, under the assumption F_x = F_y = 0,
its location, marked ``location_valid=False`` and ``location_assumed=True``. The grasp is
classified by :mod:`grasp`; zero drift is tracked out of contact by :mod:`tare`.
Locations are reported face-centred: x = d_x, y = d_y - face_centre_y_m.
"""

from __future__ import annotations

import math
import pathlib
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from gripper_driver.description import GripperDescription
from gripper_estimation.beam import BeamSections, finger2_force, finger_holding_forces_n
from gripper_estimation.contact_detection import ContactDetectionConfig, ContactDetector
from gripper_estimation.grasp import FingerContactView, GraspClass, GraspConfig, classify_grasp
from gripper_estimation.inverse import FaceExtent, full_inverse
from gripper_estimation.neural import DEFAULT_MODEL_FILE, OneHiddenLayerNetwork
from gripper_estimation.single_finger import single_finger_estimate
from gripper_estimation.tare import TareConfig, ZeroTracker

METHODS = ('model', 'decoupled', 'nn')
STRAIN_CHANNELS = 8


@dataclass(frozen=True)
class ValidityConfig:
    """Input checks: |strain| >= ``saturation_strain`` is saturated (None: only explicit
    flags); a gauge reading exactly the same value for ``stuck_samples`` samples while
    another varies is stuck; a normalised residual above ``residual_limit`` is not explained
    by the model (gauge fault, misalignment or a load the model lacks)."""

    saturation_strain: float | None = None
    stuck_samples: int = 50
    residual_limit: float = 25.0


@dataclass(frozen=True)
class ContactEstimatorConfig:
    """Everything the estimator needs; units in the names.

    ``strain_sigma``: gauge noise per sample (strain; the simulator's default is 0.2e-6);
    ``filter_samples``: moving-average window at the sensor rate (1 = no filtering);
    ``location_min_force_n`` / ``location_max_stddev_m``: below / above them a location is
    reported but not valid; ``model_file``: network for method "nn".
    """

    method: str = 'model'
    strain_sigma: float = 0.2e-6
    filter_samples: int = 10
    contact: ContactDetectionConfig = field(default_factory=ContactDetectionConfig)
    grasp: GraspConfig = field(default_factory=GraspConfig)
    tare: TareConfig = field(default_factory=TareConfig)
    validity: ValidityConfig = field(default_factory=ValidityConfig)
    location_min_force_n: float = 1.0
    location_max_stddev_m: float = 0.002
    model_file: pathlib.Path = DEFAULT_MODEL_FILE

    def check(self) -> str | None:
        """Why this configuration is unusable (naming the field and bound), or None."""
        if self.method not in METHODS:
            return f'method={self.method!r} must be one of {", ".join(METHODS)}'
        if not (math.isfinite(self.strain_sigma) and self.strain_sigma > 0.0):
            return f'strain_sigma={self.strain_sigma} must be > 0'
        if self.filter_samples < 1:
            return f'filter_samples={self.filter_samples} must be >= 1'
        if self.validity.stuck_samples < 2:
            return f'validity.stuck_samples={self.validity.stuck_samples} must be >= 2'
        for part in (self.contact, self.grasp, self.tare):
            reason = part.check()
            if reason:
                return reason
        return None


@dataclass(frozen=True)
class FingerResult:
    """One finger, in its own frame. ``location_m`` is (x, y) with (0, 0) the face centre.

    Undetermined components are 0 with an infinite stddev and the matching flag False.
    """

    in_contact: bool
    force_n: np.ndarray
    force_stddev_n: np.ndarray
    location_m: np.ndarray
    location_stddev_m: np.ndarray
    tangential_valid: bool
    location_valid: bool
    location_assumed: bool = False


@dataclass(frozen=True)
class ContactResult:
    """The estimate for one sample (fields map one to one onto gripper_msgs/ContactEstimate)."""

    stamp_s: float
    fingers: tuple[FingerResult, FingerResult]
    holding_force_n: float
    holding_force_stddev_n: float
    grasp: GraspClass
    grasp_detail: str
    method: str
    valid: bool
    invalid_reason: str
    residual: float


@dataclass(frozen=True)
class EstimatorDiagnostics:
    """Rate-independent figures for /diagnostics."""

    residual: float
    drift: np.ndarray
    offsets: np.ndarray
    force_z_mismatch_n: float
    samples: int
    invalid_samples: int
    last_invalid_reason: str
    tare_stamp_s: float | None


def _finger(in_contact, force, force_sd, location, location_sd, tangential, valid, assumed=False):
    return FingerResult(
        bool(in_contact),
        np.asarray(force, dtype=float),
        np.asarray(force_sd, dtype=float),
        np.asarray(location, dtype=float),
        np.asarray(location_sd, dtype=float),
        bool(tangential),
        bool(valid),
        bool(assumed),
    )


_NO_LOCATION = (np.zeros(2), np.full(2, np.inf))


class ContactEstimator:
    """Feed every sensor sample to :meth:`update`; call :meth:`tare` on request."""

    def __init__(
        self,
        config: ContactEstimatorConfig | None = None,
        description: GripperDescription | None = None,
    ) -> None:
        self.config = config or ContactEstimatorConfig()
        reason = self.config.check()
        if reason:
            raise ValueError(reason)
        description = description or GripperDescription.default()
        self.sections = BeamSections.from_params(description.beam)
        self.face = FaceExtent.from_params(description.beam)
        self.network = (
            OneHiddenLayerNetwork.load(self.config.model_file)
            if self.config.method == 'nn'
            else None
        )
        self.detector = ContactDetector(self.config.contact)
        self.zero = ZeroTracker(self.config.tare)
        self._window: deque[np.ndarray] = deque(maxlen=self.config.filter_samples)
        self._window_sum = np.zeros(STRAIN_CHANNELS)
        self._window_updates = 0
        self._previous: np.ndarray | None = None
        self._same_count = np.zeros(STRAIN_CHANNELS, dtype=int)
        self._last_result: ContactResult | None = None
        self._stamp_s = 0.0
        self._samples = 0
        self._invalid_samples = 0
        self._last_invalid_reason = ''
        self._residual = 0.0
        self._mismatch_n = 0.0

    # Input checks ------------------------------------------------------------------------

    def _check_input(self, raw: np.ndarray, saturated) -> str | None:
        if raw.shape != (STRAIN_CHANNELS,):
            return f'expected {STRAIN_CHANNELS} strains, got shape {raw.shape}'
        bad = np.nonzero(~np.isfinite(raw))[0]
        if bad.size:
            return ', '.join(f'gauge {i + 1} reads {raw[i]}' for i in bad)
        flags = np.zeros(STRAIN_CHANNELS, dtype=bool)
        if saturated is not None:
            flags |= np.asarray(saturated, dtype=bool).reshape(-1)[:STRAIN_CHANNELS]
        level = self.config.validity.saturation_strain
        if level is not None:
            flags |= np.abs(raw) >= level
        if np.any(flags):
            return ', '.join(f'gauge {i + 1} saturated' for i in np.nonzero(flags)[0])
        if self._previous is not None:
            same = raw == self._previous
            self._same_count = np.where(same, self._same_count + 1, 0)
        self._previous = raw
        limit = self.config.validity.stuck_samples - 1
        stuck = self._same_count >= limit
        if np.any(stuck) and not np.all(stuck):
            return ', '.join(
                f'gauge {i + 1} stuck at {raw[i]:.4g} for {self._same_count[i] + 1} samples'
                for i in np.nonzero(stuck)[0]
            )
        return None

    # Public API --------------------------------------------------------------------------

    def update(
        self, stamp_s: float, strain, opening_m: float | None = None, saturated=None
    ) -> ContactResult:
        """Estimate from one sample: eight calibrated strains (gauges 1-8), the opening (m)
        and optionally per-channel saturation flags. Never raises on bad readings."""
        self._stamp_s = float(stamp_s)
        self._samples += 1
        try:
            raw = np.array(strain, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raw = np.full(1, np.nan)
        reason = self._check_input(raw, saturated)
        if reason:
            return self._invalid(stamp_s, reason)
        self.zero.record(raw)
        if len(self._window) == self._window.maxlen:
            self._window_sum -= self._window[0]
        self._window.append(raw)
        self._window_sum += raw
        self._window_updates += 1
        if self._window_updates >= 1000:  # re-sum now and then against rounding drift
            self._window_sum = np.sum(self._window, axis=0)
            self._window_updates = 0
        mean_raw = self._window_sum / len(self._window)
        eps = mean_raw - self.zero.offsets
        sigma = self.config.strain_sigma / math.sqrt(len(self._window))
        fz = finger_holding_forces_n(self.sections, eps)
        contact = self.detector.update(fz)
        self.zero.track(stamp_s, mean_raw, any(contact))
        if all(contact):
            result = self._both(stamp_s, eps, sigma, opening_m)
        else:
            result = self._at_most_one(stamp_s, eps, sigma, contact, fz, opening_m)
        self._last_result = result
        return result

    def tare(self) -> tuple[bool, str]:
        """Zero the gauges on the last readings; refused with a reason while in contact."""
        ok, message = self.zero.tare(self._stamp_s, tuple(self.detector.in_contact))
        if ok:
            self._window.clear()
            self._window_sum = np.zeros(STRAIN_CHANNELS)
        return ok, message

    def diagnostics(self) -> EstimatorDiagnostics:
        return EstimatorDiagnostics(
            residual=self._residual,
            drift=self.zero.drift.copy(),
            offsets=self.zero.offsets.copy(),
            force_z_mismatch_n=self._mismatch_n,
            samples=self._samples,
            invalid_samples=self._invalid_samples,
            last_invalid_reason=self._last_invalid_reason,
            tare_stamp_s=self.zero.tare_stamp_s,
        )

    # Cases -------------------------------------------------------------------------------

    def _face_location(self, location_dxdy) -> np.ndarray:
        return np.array([location_dxdy[0], location_dxdy[1] - self.face.centre_y_m])

    def _location_ok(self, fz: float, stddev_m) -> bool:
        return bool(
            fz >= self.config.location_min_force_n
            and np.all(np.asarray(stddev_m) <= self.config.location_max_stddev_m)
        )

    def _invalid(self, stamp_s: float, reason: str) -> ContactResult:
        self._invalid_samples += 1
        self._last_invalid_reason = reason
        previous = self._last_result
        contact = tuple(self.detector.in_contact)
        nan3, nan2 = np.full(3, np.nan), np.full(2, np.nan)
        fingers = tuple(_finger(contact[i], nan3, nan3, nan2, nan2, False, False) for i in range(2))
        grasp = previous.grasp if previous is not None else GraspClass.NO_CONTACT
        return ContactResult(
            stamp_s,
            fingers,
            math.nan,
            math.nan,
            grasp,
            f'readings invalid: {reason}',
            self.config.method,
            False,
            reason,
            math.nan,
        )

    def _at_most_one(self, stamp_s, eps, sigma, contact, fz, opening_m) -> ContactResult:
        fingers, residual, holding, holding_sd = [], 0.0, 0.0, 0.0
        fz_sd = self.sections.bending_n_m / self.sections.d12_m * math.sqrt(2.0) * sigma
        for i in range(2):
            if contact[i]:
                estimate = single_finger_estimate(self.sections, eps, i, sigma)
                holding, holding_sd = estimate.force_z_n, estimate.force_z_stddev_n
                residual = estimate.normalised_residual
                fingers.append(
                    _finger(
                        True,
                        [0.0, 0.0, estimate.force_z_n],
                        [math.inf, math.inf, estimate.force_z_stddev_n],
                        self._face_location(estimate.location_m),
                        estimate.location_stddev_m,
                        False,
                        False,
                        assumed=True,
                    )
                )
            else:
                fingers.append(
                    _finger(
                        False,
                        [0.0, 0.0, float(fz[i])],
                        [math.inf, math.inf, fz_sd],
                        *_NO_LOCATION,
                        False,
                        False,
                    )
                )
        return self._finish(
            stamp_s,
            tuple(fingers),
            holding,
            holding_sd,
            residual,
            opening_m,
            model_name='single-finger model (F_x = F_y = 0 assumed)',
        )

    def _both(self, stamp_s, eps, sigma, opening_m) -> ContactResult:
        method = self.config.method
        if method == 'model':
            est = full_inverse(self.sections, eps, sigma, self.face)
            sd = est.stddev
            force1, fz = est.force_n, float(est.force_n[2])
            force_sd = sd[0:3]
            locations = (est.theta[3:5], est.theta[5:7])
            location_sds = (sd[3:5], sd[5:7])
            residual = float(est.normalised_residual)
            self._mismatch_n = float(est.force_z_mismatch_n)
            tangential_valid = True
            holding_sd = float(sd[2])
        elif method == 'decoupled':
            ests = [single_finger_estimate(self.sections, eps, i, sigma) for i in range(2)]
            fz = 0.5 * (ests[0].force_z_n + ests[1].force_z_n)
            holding_sd = 0.5 * math.hypot(ests[0].force_z_stddev_n, ests[1].force_z_stddev_n)
            force1 = np.array([0.0, 0.0, fz])
            force_sd = np.array([math.inf, math.inf, holding_sd])
            locations = (ests[0].location_m, ests[1].location_m)
            location_sds = (ests[0].location_stddev_m, ests[1].location_stddev_m)
            residual = 0.5 * (ests[0].chi2 + ests[1].chi2)
            self._mismatch_n = ests[0].force_z_n - ests[1].force_z_n
            tangential_valid = False
        else:
            theta = self.network.predict(eps)
            jacobian = self.network.jacobian(eps)
            sd = sigma * np.sqrt(np.sum(jacobian * jacobian, axis=1))
            force1, fz = theta[0:3], float(theta[2])
            force_sd, holding_sd = sd[0:3], float(sd[2])
            locations = (theta[3:5], theta[5:7])
            location_sds = (sd[3:5], sd[5:7])
            residual = 0.0  # the network has no residual; its sd covers noise, not model error
            pair = finger_holding_forces_n(self.sections, eps)
            self._mismatch_n = float(pair[0] - pair[1])
            tangential_valid = True
        forces = (np.asarray(force1, dtype=float), finger2_force(force1))
        fingers = tuple(
            _finger(
                True,
                forces[i],
                force_sd,
                self._face_location(locations[i]),
                location_sds[i],
                tangential_valid,
                self._location_ok(fz, location_sds[i]),
            )
            for i in range(2)
        )
        names = {
            'model': 'beam model',
            'decoupled': 'decoupled model (F_x = F_y = 0)',
            'nn': 'network',
        }
        return self._finish(stamp_s, fingers, fz, holding_sd, residual, opening_m, names[method])

    def _finish(
        self, stamp_s, fingers, holding, holding_sd, residual, opening_m, model_name
    ) -> ContactResult:
        self._residual = float(residual)
        views = tuple(
            FingerContactView(
                f.in_contact, f.force_n, f.location_m, f.location_valid, f.tangential_valid
            )
            for f in fingers
        )
        grasp, detail = classify_grasp(
            views, self.face, self.config.grasp, float(holding), opening_m
        )
        valid, reason = True, ''
        limit = self.config.validity.residual_limit
        if residual > limit:
            valid = False
            reason = (
                f'readings not explained by the {model_name}: normalised residual '
                f'{residual:.1f} > {limit:.1f} (gauge fault, misalignment or a load the '
                'model lacks)'
            )
            self._invalid_samples += 1
            self._last_invalid_reason = reason
        return ContactResult(
            float(stamp_s),
            fingers,
            float(holding),
            float(holding_sd),
            grasp,
            detail,
            self.config.method,
            valid,
            reason,
            float(residual),
        )
