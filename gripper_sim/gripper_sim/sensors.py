"""Sensor models: the potentiometer (eq. 5.47) and the eight strain channels (eq. 5.48) to codes.

ROS-free. The outputs are exactly what :class:`gripper_driver.calibration.RawSample` carries -
potentiometer counts and signed strain A/D codes - so the driver's ``Calibration`` turns them
back into SI. Every constant of the gripper comes from the description; the imperfections are
settings of :class:`SensorConfig`.

Strain channel, per gauge, in this order:

1. noiseless strain from the gauges (:mod:`gripper_sim.gauges`, SPEC §6);
2. misalignment and transverse sensitivity (default off): a gauge turned by theta on a
   uniaxial strain field reads eps (cos^2 theta - nu sin^2 theta); transverse sensitivity K_t
   scales the reading by (1 - nu K_t) / (1 - nu0 K_t), nu0 = 0.285 being the Poisson ratio at
   which the gauge factor is specified. Both act as per-gauge gain errors (the shear coupling
   of a misaligned gauge is neglected);
3. slow release (report §4.3, §5.3: the gauges keep reporting a large force for a short time
   after it is removed): a first-order lag with ``release_time_constant_s`` that applies only
   while the strain's magnitude decreases; rising strain passes at once;
4. zero drift: a random walk per gauge, and the temperature: a random walk of the fingers'
   temperature (``temperature_walk_k_per_sqrt_s``) times each gauge's temperature coefficient
   of its zero (the unit's, :class:`gripper_sim.gauges.GaugeUnit`);
5. noise: white, ``strain_noise`` RMS per sample, plus any fault burst;
6. the quarter bridge itself, not its linearisation: with equal arms R and the gauge at
   R (1 + GF eps), dV = V GF eps / (2 (2 + GF eps)) (:func:`quarter_bridge_output_v`; the
   driver's eq. 5.48 reads 4 dV / (V GF), low by GF eps / 2, 1e-5 of a 10 uE reading), then
   the amplifier and A/D (BridgeParams.codes_from_voltage: gain, rounding, saturation).

Default strain noise: 0.2 microstrain RMS per sample at any rate (the project samples at
500 Hz). Eq. 4.45 differences two gauges, sigma_F = S sqrt(2) sigma_eps / d12 = 2.2e6 sigma_eps,
so 0.44 N per sample: the report's main practical problem (its force signal is 18 ue for 20 N),
which an estimator averaging ~10 samples brings to the project's 0.5 N RMS goal with margin.
It is 3.4 codes of the 16-bit A/D (0.058 ue per code), so quantisation does not hide it.

Potentiometer: counts = round(eq. 5.47 inverted + drift + noise), clipped to 0..counts_max;
default noise 0.5 count RMS (0.035 mm, below the report's 0.25 mm theoretical resolution),
drift off (the report names temperature sensitivity; set ``potentiometer_drift_counts_per_sqrt_s``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gripper_description.description import GAUGE_COUNT, GripperDescription

# Poisson ratio of the calibration beam at which gauge factors are quoted (gauge makers' 0.285).
GAUGE_FACTOR_POISSON_RATIO = 0.285


@dataclass(frozen=True)
class SensorConfig:
    """Imperfections of the sensors (simulator settings); see the module docstring for defaults."""

    strain_noise: float = 0.2e-6
    strain_drift_per_sqrt_s: float = 0.01e-6
    release_time_constant_s: float = 0.15
    misalignment_rad: float = 0.0   # RMS angle, one fixed random angle per gauge
    transverse_sensitivity: float = 0.0
    potentiometer_noise_counts: float = 0.5
    potentiometer_drift_counts_per_sqrt_s: float = 0.0
    temperature_walk_k_per_sqrt_s: float = 0.0

    def __post_init__(self) -> None:
        for f in ('strain_noise', 'strain_drift_per_sqrt_s', 'release_time_constant_s',
                  'misalignment_rad', 'potentiometer_noise_counts',
                  'potentiometer_drift_counts_per_sqrt_s', 'temperature_walk_k_per_sqrt_s'):
            value = getattr(self, f)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'SensorConfig.{f} must be finite and >= 0, got {value}')
        if not (math.isfinite(self.transverse_sensitivity)
                and abs(self.transverse_sensitivity) < 0.5):
            raise ValueError('SensorConfig.transverse_sensitivity must be in (-0.5, 0.5), '
                             f'got {self.transverse_sensitivity}')

    @classmethod
    def report_era(cls) -> SensorConfig:
        """A bridge channel as the report's bench had it (the simulated units' default):
        0.8 uE RMS of strain noise. A 12-bit A/D (a PC board of 1990) behind a x1000 bridge
        amplifier resolves 2 uE per count at 10 V excitation (eq. 5.48: 4 dV / (V GF)), so
        its quantisation alone is 0.58 uE RMS (q / sqrt 12); the amplifier's own noise and
        the PWM motor drive's pickup make up the rest. The report calls this noise its main
        practical problem (§5.3: its force signal is 18 uE for 20 N). The fingers' temperature
        wanders by 0.02 K/sqrt(s) (0.5 K in 10 min, a lab with a motor beside the gauges)."""
        return cls(strain_noise=0.8e-6, temperature_walk_k_per_sqrt_s=0.02)

    @classmethod
    def ideal(cls) -> SensorConfig:
        """No noise, drift, lag or gauge errors: only eq. 5.47's and the A/D's quantisation."""
        return cls(strain_noise=0.0, strain_drift_per_sqrt_s=0.0, release_time_constant_s=0.0,
                   potentiometer_noise_counts=0.0)


def gauge_gains(config: SensorConfig, poisson_ratio: float, rng: np.random.Generator) -> np.ndarray:
    """Per-gauge reading / true strain from misalignment and transverse sensitivity (step 2)."""
    angle = rng.normal(0.0, config.misalignment_rad, GAUGE_COUNT) \
        if config.misalignment_rad > 0.0 else np.zeros(GAUGE_COUNT)
    misaligned = np.cos(angle) ** 2 - poisson_ratio * np.sin(angle) ** 2
    k_t = config.transverse_sensitivity
    transverse = (1.0 - poisson_ratio * k_t) / (1.0 - GAUGE_FACTOR_POISSON_RATIO * k_t)
    return misaligned * transverse


def quarter_bridge_output_v(bridge, strain) -> np.ndarray:
    """The output of a quarter Wheatstone bridge of equal arms whose active arm is strained by
    ``strain``: V x / (2 (2 + x)) with x = GF strain (step 6; eq. 5.48 is its linearisation)."""
    x = bridge.gauge_factor * np.asarray(strain, dtype=float)
    return bridge.excitation_v * x / (2.0 * (2.0 + x))


class Sensors:
    """Potentiometer and strain channels with their slow states (lag, drift)."""

    def __init__(self, description: GripperDescription, config: SensorConfig | None = None,
                 *, rng: np.random.Generator) -> None:
        self.description = description
        self.config = config or SensorConfig()
        self.rng = rng
        self.gains = gauge_gains(self.config, description.beam.poisson_ratio, rng)
        self.reset()

    def reset(self) -> None:
        self._last_time_s: float | None = None
        self._reported = np.zeros(GAUGE_COUNT)   # lagged strain (step 3)
        self.strain_drift = np.zeros(GAUGE_COUNT)
        self.potentiometer_drift_counts = 0.0
        self.temperature_change_k = 0.0

    def _elapsed_s(self, time_s: float) -> float:
        elapsed = 0.0 if self._last_time_s is None else max(time_s - self._last_time_s, 0.0)
        self._last_time_s = time_s
        return elapsed

    def read(self, time_s: float, opening_m: float, strain: np.ndarray, *,
             extra_strain_noise: float = 0.0,
             extra_potentiometer_noise_counts: float = 0.0,
             temperature_coefficient_per_k=None) -> tuple[int, np.ndarray]:
        """One reading at simulated time ``time_s``: (potentiometer counts, eight strain codes);
        ``temperature_coefficient_per_k`` (8,) the gauges' zero per kelvin (step 4)."""
        c = self.config
        rng = self.rng
        elapsed = self._elapsed_s(time_s)
        root = math.sqrt(elapsed)
        # Potentiometer (eq. 5.47).
        if c.potentiometer_drift_counts_per_sqrt_s > 0.0 and elapsed > 0.0:
            self.potentiometer_drift_counts += rng.normal(
                0.0, c.potentiometer_drift_counts_per_sqrt_s * root)
        counts = self.description.potentiometer.counts(opening_m) + self.potentiometer_drift_counts
        noise_counts = math.hypot(c.potentiometer_noise_counts, extra_potentiometer_noise_counts)
        if noise_counts > 0.0:
            counts += rng.normal(0.0, noise_counts)
        counts_max = self.description.potentiometer.counts_max
        counts_int = min(max(int(round(counts)), 0), counts_max)
        # Strain gauges (steps 2-6).
        measured = self.gains * np.asarray(strain, dtype=float)
        if c.release_time_constant_s > 0.0:
            keep = math.exp(-elapsed / c.release_time_constant_s)
            falling = np.abs(measured) < np.abs(self._reported)
            self._reported = np.where(falling, measured + keep * (self._reported - measured),
                                      measured)
        else:
            self._reported = measured
        if c.strain_drift_per_sqrt_s > 0.0 and elapsed > 0.0:
            self.strain_drift += rng.normal(0.0, c.strain_drift_per_sqrt_s * root, GAUGE_COUNT)
        reading = self._reported + self.strain_drift
        walk = c.temperature_walk_k_per_sqrt_s
        if walk > 0.0 and temperature_coefficient_per_k is not None:
            if elapsed > 0.0:
                self.temperature_change_k += rng.normal(0.0, walk * root)
            coefficient = np.asarray(temperature_coefficient_per_k)
            reading = reading + coefficient * self.temperature_change_k
        noise = math.hypot(c.strain_noise, extra_strain_noise)
        if noise > 0.0:
            reading = reading + rng.normal(0.0, noise, GAUGE_COUNT)
        bridge = self.description.bridge
        codes = bridge.codes_from_voltage(quarter_bridge_output_v(bridge, reading))
        return counts_int, codes
