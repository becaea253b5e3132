"""Per-finger contact detection on the holding force with hysteresis.

ROS-free. A finger is in contact once its F_z (eq. 4.45, after tare and filtering) rises above
``on_threshold_n`` and stays in contact until it falls below ``off_threshold_n``; the gap
between the two keeps gauge noise from toggling the state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ContactDetectionConfig:
    """Hysteresis thresholds on F_z per finger, newtons (on > off >= 0)."""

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
    """Hysteresis switch for both fingers."""

    def __init__(self, config: ContactDetectionConfig | None = None) -> None:
        self.config = config or ContactDetectionConfig()
        reason = self.config.check()
        if reason:
            raise ValueError(reason)
        self.in_contact = [False, False]

    def reset(self) -> None:
        self.in_contact = [False, False]

    def update(self, force_z_n) -> tuple[bool, bool]:
        """Feed each finger's F_z (N); returns the contact state of finger 1 and finger 2."""
        for i in range(2):
            fz = float(force_z_n[i])
            if self.in_contact[i]:
                self.in_contact[i] = fz >= self.config.off_threshold_n
            else:
                self.in_contact[i] = fz > self.config.on_threshold_n
        return self.in_contact[0], self.in_contact[1]
