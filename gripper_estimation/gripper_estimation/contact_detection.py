"""Per-finger contact detection: a rise of the holding force against the free reference.

ROS-free. Contact is a change, not a level: the gauges' zero offsets alone read as newtons of
F_z (eq. 4.45), so a finger is in contact once its F_z (filtered) has risen above the free
reference, its F_z at the last known-free state (:mod:`tare`), by more than ``on_threshold_n``,
and stays in contact until the rise falls below ``off_threshold_n``; the gap between the two
keeps gauge noise from toggling the state. Until a free reference exists the reference is the
gauges' nominal zero (F_z = 0, ``referenced`` False): contact is then judged on the level, as
well as it can be, and is no evidence for a tare.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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

    def __init__(self, config: ContactDetectionConfig | None = None) -> None:
        self.config = config or ContactDetectionConfig()
        reason = self.config.check()
        if reason:
            raise ValueError(reason)
        self.in_contact = [False, False]
        self.reference_n = np.zeros(2)
        self.referenced = False
        self.rise_n = np.zeros(2)

    def reset(self) -> None:
        """Both fingers out of contact (the reference stays)."""
        self.in_contact = [False, False]

    def set_reference(self, force_z_n, *, referenced: bool = True) -> None:
        """The fingers' F_z at the last known-free state (N, on the zero the forces given to
        :meth:`update` are on); ``referenced=False``: the gauges' nominal zero, no known-free
        state."""
        self.reference_n = np.array([float(force_z_n[0]), float(force_z_n[1])])
        self.referenced = bool(referenced)

    def update(self, force_z_n) -> tuple[bool, bool]:
        """Feed each finger's F_z (N); returns the contact state of finger 1 and finger 2."""
        for i in range(2):
            rise = float(force_z_n[i]) - float(self.reference_n[i])
            self.rise_n[i] = rise
            if self.in_contact[i]:
                self.in_contact[i] = rise >= self.config.off_threshold_n
            else:
                self.in_contact[i] = rise > self.config.on_threshold_n
        return self.in_contact[0], self.in_contact[1]
