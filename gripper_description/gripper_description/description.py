"""The one description of the gripper: constants of config/gripper.yaml and what follows.

ROS-free. Every package reads the gripper's constants through this module, so that a constant
or a derived figure (c1, c2, the reflected mass, ...) is written in exactly one place.

The YAML file holds, per parameter, a default value, a range and a description
(group -> name -> {value, min, max, description}); :func:`load_specs` reads it into
:class:`ParameterSpec` objects, from which nodes declare ROS parameters, and
:meth:`GripperDescription.from_values` builds the typed description from a flat mapping
``{"motor.armature_resistance_ohm": 25.2, ...}``.
"""
from __future__ import annotations

import math
import os
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import yaml

GAUGE_COUNT = 8   # strain gauges: four per finger, numbered 1-8 in the report's order
DESCRIPTION_FILE_ENV = 'GRIPPER_DESCRIPTION_FILE'
_PACKAGE_CONFIG = pathlib.Path(__file__).resolve().parent / 'config' / 'gripper.yaml'


@dataclass(frozen=True)
class ParameterSpec:
    """One declared parameter: its ROS name, default, inclusive range and description."""

    name: str
    default: float | int | str | bool | list[float]
    description: str
    min: float | None = None
    max: float | None = None
    read_only: bool = False

    def check(self, value: Any) -> str | None:
        """Return why ``value`` is not acceptable for this parameter, or None if it is."""
        if isinstance(self.default, list):
            return self._check_list(value)
        if isinstance(self.default, bool):
            return None if isinstance(value, bool) else f'{self.name} must be true or false'
        if isinstance(self.default, str):
            return None if isinstance(value, str) else f'{self.name} must be a string'
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f'{self.name} must be a number, got {value!r}'
        if isinstance(self.default, int) and not isinstance(value, int):
            return f'{self.name} must be an integer, got {value!r}'
        if not math.isfinite(value):
            return f'{self.name} must be finite, got {value}'
        if self.min is not None and value < self.min:
            return f'{self.name}={value} is below its minimum {self.min}'
        if self.max is not None and value > self.max:
            return f'{self.name}={value} is above its maximum {self.max}'
        return None


    def _check_list(self, value: Any) -> str | None:
        size = len(self.default)
        if not isinstance(value, (list, tuple)) or len(value) != size:
            return f'{self.name} needs {size} values, got {value!r}'
        for item in value:
            if isinstance(item, bool) or not isinstance(item, (int, float)) or \
                    not math.isfinite(item):
                return f'{self.name} must hold {size} finite numbers, got {list(value)!r}'
            if (self.min is not None and item < self.min) or \
                    (self.max is not None and item > self.max):
                return f'{self.name} value {item} is outside {self.min} to {self.max}'
        return None


def description_file() -> pathlib.Path:
    """Path of the gripper description YAML (env GRIPPER_DESCRIPTION_FILE overrides)."""
    override = os.environ.get(DESCRIPTION_FILE_ENV)
    return pathlib.Path(override) if override else _PACKAGE_CONFIG


def load_specs(path: pathlib.Path | None = None) -> dict[str, ParameterSpec]:
    """Read the description YAML into parameter specs keyed by ROS name ("group.name")."""
    raw = yaml.safe_load((path or description_file()).read_text())
    specs: dict[str, ParameterSpec] = {}
    for group, entries in raw.items():
        for key, entry in entries.items():
            name = f'{group}.{key}'
            default = entry['value']
            if (entry.get('min') is not None) and not isinstance(default, (int, float)):
                raise ValueError(f'{path or description_file()}: {name} = {default!r} is not a '
                                 'number (YAML needs a sign in exponents: 1.0e+6)')
            specs[name] = ParameterSpec(
                name=name, default=default, description=entry['description'],
                min=entry.get('min'), max=entry.get('max'))
    return specs


@dataclass(frozen=True)
class MotorParams:
    """Armature circuit and rotor (report Table 1; constants at the gearbox output)."""

    armature_resistance_ohm: float
    armature_inductance_h: float
    torque_constant_nm_per_a: float
    back_emf_constant_v_s_per_rad: float
    rotor_inertia_kg_m2: float
    max_voltage_v: float


@dataclass(frozen=True)
class TransmissionParams:
    """Lead screw and rack and pinion (report Table 1)."""

    screw_lead_m: float
    screw_efficiency: float
    rack_pinion_efficiency: float
    moving_mass_kg: float


@dataclass(frozen=True)
class StrokeParams:
    """End stops of the opening."""

    min_opening_m: float
    max_opening_m: float

    def contains(self, opening_m: float) -> bool:
        return self.min_opening_m <= opening_m <= self.max_opening_m


@dataclass(frozen=True)
class BeamParams:
    """Finger beam and gauge geometry (report Table 3) and the extent of the finger face."""

    width_m: float
    depth_m: float
    gauge_spacing_12_m: float
    gauge_spacing_13_m: float
    gauge_spacing_14_m: float
    contact_plane_offset_m: float
    youngs_modulus_pa: float
    shear_modulus_pa: float
    poisson_ratio: float
    face_length_m: float
    face_width_m: float
    face_centre_y_m: float


@dataclass(frozen=True)
class PotentiometerParams:
    """Potentiometer calibration, eq. 5.47 in SI: opening = offset + metres_per_count * counts."""

    counts_max: int
    metres_per_count: float
    offset_m: float

    def opening_m(self, counts: float) -> float:
        """Eq. 5.47: opening [cm] = 6.9e-3 * reading + 0.38, here in metres."""
        return self.offset_m + self.metres_per_count * counts

    def counts(self, opening_m: float) -> float:
        """Inverse of eq. 5.47 (unrounded, unclipped)."""
        return (opening_m - self.offset_m) / self.metres_per_count


@dataclass(frozen=True)
class BridgeParams:
    """Wheatstone bridge, amplifier and A/D of the strain channels (eq. 5.48)."""

    excitation_v: float
    gauge_factor: float
    amplifier_gain: float
    adc_range_v: float
    adc_bits: int

    def strain_from_voltage(self, bridge_voltage_v: Any) -> Any:
        """Eq. 5.48 for a quarter bridge of equal arms: strain = 4 dV / (V GF)."""
        return 4.0 * bridge_voltage_v / (self.excitation_v * self.gauge_factor)

    def voltage_from_strain(self, strain: Any) -> Any:
        """Inverse of eq. 5.48: bridge output dV = strain V GF / 4."""
        return strain * self.excitation_v * self.gauge_factor / 4.0

    @property
    def adc_step_v(self) -> float:
        """Bridge-output voltage of one A/D count (input span / 2**bits / gain)."""
        return 2.0 * self.adc_range_v / (2 ** self.adc_bits) / self.amplifier_gain

    def code_limits(self) -> tuple[int, int]:
        """Smallest and largest code of the strain A/D (a reading at either is saturated)."""
        half = 2 ** (self.adc_bits - 1)
        return -half, half - 1

    def codes_from_voltage(self, bridge_voltage_v: Any) -> np.ndarray:
        """Bridge output voltage -> A/D code (rounded, saturated at the converter's range)."""
        low, high = self.code_limits()
        codes = np.rint(np.asarray(bridge_voltage_v, dtype=float) / self.adc_step_v)
        return np.clip(codes, low, high).astype(np.int64)


@dataclass(frozen=True)
class GripperDescription:
    """All constants of the gripper, with the figures the report derives from them (SPEC §3)."""

    motor: MotorParams
    transmission: TransmissionParams
    stroke: StrokeParams
    beam: BeamParams
    potentiometer: PotentiometerParams
    bridge: BridgeParams

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> GripperDescription:
        """Build from a flat mapping of ROS names to values (missing: the YAML default)."""
        specs = load_specs()
        merged = {name: spec.default for name, spec in specs.items()}
        merged.update(values)
        groups = {}
        for field_ in fields(cls):
            group_type = _GROUP_TYPES[field_.name]
            groups[field_.name] = group_type(**{
                f.name: merged[f'{field_.name}.{f.name}'] for f in fields(group_type)})
        return cls(**groups)

    @classmethod
    def default(cls) -> GripperDescription:
        return cls.from_values({})

    # Derived figures of SPEC §3 (report eqs 2.11-2.16) ---------------------------------------

    @property
    def screw_gain_rad_per_m(self) -> float:
        """K = 2 pi / l: motor shaft angle per metre of finger travel."""
        return 2.0 * math.pi / self.transmission.screw_lead_m

    @property
    def transmission_efficiency(self) -> float:
        """mu * rho, the losses of screw and rack and pinion."""
        return self.transmission.screw_efficiency * self.transmission.rack_pinion_efficiency

    @property
    def reflected_mass_kg(self) -> float:
        """M = K^2 J_m + m (SPEC §3; 4473 kg for the report's constants)."""
        k = self.screw_gain_rad_per_m
        return k * k * self.motor.rotor_inertia_kg_m2 + self.transmission.moving_mass_kg

    @property
    def c1_m_per_v_s2(self) -> float:
        """c1 = mu rho k_i K / (M R_a) of eq. 2.16 (4.04e-3 m/(V s^2))."""
        return (self.transmission_efficiency * self.motor.torque_constant_nm_per_a
                * self.screw_gain_rad_per_m
                / (self.reflected_mass_kg * self.motor.armature_resistance_ohm))

    @property
    def c2_per_s(self) -> float:
        """c2 = K^2 mu rho k_i k_b / (M R_a) of eq. 2.16 (10.95 1/s)."""
        k = self.screw_gain_rad_per_m
        return (k * k * self.transmission_efficiency * self.motor.torque_constant_nm_per_a
                * self.motor.back_emf_constant_v_s_per_rad
                / (self.reflected_mass_kg * self.motor.armature_resistance_ohm))

    @property
    def blocked_force_n_per_v(self) -> float:
        """Static gain of F_m/e_a with the fingers blocked: mu rho K k_i / R_a (18.07 N/V)."""
        return (self.transmission_efficiency * self.screw_gain_rad_per_m
                * self.motor.torque_constant_nm_per_a / self.motor.armature_resistance_ohm)

    @property
    def free_speed_m_per_s(self) -> float:
        """Free-running speed at the maximum voltage, c1 U / c2 (8.86 mm/s)."""
        return self.c1_m_per_v_s2 * self.motor.max_voltage_v / self.c2_per_s


_GROUP_TYPES = {
    'motor': MotorParams, 'transmission': TransmissionParams, 'stroke': StrokeParams,
    'beam': BeamParams, 'potentiometer': PotentiometerParams, 'bridge': BridgeParams,
}
