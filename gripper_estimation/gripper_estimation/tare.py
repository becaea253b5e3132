"""Gauge zero: the free reference of the strain gauges, set on evidence that no finger touches.

ROS-free. The estimator subtracts per-gauge zero offsets from the calibrated strains. The
offsets are the readings at the last known-free state, the *free reference*; contact is a rise
of F_z against it (:mod:`contact_detection`), not a level. Real bridges come up with offsets of
tens of microstrain (mounting stress, bridge imbalance, temperature), which eq. 4.45 turns into
tens of newtons (1 microstrain between gauges 1 and 2 is 1.56 N), so a force level cannot say
whether a finger is free. The zero is set on evidence that does not depend on the level
(:class:`TareEvidence`):

- the opening: every opening of the window at least ``object_width_m + free_opening_margin_m``
  or, with no object width known, in the open part of the stroke (at least
  ``min + free_stroke_fraction (max - min)``);
- motion: the opening changed by more than ``motion_min_m`` over the window while each
  finger's eq. 4.45 force stayed flat within noise (a touching finger's force changes as the
  finger moves): the spread of the means of the window's eight chunks is at most
  ``max(flat_tolerance_n, flat_sigmas * sigma_chunk)``;
- the free reference itself: no rise of F_z against it;
- the user's word (``tare_free``).

Evidence of contact refuses a tare (:class:`TareRefusal`) and stops the zeroing: a rise of F_z
against the free reference above the contact threshold, or a force that changed with the
opening. Before any free reference exists the gauges' nominal zero (offset 0) stands in, and a
level against it is evidence of nothing.

:class:`ZeroTracker` holds the offsets. The start-up zero sets them to the mean of the first
``startup_s`` of samples with the fingers free by the opening or by motion (provisionally from
the first such sample, so an open gripper never reads its offsets as contact); a tare sets them
to the mean of the last ``window_samples`` readings; the tracker then follows them while no
finger touches, ``offset += dt / (tau + dt) (reading - offset)``: with ``tau =
free_time_constant_s`` and no rate limit while the fingers are free by the opening or by motion
(an offset of tens of microstrain is taken within seconds), with ``tau = drift_time_constant_s``
and at most ``drift_max_rate_per_s`` while only the reference says free (the slow zero drift
the report names, §4.2).
"""

from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from gripper_common.reasons import coded
from gripper_description.description import GAUGE_COUNT, StrokeParams


class TareEvidence(enum.StrEnum):
    """Why the fingers were taken to be free: the code of an accepted tare's reply."""

    FREE_BY_OPENING = 'free_by_opening'
    FREE_BY_MOTION = 'free_by_motion'
    FREE_BY_REFERENCE = 'free_by_reference'
    FREE_BY_USER = 'free_by_user'


class TareRefusal(enum.StrEnum):
    """Why a tare was refused: the code of its reply."""

    IN_CONTACT = 'in_contact'  # evidence of real contact
    TOO_FEW_READINGS = 'too_few_readings'
    NO_EVIDENCE = 'no_evidence'  # nothing tells whether the fingers are free


EVIDENCE_TEXT = {
    TareEvidence.FREE_BY_OPENING: 'the opening',
    TareEvidence.FREE_BY_MOTION: 'their motion',
    TareEvidence.FREE_BY_REFERENCE: 'the free reference',
    TareEvidence.FREE_BY_USER: "the user's word",
}


@dataclass(frozen=True)
class TareConfig:
    """Tare window, the evidence of free fingers, the start-up zero and zero tracking.

    ``window_samples`` readings are averaged by a tare and judged for evidence (module
    docstring: ``free_opening_margin_m``, ``free_stroke_fraction``, ``motion_min_m``,
    ``flat_tolerance_n``, ``flat_sigmas``); the start-up zero takes ``startup_s`` of free
    samples. Tracking runs once no finger has touched for ``holdoff_s``: with time constant
    ``free_time_constant_s`` while the fingers are free by the opening or by motion, else with
    ``drift_time_constant_s`` and at most ``drift_max_rate_per_s`` strain per second per gauge
    (``drift_tracking`` switches both). The rates are in the channels' unit (the controller
    tracks forces in N with this class).
    """

    window_samples: int = 200
    drift_tracking: bool = True
    drift_time_constant_s: float = 20.0
    drift_max_rate_per_s: float = 2e-7
    holdoff_s: float = 0.5
    free_opening_margin_m: float = 0.010
    free_stroke_fraction: float = 0.75
    motion_min_m: float = 0.001
    flat_tolerance_n: float = 0.5
    flat_sigmas: float = 6.0
    startup_s: float = 1.0
    free_time_constant_s: float = 0.5

    def check(self) -> str | None:
        if self.window_samples < 1:
            return f'window_samples={self.window_samples} must be >= 1'
        for name in ('drift_time_constant_s', 'drift_max_rate_per_s', 'holdoff_s',
                     'free_opening_margin_m', 'motion_min_m', 'flat_tolerance_n',
                     'flat_sigmas', 'startup_s', 'free_time_constant_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                return f'{name}={value} must be finite and >= 0'
        if not 0.0 <= self.free_stroke_fraction <= 1.0:
            return f'free_stroke_fraction={self.free_stroke_fraction} must be in [0, 1]'
        return None


@dataclass(frozen=True)
class FreeOpening:
    """The opening from which the fingers are free of any expected object: the object's width
    plus ``free_opening_margin_m``, or with no width known the open part of the stroke."""

    threshold_m: float
    object_width_m: float | None
    stroke_fraction: float

    @classmethod
    def of(cls, config: TareConfig, stroke: StrokeParams,
           object_width_m: float | None) -> FreeOpening:
        if object_width_m is not None:
            return cls(object_width_m + config.free_opening_margin_m, object_width_m,
                       config.free_stroke_fraction)
        span_m = stroke.max_opening_m - stroke.min_opening_m
        return cls(stroke.min_opening_m + config.free_stroke_fraction * span_m, None,
                   config.free_stroke_fraction)

    def free(self, opening_m: float | None) -> bool:
        return opening_m is not None and math.isfinite(opening_m) and \
            opening_m >= self.threshold_m

    def basis(self) -> str:
        """Where the threshold comes from, for replies."""
        if self.object_width_m is not None:
            return f'object {self.object_width_m * 1e3:.4g} mm'
        return (f'no object width set: the open {100.0 * (1.0 - self.stroke_fraction):.0f} % '
                f'of the stroke, from {self.threshold_m * 1e3:.1f} mm')


@dataclass(frozen=True)
class WindowEvidence:
    """The last readings seen for evidence: the opening's range and each finger's force change
    (the spread of the means of the window's chunks, N) against the noise ``tolerance_n``.
    Openings are NaN when a sample carried none."""

    samples: int
    opening_first_m: float
    opening_last_m: float
    opening_min_m: float
    opening_max_m: float
    force_change_n: tuple[float, float]
    tolerance_n: float
    motion_min_m: float

    @property
    def moved_m(self) -> float:
        moved = self.opening_max_m - self.opening_min_m
        return moved if math.isfinite(moved) else 0.0

    @property
    def moving(self) -> bool:
        return self.moved_m > self.motion_min_m

    @property
    def flat(self) -> bool:
        return all(change <= self.tolerance_n for change in self.force_change_n)

    @property
    def moving_free(self) -> bool:
        """The fingers moved and no force changed: free by their motion."""
        return self.moving and self.flat

    @property
    def moving_contact(self) -> bool:
        """A force changed with the opening: evidence of contact."""
        return self.moving and not self.flat


class FreedomMonitor:
    """The evidence in the last ``window_samples`` samples that the fingers are free, or touch.

    Feed every valid sample's opening and the fingers' eq. 4.45 forces (on any zero: only
    changes count); the motion evidence is judged every chunk (an eighth of the window) on at
    least two chunks. ``force_sd_n`` is one sample's F_z noise (one finger, one standard
    deviation)."""

    CHUNKS = 8

    def __init__(self, config: TareConfig, free_opening: FreeOpening, force_sd_n: float) -> None:
        self.config = config
        self.free_opening = free_opening
        self.chunk_samples = max(1, config.window_samples // self.CHUNKS)
        self._tolerance_n = max(config.flat_tolerance_n,
                                config.flat_sigmas * force_sd_n / math.sqrt(self.chunk_samples))
        self._openings: deque[float] = deque(maxlen=config.window_samples)
        self._forces: deque[tuple[float, float]] = deque(maxlen=config.window_samples)
        self._since_judged = 0
        self._latest: WindowEvidence | None = None
        self._far = False

    def observe(self, opening_m: float | None, force_z_n) -> None:
        opening = math.nan if opening_m is None else float(opening_m)
        self._openings.append(opening)
        self._forces.append((float(force_z_n[0]), float(force_z_n[1])))
        self._far = self.free_opening.free(opening)
        self._since_judged += 1
        if self._since_judged >= self.chunk_samples:
            self._since_judged = 0
            self._latest = self.window(minimum_chunks=2)

    @property
    def moving_contact(self) -> bool:
        """A force changed with the opening in the last judged window."""
        return self._latest is not None and self._latest.moving_contact

    @property
    def free_by(self) -> TareEvidence | None:
        """Independent evidence that the fingers are free now: the opening (this sample) or
        their motion (the last judged window); None without it or with a force that changed
        with the opening."""
        if self.moving_contact:
            return None
        if self._far:
            return TareEvidence.FREE_BY_OPENING
        if self._latest is not None and self._latest.moving_free:
            return TareEvidence.FREE_BY_MOTION
        return None

    def window(self, minimum_chunks: int = 1) -> WindowEvidence | None:
        """The evidence of the last whole chunks of the window (None: fewer than
        ``minimum_chunks``)."""
        chunks = len(self._forces) // self.chunk_samples
        if chunks < max(minimum_chunks, 1):
            return None
        used = chunks * self.chunk_samples
        forces = np.asarray(self._forces)[-used:]
        openings = np.asarray(self._openings)[-used:]
        means = forces.reshape(chunks, self.chunk_samples, 2).mean(axis=1)
        change = means.max(axis=0) - means.min(axis=0)
        return WindowEvidence(
            samples=used,
            opening_first_m=float(openings[0]),
            opening_last_m=float(openings[-1]),
            opening_min_m=float(np.min(openings)),
            opening_max_m=float(np.max(openings)),
            force_change_n=(float(change[0]), float(change[1])),
            tolerance_n=self._tolerance_n,
            motion_min_m=self.config.motion_min_m,
        )


class ZeroTracker:
    """Per-channel offsets: set by the start-up zero or a tare, followed by the tracker.

    The channels are the eight gauges (strain) in the estimator, the two fingers' holding
    forces (N) in the controller; ``config``'s rate is in the channels' unit per second.
    ``reference`` says how the offsets were last set on a known-free state (None: never, the
    offsets are the nominal zero)."""

    def __init__(self, config: TareConfig | None = None, channels: int = GAUGE_COUNT) -> None:
        self.config = config or TareConfig()
        reason = self.config.check()
        if reason:
            raise ValueError(reason)
        self.offsets = np.zeros(channels)
        self.tared_offsets = np.zeros(channels)
        self.tare_stamp_s: float | None = None
        self.followed_s: float | None = None  # when the offsets last met the gauges' zero
        self.reference: str | None = None
        self.startup_done = False
        self._window: deque[np.ndarray] = deque(maxlen=self.config.window_samples)
        self._free_readings = 0  # the window's latest readings taken with no finger touching
        self._last_stamp_s: float | None = None
        self._free_since_s: float | None = None
        self._startup_sum = np.zeros(channels)
        self._startup_count = 0
        self._startup_free_s = 0.0
        self._startup_last_s: float | None = None
        self.reference_samples = 0   # readings the free reference averages (0: none)
        # the offsets' noise variance in units of one reading's: 1 / readings averaged
        self.variance_share = math.inf

    @property
    def drift(self) -> np.ndarray:
        """How far the tracker has moved each offset since the last zero (strain)."""
        return self.offsets - self.tared_offsets

    @property
    def referenced(self) -> bool:
        """Whether the offsets are the readings of a known-free state."""
        return self.reference is not None

    @property
    def window_readings(self) -> int:
        return len(self._window)

    @property
    def free_window_readings(self) -> int:
        """How many of the window's latest readings were taken with no finger touching."""
        return min(self._free_readings, len(self._window))

    def record(self, raw_strain: np.ndarray, touching: bool = False) -> None:
        """Keep a valid raw reading for the next tare; ``touching``: a finger touched when it
        was taken (a tare on evidence uses only the readings since the last touch)."""
        self._window.append(np.array(raw_strain, dtype=float))
        self._free_readings = 0 if touching else self._free_readings + 1

    def startup(self, stamp_s: float, reading: np.ndarray, evidence: TareEvidence) -> None:
        """One sample of the start-up zero, the fingers free by ``evidence``: the offsets
        become the mean of the free samples so far; the zero is done once the consecutive free
        samples span ``startup_s`` in all (a sample without evidence: :meth:`startup_pause`)."""
        if self.startup_done:
            return
        if self._startup_last_s is not None:
            self._startup_free_s += max(stamp_s - self._startup_last_s, 0.0)
        self._startup_last_s = stamp_s
        self._startup_sum = self._startup_sum + reading
        self._startup_count += 1
        self.offsets = self._startup_sum / self._startup_count
        self.tared_offsets = self.offsets.copy()
        self.followed_s = stamp_s
        self.reference_samples = self._startup_count
        self.variance_share = 1.0 / self._startup_count
        self.startup_done = self._startup_free_s >= self.config.startup_s
        state = 'the start-up zero' if self.startup_done else 'the provisional start-up zero'
        self.reference = (f'{state} on {self._startup_count} readings to t={stamp_s:.2f} s '
                          f'(fingers free by {EVIDENCE_TEXT[evidence]})')

    def startup_pause(self) -> None:
        """A sample without evidence of free fingers: the start-up zero's free span ends."""
        self._startup_last_s = None

    def zero_on_window(self, stamp_s: float, reference: str) -> int:
        """A tare: the offsets become the mean of the recorded window; returns its size."""
        self.offsets = np.mean(np.stack(self._window), axis=0)
        self.tared_offsets = self.offsets.copy()
        self.tare_stamp_s = stamp_s
        self.followed_s = stamp_s
        self.reference = reference
        self.reference_samples = len(self._window)
        self.variance_share = 1.0 / len(self._window)
        self.startup_done = True
        return len(self._window)

    def tare(self, stamp_s: float, in_contact: tuple[bool, bool]) -> tuple[bool, str]:
        """Zero on the recent readings when the caller says no finger touches; (ok, coded
        message a person can act on). The estimator judges the evidence (:func:`judge_tare`)
        and calls :meth:`zero_on_window`."""
        touching = [f'finger {i + 1}' for i in range(2) if in_contact[i]]
        if touching:
            return False, coded(TareRefusal.IN_CONTACT, (
                f'tare refused: {" and ".join(touching)} in contact; open the gripper '
                'so that no finger touches, then tare'))
        have, need = len(self._window), self.config.window_samples
        if have < need:
            return False, coded(TareRefusal.TOO_FEW_READINGS,
                                f'tare refused: {have} valid readings of the {need} needed; '
                                'retry shortly')
        self.zero_on_window(stamp_s, f'the tare at t={stamp_s:.2f} s')
        return True, coded(TareEvidence.FREE_BY_REFERENCE,
                           f'tared on {need} readings: no finger in contact')

    def track(self, stamp_s: float, raw_strain: np.ndarray, any_contact: bool,
              fast: bool = False) -> None:
        """Tracking step: call once per valid sample with the (filtered) raw reading.

        ``any_contact``: a finger touches (or the offsets must not move): no tracking, and the
        hold-off restarts. ``fast``: the fingers are free by independent evidence (the opening,
        their motion): time constant ``free_time_constant_s`` without rate limit, else the slow
        drift tracking."""
        dt = 0.0 if self._last_stamp_s is None else max(stamp_s - self._last_stamp_s, 0.0)
        self._last_stamp_s = stamp_s
        if any_contact:
            self._free_since_s = None
            return
        if self._free_since_s is None:
            self._free_since_s = stamp_s
        if not self.config.drift_tracking or stamp_s - self._free_since_s < self.config.holdoff_s:
            return
        tau = self.config.free_time_constant_s if fast else self.config.drift_time_constant_s
        gain = dt / (tau + dt) if tau + dt > 0.0 else 1.0
        step = gain * (raw_strain - self.offsets)
        if not fast:
            limit = self.config.drift_max_rate_per_s * dt
            step = np.clip(step, -limit, limit)
        self.offsets = self.offsets + step
        # an exponential average of the readings: its noise settles at gain / (2 - gain)
        self.variance_share = (gain ** 2 + (1.0 - gain) ** 2 * self.variance_share
                               if gain < 1.0 else 1.0)
        self.followed_s = stamp_s


def _fingers(indices) -> str:
    return ' and '.join(f'finger {i + 1}' for i in indices)


def judge_tare(*, readings: int, needed: int, window: WindowEvidence | None,
               free_opening: FreeOpening, referenced: bool, in_contact, rise_n,
               on_threshold_n: float, reference: str | None,
               user_word: bool = False) -> tuple[TareEvidence | TareRefusal, str]:
    """The verdict on a tare request: (evidence, what it was) or (refusal, why, what to do).

    ``window``: the evidence of the tare window; ``in_contact`` / ``rise_n``: the contact
    detector's state and each finger's F_z against the free reference (or, unreferenced, the
    nominal zero). In order: a rise against the free reference (unless on the user's word);
    a force that changed with the opening (idem); too few readings (on evidence: since a
    finger last touched); the user's word; evidence of free fingers (the opening, their
    motion, the free reference); else no evidence."""
    touching = [i for i in range(2) if referenced and in_contact[i] and not user_word]
    if touching:
        risen = ' and '.join(f'{float(rise_n[i]):.2f} N' for i in touching)
        return TareRefusal.IN_CONTACT, (
            f'tare refused: {_fingers(touching)} in contact: F_z rose by {risen} against the '
            f'free reference ({reference}); open the gripper so that no finger touches, '
            'then tare')
    if not user_word and window is not None and window.moving_contact:
        changed = [i for i in range(2) if window.force_change_n[i] > window.tolerance_n]
        by = ' and '.join(f'{window.force_change_n[i]:.2f} N' for i in changed)
        return TareRefusal.IN_CONTACT, (
            f'tare refused: the force of {_fingers(changed)} changed by {by} while the opening '
            f'moved {window.moved_m * 1e3:.1f} mm (a touch or a release within the last '
            f'{window.samples} readings); tare again once the fingers have been free for '
            f'{needed} readings')
    if readings < needed:
        return TareRefusal.TOO_FEW_READINGS, (
            f'tare refused: {readings} valid readings of the {needed} needed'
            f'{"" if user_word else " since a finger last touched"}; retry shortly')
    rises = f'{float(rise_n[0]):+.2f} N, {float(rise_n[1]):+.2f} N'
    if user_word:
        against = f'the free reference ({reference})' if referenced else \
            "the gauges' nominal zero"
        return TareEvidence.FREE_BY_USER, (
            f"{EVIDENCE_TEXT[TareEvidence.FREE_BY_USER]} (tare_free) that no finger touches; "
            f'F_z read {rises} against {against}')
    if window is not None and free_opening.free(window.opening_min_m):
        return TareEvidence.FREE_BY_OPENING, (
            f'{EVIDENCE_TEXT[TareEvidence.FREE_BY_OPENING]} '
            f'({window.opening_min_m * 1e3:.1f} mm, {free_opening.basis()})')
    if window is not None and window.moving_free:
        spread = ', '.join(f'{c:.2f} N' for c in window.force_change_n)
        return TareEvidence.FREE_BY_MOTION, (
            f'{EVIDENCE_TEXT[TareEvidence.FREE_BY_MOTION]} (the opening moved '
            f'{window.moved_m * 1e3:.1f} mm, {window.opening_first_m * 1e3:.1f} to '
            f'{window.opening_last_m * 1e3:.1f} mm, while the forces stayed within {spread})')
    if referenced:
        return TareEvidence.FREE_BY_REFERENCE, (
            f'{EVIDENCE_TEXT[TareEvidence.FREE_BY_REFERENCE]} (no F_z rise above '
            f'{on_threshold_n:.2f} N against {reference}: {rises})')
    if window is None or not math.isfinite(window.opening_min_m):
        opening = 'the readings carry no opening'
        moved = ''
    else:
        opening = (f'the opening {window.opening_min_m * 1e3:.1f} mm is below '
                   f'{free_opening.threshold_m * 1e3:.1f} mm ({free_opening.basis()})')
        moved = (f', the fingers moved {window.moved_m * 1e3:.1f} mm (not more than '
                 f'{window.motion_min_m * 1e3:.1f} mm)')
    return TareRefusal.NO_EVIDENCE, (
        f'tare refused: no evidence that the fingers are free: {opening}{moved}, and there is '
        f"no free reference yet (F_z reads {rises} against the gauges' nominal zero: contact "
        'or zero offsets); open the gripper or move the fingers, or call tare_free if nothing '
        'touches them')
