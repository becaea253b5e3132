"""Per-finger contact detection: a rise of the holding force against the free reference.

ROS-free. Contact is a change, not a level: the gauges' zero offsets alone read as newtons of
F_z (eq. 4.45), so a finger is in contact once its F_z (filtered) has risen above the free
reference, its F_z at the last known-free state (:mod:`tare`), by more than ``on_threshold_n``,
and stays in contact until the rise falls below ``off_threshold_n``; the gap between the two
keeps gauge noise from toggling the state. Neither threshold is ever below what the noise
alone reaches: with ``noise_n`` the standard deviation of the rise (a finger's F_z noise per
sample over the filter window and over the readings the reference averages), contact begins
above max(``on_threshold_n``, 5 ``noise_n``) and ends below max(``off_threshold_n``,
3 ``noise_n``) (5 sigma: about one false contact in days of 500 Hz samples; at the report's
0.8 uE, a 10-sample window and a 200-reading reference that is 2.8 N, at 0.2 uE 0.7 N). A
reference of a few readings (the start of the start-up zero) raises the thresholds until it
has more. Until a free reference exists the reference is the
gauges' nominal zero (F_z = 0, ``referenced`` False): contact is then judged on the level, as
well as it can be, and is no evidence for a tare.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# A finger's filtered F_z must rise this many of its noise standard deviations to touch, and
# fall below this many to leave.
ON_NOISE_SIGMAS = 5.0
OFF_NOISE_SIGMAS = 3.0


@dataclass(frozen=True)
class ContactDetectionConfig:
    """Hysteresis thresholds on the rise of F_z per finger, newtons (on > off >= 0)."""

    on_threshold_n: float = 1.0
    off_threshold_n: float = 0.5

    def check(self) -> str | None:
        """Why this configuration is unusable, or None."""
        for name in ('on_threshold_n', 'off_threshold_n'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                return f'{name}={value} must be finite and >= 0'
        if self.off_threshold_n >= self.on_threshold_n:
            return (
                f'off_threshold_n={self.off_threshold_n} must be below '
                f'on_threshold_n={self.on_threshold_n}'
            )
        return None


class ContactDetector:
    """Hysteresis switch for both fingers on the rise of F_z against the free reference."""

    def __init__(self, config: ContactDetectionConfig | None = None,
                 sample_noise_n: float = 0.0, window_samples: int = 1) -> None:
        """``sample_noise_n``: a finger's F_z noise per sample (N, 1 sigma); ``window_samples``
        the filter window the forces given to :meth:`update` average."""
        self.config = config or ContactDetectionConfig()
        reason = self.config.check()
        if reason:
            raise ValueError(reason)
        if not (math.isfinite(sample_noise_n) and sample_noise_n >= 0.0 and window_samples >= 1):
            raise ValueError(f'sample_noise_n={sample_noise_n} must be finite and >= 0, '
                             f'window_samples={window_samples} >= 1')
        self._sample_noise_n = float(sample_noise_n)
        self._window_samples = int(window_samples)
        self._thresholds(math.inf)
        self.in_contact = [False, False]
        self.reference_n = np.zeros(2)
        self.referenced = False
        self.rise_n = np.zeros(2)

    def reset(self) -> None:
        """Both fingers out of contact (the reference stays)."""
        self.in_contact = [False, False]

    def _thresholds(self, reference_samples: float) -> None:
        noise_n = self._sample_noise_n * math.sqrt(1.0 / self._window_samples
                                                   + 1.0 / max(reference_samples, 1.0))
        self.on_n = max(self.config.on_threshold_n, ON_NOISE_SIGMAS * noise_n)
        self.off_n = max(self.config.off_threshold_n, OFF_NOISE_SIGMAS * noise_n)

    def set_reference(self, force_z_n, *, referenced: bool = True,
                      samples: float = math.inf) -> None:
        """The fingers' F_z at the last known-free state (N, on the zero the forces given to
        :meth:`update` are on), an average of ``samples`` readings; ``referenced=False``: the
        gauges' nominal zero, no known-free state."""
        self.reference_n = np.array([float(force_z_n[0]), float(force_z_n[1])])
        self.referenced = bool(referenced)
        self._thresholds(samples)

    def update(self, force_z_n) -> tuple[bool, bool]:
        """Feed each finger's F_z (N); returns the contact state of finger 1 and finger 2."""
        for i in range(2):
            rise = float(force_z_n[i]) - float(self.reference_n[i])
            self.rise_n[i] = rise
            if self.in_contact[i]:
                self.in_contact[i] = rise >= self.off_n
            else:
                self.in_contact[i] = rise > self.on_n
        return self.in_contact[0], self.in_contact[1]
