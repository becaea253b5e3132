"""Raw sensor codes to SI: potentiometer counts to metres, strain A/D codes to strain.

ROS-free. Conversions happen here once, at the edge (STYLE: SI inside). A backend delivers a
:class:`RawSample` - what the hardware's converters read - and :class:`Calibration` turns it
into the opening (eq. 5.47) and the eight strains (eq. 5.48 with a per-gauge offset and gain).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gripper_description.description import GAUGE_COUNT, BridgeParams, PotentiometerParams


@dataclass(frozen=True)
class RawSample:
    """One sample as the converters read it.

    ``strain_codes`` are the signed A/D codes of the eight amplified bridge outputs;
    ``armature_voltage_v`` is the voltage the device reports applying; ``stamp_s`` the
    sampling time on the backend's clock (monotonic seconds).
    """

    sequence: int
    stamp_s: float
    potentiometer_counts: int
    strain_codes: np.ndarray
    armature_voltage_v: float = 0.0


@dataclass(frozen=True)
class CalibratedSample:
    """A sample in SI units."""

    raw: RawSample
    opening_m: float
    bridge_voltage_v: np.ndarray
    strain: np.ndarray


@dataclass
class Calibration:
    """Potentiometer (eq. 5.47) and bridge (eq. 5.48) calibration with per-gauge corrections.

    strain_i = gain_i * (4 dV_i / (V GF)) - offset_i, with dV_i = code_i * adc_step_v.
    """

    potentiometer: PotentiometerParams
    bridge: BridgeParams
    strain_offset: np.ndarray = field(default_factory=lambda: np.zeros(GAUGE_COUNT))
    strain_gain: np.ndarray = field(default_factory=lambda: np.ones(GAUGE_COUNT))

    def __post_init__(self) -> None:
        self.strain_offset = np.asarray(self.strain_offset, dtype=float)
        self.strain_gain = np.asarray(self.strain_gain, dtype=float)
        for name, values in (('strain_offset', self.strain_offset),
                             ('strain_gain', self.strain_gain)):
            if values.shape != (GAUGE_COUNT,):
                raise ValueError(f'{name} needs {GAUGE_COUNT} values, got {values.size}')
            if not np.all(np.isfinite(values)):
                raise ValueError(f'{name} must be finite, got {values.tolist()}')

    def opening_m(self, counts: int) -> float:
        return self.potentiometer.opening_m(counts)

    def apply(self, raw: RawSample) -> CalibratedSample:
        codes = np.asarray(raw.strain_codes, dtype=float)
        bridge_voltage_v = codes * self.bridge.adc_step_v
        strain = (self.strain_gain * self.bridge.strain_from_voltage(bridge_voltage_v)
                  - self.strain_offset)
        return CalibratedSample(raw=raw, opening_m=self.opening_m(raw.potentiometer_counts),
                                bridge_voltage_v=bridge_voltage_v, strain=strain)


class RateEstimator:
    """Opening rate from successive openings: a first-order low-pass of the finite difference.

    rate_k = rate_{k-1} + (dt / (tau + dt)) ((x_k - x_{k-1}) / dt - rate_{k-1})

    The potentiometer's 0.069 mm resolution makes the raw difference noisy at high sample
    rates; ``time_constant_s`` trades lag against noise.
    """

    def __init__(self, time_constant_s: float = 0.02) -> None:
        if not (math.isfinite(time_constant_s) and time_constant_s >= 0.0):
            raise ValueError(f'time_constant_s must be >= 0, got {time_constant_s}')
        self.time_constant_s = time_constant_s
        self.reset()

    def reset(self) -> None:
        self._last: tuple[float, float] | None = None
        self.rate_m_per_s = 0.0

    def update(self, stamp_s: float, opening_m: float) -> float:
        if self._last is not None:
            dt = stamp_s - self._last[0]
            if dt > 0.0:
                raw_rate = (opening_m - self._last[1]) / dt
                gain = dt / (self.time_constant_s + dt)
                self.rate_m_per_s += gain * (raw_rate - self.rate_m_per_s)
        self._last = (stamp_s, opening_m)
        return self.rate_m_per_s
