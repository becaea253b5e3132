"""Has the plant drifted from the model? A check on ordinary moves, for /diagnostics.

ROS-free. The positioner's law rests on c1 and c2 (eq. 2.16, described or identified). Their
ratio c1 / c2 sets the speed a steady voltage gives, c1 U / c2 (eq. 3.22 as t grows), and
c2 sets how soon it is reached. On every stretch of an ordinary move with the voltage steady
near its limit (``min_voltage_fraction`` of U), from ``settle_s`` into it on, the measured
speed is compared with the model's own speed for that stretch: from the speed v0 measured
where the voltage became steady, v(t) = c1 U / c2 + (v0 - c1 U / c2) exp(-c2 t) (eq. 2.16
under a constant voltage). Its transient counts, so a short move, whose stretch ends before
the speed has settled, is judged as a long one is. A plant that has drifted from the model
(wear, temperature, a replaced motor) shows a ratio away from 1. The speed estimate is noisy
(about 20 % from sample to sample at 500 Hz), so a stretch counts only with
``min_compared_s`` of samples compared, and the verdict is the mean over all samples of the
last ``stretches`` that counted; it says when that lies more than ``tolerance_fraction`` from
1. Friction alone puts it 1-5 % low (U_c / U, 0.25-1.1 V of 24 V), and the viscous friction
a few per cent more, inside the tolerance.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass

from gripper_control.time_optimal import PlantModel


@dataclass(frozen=True)
class PlantCheckConfig:
    min_voltage_fraction: float = 0.9
    settle_s: float = 0.3            # how long into a stretch the comparison starts
    # a stretch counts with this much compared (the speed estimate is noisy, ~20 % a sample)
    min_compared_s: float = 0.2
    tolerance_fraction: float = 0.1
    stretches: int = 5               # the verdict is the mean of the last this many


@dataclass(frozen=True)
class PlantVerdict:
    speed_ratio: float               # measured / predicted steady speed; NaN before any
    stretches: int
    drifted: bool
    text: str


class PlantCheck:
    """Feed each control step (:meth:`update`); read :meth:`verdict`."""

    def __init__(self, model: PlantModel, config: PlantCheckConfig | None = None) -> None:
        self.model = model
        self.config = config or PlantCheckConfig()
        self._steady_since_s: float | None = None
        self._voltage_v = 0.0
        self._start_speed_m_per_s = 0.0   # measured where the stretch began
        self._sum_ratio = 0.0
        self._count = 0
        self._compared_s = 0.0            # of the stretch so far
        # (sum of ratios, samples) of the last stretches that counted
        self._stretches: collections.deque[tuple[float, int]] = collections.deque(
            maxlen=self.config.stretches)

    def update(self, time_s: float, applied_v: float, speed_m_per_s: float,
               positioning: bool) -> None:
        cfg = self.config
        limit_v = self.model.max_voltage_v
        steady = positioning and abs(applied_v) >= cfg.min_voltage_fraction * limit_v and (
            self._steady_since_s is None or abs(applied_v - self._voltage_v) <= 0.01 * limit_v)
        if not steady:
            self._close_stretch()
            return
        if self._steady_since_s is None:
            self._steady_since_s, self._voltage_v = time_s, applied_v
            self._start_speed_m_per_s = speed_m_per_s
        elapsed_s = time_s - self._steady_since_s
        if elapsed_s >= cfg.settle_s:
            self._sum_ratio += speed_m_per_s / self._predicted_speed(applied_v, elapsed_s)
            self._count += 1
            self._compared_s = elapsed_s - cfg.settle_s

    def _predicted_speed(self, voltage_v: float, elapsed_s: float) -> float:
        """The model's speed ``elapsed_s`` into the stretch (module docstring)."""
        steady = self.model.free_speed_m_per_s(voltage_v)
        return steady + (self._start_speed_m_per_s - steady) * math.exp(
            -self.model.c2_per_s * elapsed_s)

    def _close_stretch(self) -> None:
        if self._count and self._compared_s >= self.config.min_compared_s:
            self._stretches.append((self._sum_ratio, self._count))
        self._steady_since_s, self._sum_ratio, self._count = None, 0.0, 0
        self._compared_s = 0.0

    def verdict(self) -> PlantVerdict:
        if not self._stretches:
            return PlantVerdict(math.nan, 0, False, 'no steady stretch of a move yet')
        # every compared sample weighs alike: a long stretch is more evidence than a short one
        ratio = math.fsum(total for total, _ in self._stretches) / sum(
            count for _, count in self._stretches)
        drifted = abs(ratio - 1.0) > self.config.tolerance_fraction
        text = (f'steady speed {ratio:.1%} of the model\'s c1 U / c2 over the last '
                f'{len(self._stretches)} moves')
        if drifted:
            text += (f': more than {self.config.tolerance_fraction:.0%} off, the plant has '
                     'drifted from the model (run gripper identify)')
        return PlantVerdict(ratio, len(self._stretches), drifted, text)
