"""Sensor fault detection for the driver. ROS-free.

A fault stops motion (the driver's :class:`~gripper_driver.safety.CommandGuard` outputs zero)
and is reported with a :class:`SensorFault` code and a sentence, published as
``"<code>: <text>"`` (:func:`~gripper_common.reasons.parse_coded` reads it back). Causes
checked on every cycle:

- ``link_lost``: the backend reports its link down (serial port lost, garbled stream);
- ``stale``: no new sample for ``stale_timeout_s``;
- ``malformed_sample``: a sample without exactly eight strain channels;
- ``potentiometer_out_of_range``: potentiometer counts outside 0 to full scale;
- ``saturated``: a strain channel at the A/D's limit code (open or overloaded);
- ``frozen``: the whole sample (potentiometer and all eight strain codes) identical for
  ``frozen_samples`` samples in a row - the strain A/D's noise makes that impossible for a
  live converter;
- ``gauge_stuck``: one strain channel identical for ``frozen_samples`` while the others vary.

A fault clears when its cause has been absent for ``recovery_s``. Before the first sample the
monitor blocks motion (``no_sample``: 'waiting for the first sample') without counting a fault.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from gripper_common.reasons import coded
from gripper_driver.calibration import RawSample


class SensorFault(enum.StrEnum):
    """Why the monitor blocks motion."""

    NO_SAMPLE = 'no_sample'
    LINK_LOST = 'link_lost'
    STALE = 'stale'
    MALFORMED_SAMPLE = 'malformed_sample'
    POTENTIOMETER_OUT_OF_RANGE = 'potentiometer_out_of_range'
    SATURATED = 'saturated'
    FROZEN = 'frozen'
    GAUGE_STUCK = 'gauge_stuck'


Cause = tuple[SensorFault, str]


@dataclass(frozen=True)
class FaultConfig:
    stale_timeout_s: float = 0.2
    frozen_samples: int = 50
    recovery_s: float = 0.5
    counts_max: int = 1023
    strain_code_min: int = -32768
    strain_code_max: int = 32767


class SensorFaultMonitor:
    """Tracks the samples of one backend and says whether, and why, the sensors are faulty."""

    def __init__(self, config: FaultConfig) -> None:
        self.config = config
        self._last_sample_s: float | None = None
        self._last_sequence: int | None = None
        self._previous: RawSample | None = None
        self._same_count = np.zeros(9, dtype=int)
        self._sample_cause: Cause | None = None
        self._cause_seen_s: float | None = None
        self.active = False
        self.code: SensorFault | None = None
        self.detail = ''
        self.fault_count = 0

    @property
    def reason(self) -> str:
        """The active fault as published, ``"<code>: <detail>"``; '' without one."""
        return coded(self.code, self.detail) if self.code is not None else ''

    def observe(self, sample: RawSample, now_s: float) -> None:
        """Take one new sample into account."""
        self._last_sample_s = now_s
        self._last_sequence = sample.sequence
        if self._previous is not None:
            same = np.concatenate((
                [sample.potentiometer_counts == self._previous.potentiometer_counts],
                np.asarray(sample.strain_codes) == np.asarray(self._previous.strain_codes)))
            self._same_count = np.where(same, self._same_count + 1, 0)
        self._previous = sample
        self._sample_cause = self._check(sample)

    def _check(self, sample: RawSample) -> Cause | None:
        config = self.config
        codes = np.asarray(sample.strain_codes)
        if codes.shape != (8,):
            return (SensorFault.MALFORMED_SAMPLE,
                    f'sample carries {codes.size} strain channels, expected 8')
        if not 0 <= sample.potentiometer_counts <= config.counts_max:
            return (SensorFault.POTENTIOMETER_OUT_OF_RANGE,
                    f'potentiometer reading {sample.potentiometer_counts} outside '
                    f'0-{config.counts_max}')
        saturated = np.flatnonzero((codes <= config.strain_code_min) |
                                   (codes >= config.strain_code_max))
        if saturated.size:
            return (SensorFault.SATURATED, 'strain gauge ' +
                    ', '.join(str(i + 1) for i in saturated) + ' saturated (open or overloaded)')
        limit = config.frozen_samples
        if np.all(self._same_count >= limit):
            return SensorFault.FROZEN, f'sensor data frozen: {limit} identical samples'
        stuck = np.flatnonzero(self._same_count[1:] >= limit)
        if stuck.size and stuck.size < 8:
            return (SensorFault.GAUGE_STUCK, 'strain gauge ' +
                    ', '.join(str(i + 1) for i in stuck) + f' stuck: {limit} identical readings')
        return None

    def update(self, now_s: float, link_ok: bool, link_detail: str = '') -> bool:
        """Evaluate all causes now; return whether a fault is active."""
        if self._last_sample_s is None:
            # Not a fault yet: motion is blocked until data arrives, and clears on the first sample.
            self.active = True
            self.code = SensorFault.NO_SAMPLE
            self.detail = 'waiting for the first sample' + (
                '' if link_ok else f' (link: {link_detail or "down"})')
            self._cause_seen_s = None
            return True
        cause: Cause | None = None
        if not link_ok:
            cause = (SensorFault.LINK_LOST,
                     f'link lost: {link_detail}' if link_detail else 'link lost')
        elif self._last_sample_s is None or now_s - self._last_sample_s > \
                self.config.stale_timeout_s:
            cause = (SensorFault.STALE, 'sensor data stale: no sample for more than '
                     f'{self.config.stale_timeout_s} s')
        elif self._sample_cause:
            cause = self._sample_cause
        if cause is not None:
            if not self.active:
                self.fault_count += 1
            self.active = True
            self.code, self.detail = cause
            self._cause_seen_s = now_s
        elif self.active and (self._cause_seen_s is None or
                              now_s - self._cause_seen_s >= self.config.recovery_s):
            self.active = False
            self.code, self.detail = None, ''
        return self.active
