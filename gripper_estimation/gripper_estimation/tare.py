"""Gauge zero: tare from a window of readings and slow zero-drift tracking out of contact.

ROS-free. The estimator subtracts per-gauge offsets from the calibrated strains. ``tare``
sets them to the mean of the last readings (refused while a finger touches, since the offset
would swallow the contact); :class:`ZeroTracker` follows the zero drift the report names
(§4.2) while neither finger touches: a first-order low-pass of the no-contact reading into the
offsets, ``offset += clip(dt / (tau + dt) (reading - offset), +-max_rate dt)``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from gripper_description.description import GAUGE_COUNT


@dataclass(frozen=True)
class TareConfig:
    """Tare window and zero-drift tracking.

    ``window_samples`` readings are averaged by a tare; drift tracking runs once no finger has
    touched for ``holdoff_s``, with time constant ``drift_time_constant_s`` and at most
    ``drift_max_rate_per_s`` strain per second per gauge (``drift_tracking`` switches it).
    """

    window_samples: int = 200
    drift_tracking: bool = True
    drift_time_constant_s: float = 20.0
    drift_max_rate_per_s: float = 2e-7
    holdoff_s: float = 0.5

    def check(self) -> str | None:
        if self.window_samples < 1:
            return f'window_samples={self.window_samples} must be >= 1'
        for name in ('drift_time_constant_s', 'drift_max_rate_per_s', 'holdoff_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                return f'{name}={value} must be finite and >= 0'
        return None


class ZeroTracker:
    """Per-channel offsets: set by tare, nudged by the drift tracker.

    The channels are the eight gauges (strain) in the estimator, the two fingers' holding
    forces (N) in the controller; ``config``'s rate is in the channels' unit per second."""

    def __init__(self, config: TareConfig | None = None, channels: int = GAUGE_COUNT) -> None:
        self.config = config or TareConfig()
        reason = self.config.check()
        if reason:
            raise ValueError(reason)
        self.offsets = np.zeros(channels)
        self.tared_offsets = np.zeros(channels)
        self.tare_stamp_s: float | None = None
        self._window: deque[np.ndarray] = deque(maxlen=self.config.window_samples)
        self._last_stamp_s: float | None = None
        self._free_since_s: float | None = None

    @property
    def drift(self) -> np.ndarray:
        """How far the tracker has moved each offset since the last tare (strain)."""
        return self.offsets - self.tared_offsets

    def record(self, raw_strain: np.ndarray) -> None:
        """Keep a valid raw reading for the next tare."""
        self._window.append(np.array(raw_strain, dtype=float))

    def tare(self, stamp_s: float, in_contact: tuple[bool, bool]) -> tuple[bool, str]:
        """Zero the gauges on the recent readings; (ok, message a person can act on)."""
        touching = [f'finger {i + 1}' for i in range(2) if in_contact[i]]
        if touching:
            return False, (
                f'tare refused: {" and ".join(touching)} in contact; open the gripper '
                'so that no finger touches, then tare'
            )
        have, need = len(self._window), self.config.window_samples
        if have < need:
            return False, f'tare refused: {have} valid readings of the {need} needed; retry shortly'
        self.offsets = np.mean(np.stack(self._window), axis=0)
        self.tared_offsets = self.offsets.copy()
        self.tare_stamp_s = stamp_s
        return True, f'tared on {need} readings'

    def track(self, stamp_s: float, raw_strain: np.ndarray, any_contact: bool) -> None:
        """Drift tracking step: call once per valid sample with the (filtered) raw reading."""
        dt = 0.0 if self._last_stamp_s is None else max(stamp_s - self._last_stamp_s, 0.0)
        self._last_stamp_s = stamp_s
        if any_contact:
            self._free_since_s = None
            return
        if self._free_since_s is None:
            self._free_since_s = stamp_s
        if not self.config.drift_tracking or stamp_s - self._free_since_s < self.config.holdoff_s:
            return
        tau = self.config.drift_time_constant_s
        gain = dt / (tau + dt) if tau + dt > 0.0 else 1.0
        limit = self.config.drift_max_rate_per_s * dt
        self.offsets = self.offsets + np.clip(gain * (raw_strain - self.offsets), -limit, limit)
