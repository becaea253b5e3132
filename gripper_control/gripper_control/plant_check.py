"""Has the plant drifted from the model? A check on ordinary moves, for /diagnostics.

ROS-free. The positioner's law rests on c1 and c2 (eq. 2.16, described or identified). Their
ratio c1 / c2 sets the speed a steady voltage gives, c1 U / c2 (eq. 3.22 as t grows), and
c2 sets how soon it is reached. On every stretch of an ordinary move with the voltage steady
near its limit (``min_voltage_fraction`` of U for ``settle_s``, so the transient has died
out), the measured speed is compared with that prediction. A plant that has drifted from the
model (wear, temperature, a replaced motor) shows a ratio away from 1. The check reports the
last stretches' mean and says when it lies more than ``tolerance_fraction`` from 1. Friction
alone puts it 1-5 % low (U_c / U, 0.25-1.1 V of 24 V), inside the tolerance.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass

from gripper_control.time_optimal import PlantModel


@dataclass(frozen=True)
class PlantCheckConfig:
    min_voltage_fraction: float = 0.9
    settle_s: float = 0.3            # about 3 time constants 1 / c2 after the voltage settles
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
        self._sum_ratio = 0.0
        self._count = 0
        self._ratios: collections.deque[float] = collections.deque(maxlen=self.config.stretches)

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
        if time_s - self._steady_since_s >= cfg.settle_s:
            self._sum_ratio += speed_m_per_s / self.model.free_speed_m_per_s(applied_v)
            self._count += 1

    def _close_stretch(self) -> None:
        if self._count:
            self._ratios.append(self._sum_ratio / self._count)
        self._steady_since_s, self._sum_ratio, self._count = None, 0.0, 0

    def verdict(self) -> PlantVerdict:
        if not self._ratios:
            return PlantVerdict(math.nan, 0, False, 'no steady stretch of a move yet')
        ratio = sum(self._ratios) / len(self._ratios)
        drifted = abs(ratio - 1.0) > self.config.tolerance_fraction
        text = (f'steady speed {ratio:.1%} of the model\'s c1 U / c2 over the last '
                f'{len(self._ratios)} moves')
        if drifted:
            text += (f': more than {self.config.tolerance_fraction:.0%} off, the plant has '
                     'drifted from the model (run gripper identify)')
        return PlantVerdict(ratio, len(self._ratios), drifted, text)
