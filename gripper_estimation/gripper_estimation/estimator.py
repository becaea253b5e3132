"""ContactEstimator: the combining core behind the contact_estimator node (ROS-free).

Per sample: validate the eight strains (NaN/inf, saturated, stuck gauge), subtract the tare
offsets, average over two windows at the sensor rate, detect contact per finger as a rise of
F_z (eq. 4.45) against the free reference with hysteresis, then estimate by ``method``:

- "model": both fingers touching, :class:`inverse.ContactSolver`: the full inverse of
  eqs 4.34-4.44 when the tangential force is significant (the side gauges' Mahalanobis
  distance from what F_t = 0 predicts above ``tangential_significance_k``), otherwise the MAP
  estimate under the tangential prior N(0, ``tangential_prior_sigma_n``^2), which is far
  better conditioned in d_y;
  With a ``calibration_file`` (:mod:`gauge_calibration`, fitted on a bench) the same
  decision runs on the calibrated gauge model (:mod:`calibrated_inverse`), started from the
  nominal solver's root, and the holding force is the calibrated eq. 4.45 given the long
  window's tangential load; the offsets stay the tare's;
- "decoupled": eqs 4.45 and 5.49-5.51 per finger, F_x = F_y = 0 assumed (:mod:`single_finger`);
- "nn": the trained one-hidden-layer network (:mod:`neural`).

One finger touching: that finger's F_z (eq. 4.45) and, under the assumption F_x = F_y = 0,
its location, marked ``location_valid=False`` and ``location_assumed=True``. The grasp is
classified by :mod:`grasp`. The zero offsets (:mod:`tare`) are the free reference: set by the
start-up zero (the first second with the fingers free by the opening or by motion) or a tare
judged on that evidence, and tracked while no finger touches.
Locations are reported face-centred: x = d_x, y = d_y - face_centre_y_m.

Two windows (moving averages of the raw strains). The holding force, contact detection and
the validity residual use the short one (``filter_samples``, responsive). The contact
location and the tangential force use the long one (``location_filter_samples``), restarted
whenever a finger's contact state changes: at a fixed contact point the strains are linear in
the force (eqs 4.34-4.44), so averaging them while the force changes still gives that point
exactly; only a contact that moves is smeared over the window. All stddevs are those of the
averaged strains (sigma / sqrt(samples in the window)).
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass, field, replace

import numpy as np

from gripper_common.reasons import coded
from gripper_description.description import GAUGE_COUNT, GripperDescription
from gripper_estimation.beam import BeamSections, finger2_force, finger_holding_forces_n
from gripper_estimation.calibrated_inverse import CalibratedSolver
from gripper_estimation.contact_detection import ContactDetectionConfig, ContactDetector
from gripper_estimation.face_load import FaceLoadTracker, SlipConfig, SlipReport
from gripper_estimation.gauge_calibration import GaugeSensitivity
from gripper_estimation.grasp import FingerContactView, GraspClass, GraspConfig, classify_grasp
from gripper_estimation.inverse import ContactSolver, FaceExtent
from gripper_estimation.neural import DEFAULT_MODEL_FILE, OneHiddenLayerNetwork
from gripper_estimation.single_finger import single_finger_estimate
from gripper_estimation.tare import (
    FreedomMonitor,
    FreeOpening,
    TareConfig,
    TareEvidence,
    ZeroTracker,
    judge_tare,
)
from gripper_estimation.windows import RunningWindow

METHODS = ('model', 'decoupled', 'nn')
# With a calibration, the nominal root on the long window is a rival start every this many
# samples (25: 20 times a second at 500 Hz; :meth:`CalibratedSolver.solve`'s ``alternative``).
CALIBRATED_RESEED_SAMPLES = 25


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
    ``filter_samples``: moving-average window at the sensor rate for the holding force and
    contact detection (1 = no filtering); ``location_filter_samples``: the longer window for
    the location and tangential force (restarted at every contact change; 250 = 0.5 s at
    500 Hz); ``tangential_prior_sigma_n``: sigma of the gaussian prior on F_x, F_y of method
    "model" (small: proper grasps dominate; inf = no prior, the plain full inverse);
    ``tangential_significance_k``: the ML tangential force counts as present (tilt check, full
    inverse reported) when the side gauges' Mahalanobis distance from what F_t = 0 predicts
    exceeds this;
    ``strain_drift_per_sqrt_s``: the gauges' zero drift, a random walk per gauge (strain per
    sqrt(s); 0.02e-6 is 1.2 uE in an hour, a foil gauge bridge's zero stability at steady
    temperature): while a finger touches the zero cannot follow it, so the validity residual
    counts the drift's variance since the zero last followed the gauges beside the noise;
    ``location_min_force_n`` / ``location_max_stddev_m``: below / above them a location is
    reported but not valid; ``model_file``: network for method "nn";
    ``calibration_file``: a gauge calibration (:meth:`GaugeSensitivity.save`) for method
    "model" (None: the report's nominal coefficients); ``slip``: the slip warning
    (:mod:`face_load`, on the nominal beam model whatever the method).
    """

    method: str = 'model'
    strain_sigma: float = 0.2e-6
    strain_drift_per_sqrt_s: float = 0.02e-6
    filter_samples: int = 10
    location_filter_samples: int = 250
    tangential_prior_sigma_n: float = 0.05
    tangential_significance_k: float = 4.0
    contact: ContactDetectionConfig = field(default_factory=ContactDetectionConfig)
    grasp: GraspConfig = field(default_factory=GraspConfig)
    tare: TareConfig = field(default_factory=TareConfig)
    validity: ValidityConfig = field(default_factory=ValidityConfig)
    location_min_force_n: float = 1.0
    location_max_stddev_m: float = 0.002
    model_file: pathlib.Path = DEFAULT_MODEL_FILE
    calibration_file: pathlib.Path | None = None
    slip: SlipConfig = field(default_factory=SlipConfig)

    def check(self) -> str | None:
        """Why this configuration is unusable (naming the field and bound), or None."""
        if self.method not in METHODS:
            return f'method={self.method!r} must be one of {", ".join(METHODS)}'
        if not (math.isfinite(self.strain_sigma) and self.strain_sigma > 0.0):
            return f'strain_sigma={self.strain_sigma} must be > 0'
        if not (math.isfinite(self.strain_drift_per_sqrt_s)
                and self.strain_drift_per_sqrt_s >= 0.0):
            return f'strain_drift_per_sqrt_s={self.strain_drift_per_sqrt_s} must be >= 0'
        if self.filter_samples < 1:
            return f'filter_samples={self.filter_samples} must be >= 1'
        if self.location_filter_samples < 1:
            return f'location_filter_samples={self.location_filter_samples} must be >= 1'
        if not (self.tangential_prior_sigma_n > 0.0):
            return (f'tangential_prior_sigma_n={self.tangential_prior_sigma_n} must be > 0 '
                    '(inf: no prior)')
        if not (math.isfinite(self.tangential_significance_k)
                and self.tangential_significance_k > 0.0):
            return (f'tangential_significance_k={self.tangential_significance_k} must be '
                    'finite and > 0')
        if self.validity.stuck_samples < 2:
            return f'validity.stuck_samples={self.validity.stuck_samples} must be >= 2'
        for part in (self.contact, self.grasp, self.tare, self.slip):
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
    """The estimate for one sample (fields map one to one onto gripper_msgs/ContactEstimate;
    ``slip`` onto its face_load, friction_use and slip fields)."""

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
    slip: SlipReport = SlipReport.none()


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
    free_reference: str | None = None  # how the zero was last set on a free state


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
_MODEL_NAMES = {
    'model': 'beam model',
    'decoupled': 'decoupled model (F_x = F_y = 0)',
    'nn': 'network',
}


@dataclass(frozen=True)
class PairEstimate:
    """Both fingers touching: one method's estimate in finger 1's frame (finger 2 sees
    (F_x, -F_y, F_z)). Locations are (d_x, d_y) per finger in beam coordinates; ``residual``
    is the short window's normalised residual; ``tangential_significant`` is method
    "model"'s significance test (None for the others)."""

    force1_n: np.ndarray
    force_stddev_n: np.ndarray
    locations_m: tuple
    location_stddevs_m: tuple
    residual: float
    tangential_valid: bool
    tangential_significant: bool | None = None

    @property
    def holding_force_n(self) -> float:
        return float(self.force1_n[2])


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
        self.solver = ContactSolver(
            self.sections,
            self.config.strain_sigma,
            self.config.tangential_prior_sigma_n,
            self.config.tangential_significance_k,
        )
        self.calibrated = (
            CalibratedSolver.without_offsets(
                GaugeSensitivity.load(self.config.calibration_file), self.config.strain_sigma,
                self.config.tangential_prior_sigma_n, self.config.tangential_significance_k,
                face=self.face)
            if self.config.calibration_file is not None
            else None
        )
        fz_var = self.solver.front_covariance[0][0]
        self._holding_unit_sd = math.sqrt(fz_var)
        # sd of one finger's eq. 4.45 per sample, and of the two fingers' difference
        k = self.sections.bending_n_m / self.sections.d12_m
        self._finger_fz_unit_sd = k * math.sqrt(2.0) * self.config.strain_sigma
        self._pair_estimate = {
            'model': self._model if self.calibrated is None else self._calibrated_model,
            'decoupled': self._decoupled, 'nn': self._network
        }[self.config.method]
        self.detector = ContactDetector(self.config.contact, self._finger_fz_unit_sd,
                                        self.config.filter_samples)
        self.zero = ZeroTracker(self.config.tare)
        self.freedom = FreedomMonitor(
            self.config.tare,
            FreeOpening.of(self.config.tare, description.stroke, self.config.grasp.object_width_m),
            self._finger_fz_unit_sd)
        self.face_load = FaceLoadTracker(self.sections, self.config.slip,
                                         self.config.strain_sigma,
                                         self.config.strain_drift_per_sqrt_s)
        self._short = RunningWindow(self.config.filter_samples, GAUGE_COUNT)
        self._long = RunningWindow(self.config.location_filter_samples, GAUGE_COUNT)
        self._long_contact: tuple[bool, bool] = (False, False)  # the state _long started in
        self._calibrated_previous = None  # the calibrated fit of the last long window
        self._previous: np.ndarray | None = None
        self._same_count = np.zeros(GAUGE_COUNT, dtype=int)
        self._last_result: ContactResult | None = None
        self._stamp_s = 0.0
        self._samples = 0
        self._invalid_samples = 0
        self._last_invalid_reason = ''
        self._residual = 0.0
        self._residual_scale = 1.0
        self._mismatch_n = 0.0

    # Input checks ------------------------------------------------------------------------

    def _check_input(self, raw: np.ndarray, saturated) -> str | None:
        if raw.shape != (GAUGE_COUNT,):
            return f'expected {GAUGE_COUNT} strains, got shape {raw.shape}'
        # As few array operations as the checks need: they run on every sample.
        finite = np.isfinite(raw)
        if not finite.all():
            return ', '.join(f'gauge {i + 1} reads {raw[i]}' for i in np.flatnonzero(~finite))
        flags = None
        if saturated is not None:
            flags = np.asarray(saturated, dtype=bool).reshape(-1)[:GAUGE_COUNT]
        level = self.config.validity.saturation_strain
        if level is not None:
            over = np.abs(raw) >= level
            flags = over if flags is None else flags | over
        if flags is not None and flags.any():
            return ', '.join(f'gauge {i + 1} saturated' for i in np.flatnonzero(flags))
        if self._previous is not None:
            self._same_count = (self._same_count + 1) * (raw == self._previous)
        self._previous = raw
        limit = self.config.validity.stuck_samples - 1
        stuck = self._same_count >= limit
        if stuck.any() and not stuck.all():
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
        self._short.append(raw)
        mean_raw = self._short.mean()
        contact = self._zero_and_detect(float(stamp_s), mean_raw, opening_m)
        self.zero.record(raw, touching=self.detector.referenced and (contact[0] or contact[1]))
        eps = mean_raw - self.zero.offsets
        fz = (finger_holding_forces_n(self.sections, eps) if self.calibrated is None
              else self.calibrated.front_forces(eps).finger_force_z_n)
        if contact != self._long_contact:  # restart the location window at every change
            self._long.reset()
            self._long_contact = contact
        if contact[0] or contact[1]:
            self._long.append(raw)
            eps_long = self._long.mean() - self.zero.offsets
        else:
            eps_long = eps
        windows = (eps, len(self._short), eps_long, max(len(self._long), 1))
        self._residual_scale = self._noise_share(len(self._short))
        if contact[0] and contact[1]:
            result = self._both(stamp_s, windows, opening_m, raw - self.zero.offsets)
        else:
            self.face_load.unlock()
            result = self._at_most_one(stamp_s, windows, contact, fz, opening_m)
        self._last_result = result
        return result

    def tare(self) -> tuple[bool, str]:
        """Zero the gauges on the last ``window_samples`` readings if the evidence says the
        fingers are free (:func:`tare.judge_tare`); (ok, ``"<code>: <text>"``): a
        :class:`tare.TareEvidence` naming the evidence, or a :class:`tare.TareRefusal`
        (in contact, too few readings, no evidence) with the reason."""
        return self._tare(user_word=False)

    def tare_free(self) -> tuple[bool, str]:
        """Zero the gauges on the user's word that no finger touches, whatever the evidence
        (refused only with too few readings)."""
        return self._tare(user_word=True)

    def _tare(self, user_word: bool) -> tuple[bool, str]:
        needed = self.config.tare.window_samples
        # on evidence, only readings since the last touch (the user's word takes the window)
        readings = self.zero.window_readings if user_word else self.zero.free_window_readings
        verdict, text = judge_tare(
            readings=readings, needed=needed, window=self.freedom.window(),
            free_opening=self.freedom.free_opening, referenced=self.detector.referenced,
            in_contact=self.detector.in_contact, rise_n=self.detector.rise_n,
            on_threshold_n=self.detector.on_n,
            reference=self.zero.reference, user_word=user_word)
        if not isinstance(verdict, TareEvidence):
            return False, coded(verdict, text)
        used = self.zero.zero_on_window(
            self._stamp_s, f'the tare at t={self._stamp_s:.2f} s ({verdict.value})')
        self.detector.set_reference(finger_holding_forces_n(self.sections, self.zero.offsets),
                                    samples=self.zero.reference_samples)
        self.detector.reset()
        self._short.reset()
        self._long.reset()
        self.face_load.unlock()
        return True, coded(verdict, f'tared on {used} readings: fingers free by {text}')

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
            free_reference=self.zero.reference,
        )

    # The free reference and contact ------------------------------------------------------

    def _zero_and_detect(self, stamp_s: float, mean_raw: np.ndarray,
                         opening_m: float | None) -> tuple[bool, bool]:
        """One sample of the zero and of contact detection (:mod:`tare`).

        The evidence first (the opening, the motion window); while the start-up zero is not
        done, a sample with the fingers free by the opening or by motion goes into it. Contact
        is then a rise of F_z (eq. 4.45 of the short window) against the free reference, F_z
        of the zero offsets. Last, the tracker: fast while free by the opening or by motion,
        slow while only the reference says free, not at all without a reference, during the
        start-up zero or while a finger touches or a force changed with the opening."""
        force_raw_n = finger_holding_forces_n(self.sections, mean_raw)
        self.freedom.observe(opening_m, force_raw_n)
        touching = self.detector.referenced and (self.detector.in_contact[0]
                                                 or self.detector.in_contact[1])
        free_by = None if touching else self.freedom.free_by
        starting = free_by is not None and not self.zero.startup_done
        if starting:
            self.zero.startup(stamp_s, mean_raw, free_by)
        elif not self.zero.startup_done:
            self.zero.startup_pause()
        self.detector.set_reference(finger_holding_forces_n(self.sections, self.zero.offsets),
                                    referenced=self.zero.referenced,
                                    samples=self.zero.reference_samples)
        contact = self.detector.update(force_raw_n)
        hold = (starting or not self.zero.referenced or contact[0] or contact[1]
                or self.freedom.moving_contact)
        self.zero.track(stamp_s, mean_raw, any_contact=hold, fast=free_by is not None)
        return contact

    # Cases -------------------------------------------------------------------------------

    def _noise_share(self, n_short: int) -> float:
        """The share of the noise in each gauge's variance, sigma^2 / n over sigma^2 / n plus
        the drift's variance since the zero last followed the gauges: what the normalised
        residuals (noise only) are scaled by before they are judged."""
        noise = self.config.strain_sigma ** 2 / n_short
        return noise / (noise + self._drift_variance())

    def _drift_variance(self) -> float:
        """Each gauge's zero drift (a random walk) since the zero last followed the gauges,
        as a variance (strain^2)."""
        since = self.zero.followed_s
        return 0.0 if since is None else \
            self.config.strain_drift_per_sqrt_s ** 2 * max(self._stamp_s - since, 0.0)

    def _window_scale(self, n_long: int) -> float:
        """The variance of the location window's zeroed strain per gauge, in units of one
        reading's noise: the window's own 1 / n, the zero's (a tare of 200 readings is as
        noisy as the 250-sample window, and stays in every estimate until the next zero) and
        the drift since the zero last followed the gauges."""
        zero = self.zero.variance_share if math.isfinite(self.zero.variance_share) else 0.0
        return 1.0 / n_long + zero + self._drift_variance() / self.config.strain_sigma ** 2

    def _face_location(self, location_dxdy) -> np.ndarray:
        return np.array([location_dxdy[0], location_dxdy[1] - self.face.centre_y_m])

    def _location_ok(self, fz: float, stddev_m) -> bool:
        limit = self.config.location_max_stddev_m
        return bool(
            fz >= self.config.location_min_force_n
            and stddev_m[0] <= limit
            and stddev_m[1] <= limit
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

    def _at_most_one(self, stamp_s, windows, contact, fz, opening_m) -> ContactResult:
        eps, n_short, eps_long, n_long = windows
        sigma = self.config.strain_sigma / math.sqrt(n_short)
        sigma_long = self.config.strain_sigma / math.sqrt(n_long)
        fingers, residual, holding, holding_sd = [], 0.0, 0.0, 0.0
        fz_sd = self._finger_fz_unit_sd / math.sqrt(n_short)
        for i in range(2):
            if contact[i]:
                estimate = single_finger_estimate(self.sections, eps_long, i, sigma_long)
                holding, holding_sd = float(fz[i]), fz_sd
                residual = float(single_finger_estimate(self.sections, eps, i, sigma).chi2)
                fingers.append(
                    _finger(
                        True,
                        [0.0, 0.0, holding],
                        [math.inf, math.inf, fz_sd],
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
        self._mismatch_n = float(fz[0] - fz[1])
        return self._finish(
            stamp_s,
            tuple(fingers),
            holding,
            holding_sd,
            residual,
            opening_m,
            model_name='single-finger model (F_x = F_y = 0 assumed)',
        )

    def _calibrated_model(self, eps, n_short, eps_long, n_long) -> PairEstimate:
        """Method "model" on a calibration: the nominal solver's root refined on the
        calibrated model (long window), the holding force from the short window's front
        gauges given that tangential load."""
        calibrated = self.calibrated
        if calibrated.front_forces(eps_long).force_z_n <= 0.0:  # window just restarted
            self._calibrated_previous = None
            short = calibrated.front_forces(eps, 1.0 / n_short)
            self._mismatch_n = float(short.finger_force_z_n[0] - short.finger_force_z_n[1])
            return self._no_location_yet(short.force_z_n, short.force_z_stddev_n, short.chi2)
        previous = self._calibrated_previous if n_long > 1 else None  # the same window
        # the nominal root on this window: the start, then a rival now and then (a young
        # window's root can be the far one, and a warm start would keep it)
        reseed = previous is None or self._samples % CALIBRATED_RESEED_SAMPLES == 0
        scale = self._window_scale(n_long)
        nominal = self.solver.solve(eps_long.tolist(), scale).theta if reseed else None
        sol = calibrated.solve(eps_long, scale,
                               start=nominal if previous is None else None,
                               previous=previous,
                               alternative=nominal if previous is not None else None)
        self._calibrated_previous = sol
        short = calibrated.front_forces(eps, 1.0 / n_short, known=sol.theta)
        self._mismatch_n = float(short.finger_force_z_n[0] - short.finger_force_z_n[1])
        fx, fy, _, dx1, dy1, dx2, dy2 = sol.theta
        sd = sol.stddev
        return PairEstimate(
            force1_n=np.array([fx, fy, short.force_z_n]),
            force_stddev_n=np.array([sd[0], sd[1], short.force_z_stddev_n]),
            locations_m=((dx1, dy1), (dx2, dy2)),
            location_stddevs_m=((sd[3], sd[4]), (sd[5], sd[6])),
            residual=short.chi2,
            tangential_valid=True,
            tangential_significant=bool(sol.significant),
        )

    def _no_location_yet(self, force_z_n, holding_sd, residual) -> PairEstimate:
        """The holding force alone, while the long window is too young to place the contact."""
        return PairEstimate(
            force1_n=np.array([0.0, 0.0, force_z_n]),
            force_stddev_n=np.array([math.inf, math.inf, holding_sd]),
            locations_m=(np.array([0.0, self.face.centre_y_m]),) * 2,  # face centres
            location_stddevs_m=(np.full(2, np.inf),) * 2,
            residual=residual,
            tangential_valid=False,
            tangential_significant=False,
        )

    def _model(self, eps, n_short, eps_long, n_long) -> PairEstimate:
        """Method "model": holding force from the short window, the rest from the long one."""
        solver = self.solver
        short = solver.front_fit(eps.tolist(), 1.0 / n_short)
        f1, f2 = short.finger_force_z_n
        self._mismatch_n = f1 - f2
        holding_sd = self._holding_unit_sd / math.sqrt(n_short)
        long = eps_long.tolist()
        if solver.front_fit(long, 1.0).force_z_n <= 0.0:  # window just restarted, noisy sample
            return self._no_location_yet(short.force_z_n, holding_sd, short.chi2)
        sol = solver.solve(long, self._window_scale(n_long))
        fx, fy, _, dx1, dy1, dx2, dy2 = sol.theta
        sd = sol.stddev
        return PairEstimate(
            force1_n=np.array([fx, fy, short.force_z_n]),
            force_stddev_n=np.array([sd[0], sd[1], holding_sd]),
            locations_m=((dx1, dy1), (dx2, dy2)),
            location_stddevs_m=((sd[3], sd[4]), (sd[5], sd[6])),
            residual=short.chi2,
            tangential_valid=True,
            tangential_significant=bool(sol.significant),
        )

    def _decoupled(self, eps, n_short, eps_long, n_long) -> PairEstimate:
        """Method "decoupled": eqs 4.45 and 5.49-5.51 per finger, F_x = F_y = 0 assumed."""
        sigma = self.config.strain_sigma / math.sqrt(n_short)
        sigma_long = self.config.strain_sigma / math.sqrt(n_long)
        ests = [single_finger_estimate(self.sections, eps_long, i, sigma_long) for i in range(2)]
        pair = finger_holding_forces_n(self.sections, eps)
        self._mismatch_n = float(pair[0] - pair[1])
        holding_sd = 0.5 * math.sqrt(2.0) * self._finger_fz_unit_sd / math.sqrt(n_short)
        side = eps[[3, 7]] / sigma  # eq. 4.43 reads zero under F_x = F_y = 0
        return PairEstimate(
            force1_n=np.array([0.0, 0.0, 0.5 * float(pair[0] + pair[1])]),
            force_stddev_n=np.array([math.inf, math.inf, holding_sd]),
            locations_m=(ests[0].location_m, ests[1].location_m),
            location_stddevs_m=(ests[0].location_stddev_m, ests[1].location_stddev_m),
            residual=0.5 * float(side @ side),
            tangential_valid=False,
        )

    def _network(self, eps, n_short, eps_long, n_long) -> PairEstimate:
        """Method "nn": the network on the long window, its F_z on the short one."""
        sigma = self.config.strain_sigma / math.sqrt(n_short)
        sigma_long = self.config.strain_sigma / math.sqrt(n_long)
        theta = self.network.predict(eps_long)
        jacobian = self.network.jacobian(eps_long)
        sd = sigma_long * np.sqrt(np.sum(jacobian * jacobian, axis=1))
        fz = float(self.network.predict(eps)[2])
        jacobian_z = self.network.jacobian(eps)[2]
        holding_sd = float(sigma * np.sqrt(np.sum(jacobian_z * jacobian_z)))
        pair = finger_holding_forces_n(self.sections, eps)
        self._mismatch_n = float(pair[0] - pair[1])
        return PairEstimate(
            force1_n=np.array([theta[0], theta[1], fz]),
            force_stddev_n=np.array([sd[0], sd[1], holding_sd]),
            locations_m=(theta[3:5], theta[5:7]),
            location_stddevs_m=(sd[3:5], sd[5:7]),
            residual=0.0,  # the network has no residual; its sd covers noise, not model error
            tangential_valid=True,
        )

    def _slip(self, result: ContactResult, locations_m, zeroed: np.ndarray) -> ContactResult:
        """Both fingers touch: the face load from the contact points locked once the grasp
        settled (:mod:`face_load`): a full location window, both locations determined, the
        holding force steady over the window."""
        tracker = self.face_load
        if not tracker.locked:
            if not (len(self._long) >= self.config.location_filter_samples and result.valid
                    and result.fingers[0].location_valid
                    and result.fingers[1].location_valid):
                return result
            long_mean = self._long.mean() - self.zero.offsets
            held_n = float(np.mean(finger_holding_forces_n(self.sections, long_mean)))
            if abs(result.holding_force_n - held_n) > \
                    self.config.slip.lock_steady_fraction * abs(held_n):
                return result
            tracker.lock(result.stamp_s, locations_m, long_mean, len(self._long))
        return replace(result, slip=tracker.update(result.stamp_s, zeroed))

    def _both(self, stamp_s, windows, opening_m, zeroed) -> ContactResult:
        """Both fingers touch: the pair estimate, then the slip warning on its locations
        (``zeroed``: this sample's strains less the zero)."""
        estimate = self._pair_estimate(*windows)
        force1 = estimate.force1_n
        forces = (force1, finger2_force(force1))
        fingers = tuple(
            _finger(
                True,
                forces[i],
                estimate.force_stddev_n,
                self._face_location(estimate.locations_m[i]),
                estimate.location_stddevs_m[i],
                estimate.tangential_valid,
                self._location_ok(estimate.holding_force_n, estimate.location_stddevs_m[i]),
            )
            for i in range(2)
        )
        result = self._finish(
            stamp_s,
            fingers,
            estimate.holding_force_n,
            estimate.force_stddev_n[2],
            estimate.residual,
            opening_m,
            _MODEL_NAMES[self.config.method],
            estimate.tangential_significant,
        )
        return self._slip(result, estimate.locations_m, zeroed)

    def _finish(
        self,
        stamp_s,
        fingers,
        holding,
        holding_sd,
        residual,
        opening_m,
        model_name,
        tangential_significant: bool | None = None,
    ) -> ContactResult:
        residual = float(residual) * self._residual_scale  # noise and drift since the zero
        self._residual = residual
        views = tuple(
            FingerContactView(
                f.in_contact,
                f.force_n,
                f.location_m,
                f.location_valid,
                f.tangential_valid,
                tangential_significant,
                f.location_stddev_m,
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
