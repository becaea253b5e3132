"""Simulated units that differ from the description: their own motor, friction and backlash.

ROS-free. A real gripper does not match the report's Table 1: motors, screws and friction
differ from unit to unit and change with wear. :meth:`PlantUnit.draw` makes a seeded unit whose
c1 and c2 (eq. 2.16) are scaled by factors drawn uniformly within ``UnitSpread`` (+/-20 % by
default) and its blocked force per volt by a third (+/-15 %, the spread of a motor's torque
constant), with its Coulomb and viscous friction and its backlash drawn in ranges measured on
small DC gearmotor and lead-screw stages, and its own potentiometer line (eq. 5.47): the end
stops, which lie where the description says, read a few counts inside the A/D's range instead
of at 0 and full scale (``UnitSpread.closed_stop_counts``, ``open_stop_counts``), so the
nominal line misreads the opening by up to about 1 mm. The simulator runs on the unit's
description and plant settings; the suite's nodes keep the nominal description, so they are
not told.

How the scaling reaches the motor constants (the description's formulas, eqs. 2.15, 2.16):
G_b = mu rho K k_i / R_a, c1 = G_b / M and c2 = c1 K k_b. The unit's torque constant k_i is
scaled by f3 (G_b by f3), its rotor inertia set so that M = K^2 J_m + m becomes M f3 / f1 (c1
scaled by f1), and its back-EMF constant scaled by f2 / f1 (c2 scaled by f2).

The unit's true constants, as an identification should find them (:meth:`PlantUnit.truth`):
c1; the effective c2 + b / M, since the viscous friction b adds to the damping of the back EMF
and a motion alone cannot tell the two apart; the Coulomb friction as the voltage it takes,
F_c / (blocked force per volt); the backlash; the potentiometer's line.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from gripper_description.description import GripperDescription, PotentiometerParams
from gripper_sim.plant import PlantConfig


@dataclass(frozen=True)
class UnitSpread:
    """How far a unit may lie from the description: c1 and c2 scaled by 1 +/- the fractions
    (uniform); friction and backlash uniform in the ranges (min, max)."""

    c1_fraction: float = 0.2
    c2_fraction: float = 0.2
    blocked_gain_fraction: float = 0.15
    coulomb_friction_n: tuple[float, float] = (5.0, 20.0)
    viscous_friction_n_s_per_m: tuple[float, float] = (1000.0, 4000.0)
    backlash_m: tuple[float, float] = (20e-6, 100e-6)
    closed_stop_counts: tuple[float, float] = (4.0, 16.0)
    open_stop_counts: tuple[float, float] = (1007.0, 1019.0)


@dataclass(frozen=True)
class UnitTruth:
    """What an identification of the unit should find."""

    c1_m_per_v_s2: float
    c2_per_s: float                 # effective: back EMF and viscous friction
    friction_voltage_v: float       # Coulomb friction as a voltage, F_c / (N/V blocked)
    blocked_force_n_per_v: float    # eq. 2.15 at s = 0
    backlash_m: float
    potentiometer: PotentiometerParams


@dataclass(frozen=True)
class PlantUnit:
    """A simulated unit: the description and plant settings the simulator runs on."""

    description: GripperDescription
    plant: PlantConfig
    c1_scale: float
    c2_scale: float
    blocked_gain_scale: float = 1.0

    @classmethod
    def draw(cls, nominal: GripperDescription, seed: int,
             spread: UnitSpread | None = None) -> PlantUnit:
        spread = spread or UnitSpread()
        rng = np.random.default_rng(seed)
        f1 = 1.0 + rng.uniform(-spread.c1_fraction, spread.c1_fraction)
        f2 = 1.0 + rng.uniform(-spread.c2_fraction, spread.c2_fraction)
        plant = PlantConfig(coulomb_friction_n=float(rng.uniform(*spread.coulomb_friction_n)),
                            viscous_friction_n_s_per_m=float(
                                rng.uniform(*spread.viscous_friction_n_s_per_m)),
                            backlash_m=float(rng.uniform(*spread.backlash_m)))
        # drawn last, so that the units' motors and friction do not depend on them
        stops = (float(rng.uniform(*spread.closed_stop_counts)),
                 float(rng.uniform(*spread.open_stop_counts)))
        f3 = 1.0 + rng.uniform(-spread.blocked_gain_fraction, spread.blocked_gain_fraction)
        description = dataclasses.replace(scaled(nominal, f1, f2, f3),
                                          potentiometer=line_through_stops(nominal, *stops))
        return cls(description, plant, f1, f2, f3)

    def truth(self) -> UnitTruth:
        d = self.description
        return UnitTruth(
            c1_m_per_v_s2=d.c1_m_per_v_s2,
            c2_per_s=d.c2_per_s + self.plant.viscous_friction_n_s_per_m / d.reflected_mass_kg,
            friction_voltage_v=self.plant.coulomb_friction_n / d.blocked_force_n_per_v,
            blocked_force_n_per_v=d.blocked_force_n_per_v,
            backlash_m=self.plant.backlash_m,
            potentiometer=d.potentiometer)


def line_through_stops(nominal: GripperDescription, closed_counts: float, open_counts: float
                       ) -> PotentiometerParams:
    """The potentiometer line (eq. 5.47) on which the description's end stops read
    ``closed_counts`` and ``open_counts``."""
    stroke = nominal.stroke
    if not 0.0 <= closed_counts < open_counts <= nominal.potentiometer.counts_max:
        raise ValueError(f'stop counts must rise within the A/D range, got {closed_counts}, '
                         f'{open_counts}')
    per_count = (stroke.max_opening_m - stroke.min_opening_m) / (open_counts - closed_counts)
    return dataclasses.replace(nominal.potentiometer, metres_per_count=per_count,
                               offset_m=stroke.min_opening_m - per_count * closed_counts)


def scaled(nominal: GripperDescription, c1_factor: float, c2_factor: float,
           blocked_gain_factor: float = 1.0) -> GripperDescription:
    """The description with c1, c2 and the blocked force per volt scaled (module docstring:
    torque constant, rotor inertia, back EMF)."""
    factors = (c1_factor, c2_factor, blocked_gain_factor)
    if not all(math.isfinite(f) and f > 0.0 for f in factors):
        raise ValueError(f'scale factors must be finite and > 0, got {factors}')
    k = nominal.screw_gain_rad_per_m
    mass_kg = nominal.reflected_mass_kg * blocked_gain_factor / c1_factor
    inertia = (mass_kg - nominal.transmission.moving_mass_kg) / (k * k)
    if inertia <= 0.0:
        raise ValueError(f'c1 x{c1_factor} with G_b x{blocked_gain_factor} leaves no rotor '
                         'inertia')
    motor = dataclasses.replace(
        nominal.motor, rotor_inertia_kg_m2=inertia,
        torque_constant_nm_per_a=nominal.motor.torque_constant_nm_per_a * blocked_gain_factor,
        back_emf_constant_v_s_per_rad=nominal.motor.back_emf_constant_v_s_per_rad
        * c2_factor / c1_factor)
    return dataclasses.replace(nominal, motor=motor)
