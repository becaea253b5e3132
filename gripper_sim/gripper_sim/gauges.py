"""The eight strain gauges as the world has them: beam theory of the fingers, for the simulator.

ROS-free, and written apart from the estimator: nothing here comes from
:mod:`gripper_estimation` (a world built from the estimator's own equations would prove nothing
about real gauges). It starts from the stress resultants of a cantilever and the strain a
bonded foil gauge reads, so the report's closed forms (SPEC §6, eqs 4.34-4.44) are one case of
it, the exact case, and a real unit's imperfections are parameters of the same code.

Each finger, in its own frame (z from the face into the object, y along the beam towards the
tip, x = y x z), carries the contact load F = (F_x, F_y, F_z) at (d_x, d_y) on its face, the
face a distance d_z in front of the beam's axis. At a gauge station u behind gauge 1 (towards
the root: u = 0, d12, d13, d14 for gauges 1-4) the section carries (eqs 4.30-4.33)::

    N  = F_y                            axial force
    Mf = F_z (d_y + u) + F_y d_z        bending moment that strains the front face
    Ms = F_x (d_y + u)                  bending moment that strains the side faces
    Mt = F_z d_x + F_x d_z              torsion about the beam's axis
    V  = F_x                            transverse shear in the front face's plane

and its surfaces strain, along the beam (eps_y), across it (eps_x = -nu eps_y for a uniaxial
stress) and in shear (gamma), with the report's section moduli S = b a^2 E / 6,
A = a b E, T = 0.235 b a^2 G, Q = 2 a b G / 3::

    front face:  eps_y = N / A + Mf / S,      gamma = V / Q + Mt / T
    side gauge:  eps_y = N / A + m Ms / S

The mirror factor m is +1 on finger 1 and -1 on finger 2: the two fingers face each other, so
finger 2's side gauge sits on the other side of its beam (-x) and its 45-degree gauge is
turned the other way (+45 degrees). That is SPEC §6's ruling seen from each finger's own
frame: the ruling's s = -1 on finger 2 acts on the F_x and torsion terms through m, and on
F_y through finger 2's own-frame F_y, which is -F_y of finger 1.

A gauge at angle theta from the beam's axis reads the normal strain along itself,
``eps_theta = eps_y cos^2 theta + eps_x sin^2 theta + gamma sin theta cos theta``, plus its
transverse sensitivity K_t times the strain across it, over (1 - nu0 K_t); gauges 1, 2 (5, 6)
lie along the front (theta = 0), 3 (7) on the front at -45 degrees (m * 45 on finger 2's
mirror), 4 (8) along the side. The exact case - gauges where the description puts them,
no Poisson term on the 45-degree gauge (the report's eps_x = 0), no transverse sensitivity -
gives eqs 4.34-4.44 term for term.

A unit (:meth:`GaugeUnit.draw`, seeded) differs from the description as real fingers do: the
section and moduli within machining and alloy tolerance, each gauge's station and angle
within bonding tolerance, the 45-degree gauge reading the real Poisson strain, each gauge's
factor and transverse sensitivity within the maker's spread, a zero offset per bridge and a
temperature coefficient per gauge; and the load is a contact patch whose pressure centre
moves off the touch point towards the tangential load (a tilted object presses on its edge).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from gripper_description.description import GAUGE_COUNT, BeamParams

GAUGES_PER_FINGER = 4
# Nominal gauge angles from the beam's axis on finger 1 (rad): along, along, -45 deg, along.
NOMINAL_ANGLES_RAD = (0.0, 0.0, -math.pi / 4.0, 0.0)
FRONT, SIDE = 'front', 'side'
GAUGE_FACES = (FRONT, FRONT, FRONT, SIDE)
MIRROR = (1.0, -1.0)          # finger 1, finger 2
TORSION_FACTOR = 0.235        # Saint-Venant's k2 of the report's rectangle (eq. 4.33)
GAUGE_FACTOR_POISSON_RATIO = 0.285   # makers quote GF on a beam of this Poisson ratio


@dataclass(frozen=True)
class GaugeImperfections:
    """Spreads of a real unit (1 sigma unless noted); :meth:`none` is the exact model.

    Defaults are bench and datasheet figures for bonded foil gauges on a machined aluminium
    finger: sections to 0.02 mm, alloy moduli to 2 %, gauge placement to 0.2 mm and 1.5 deg
    (hand bonding), gauge factor to 0.5 % between gauges of one lot, transverse sensitivity
    around 1 % (foil gauges 0-2 %), bridge zero after nulling within 5 uE, temperature
    coefficient of the zero 1 uE/K per gauge (self-compensated gauges on a mismatched alloy),
    a contact patch of 2 mm radius whose pressure centre moves up to its radius at the
    friction limit (mu = 0.5).
    """

    section_m: float = 0.02e-3
    modulus_fraction: float = 0.02
    station_m: float = 0.2e-3
    angle_rad: float = math.radians(1.5)
    real_poisson: bool = True
    gauge_factor_fraction: float = 0.005
    transverse_sensitivity: float = 0.01
    transverse_sensitivity_spread: float = 0.005
    zero_offset: float = 5e-6
    temperature_coefficient_per_k: float = 1e-6
    patch_radius_m: float = 2e-3
    friction_coefficient: float = 0.5

    @classmethod
    def none(cls) -> GaugeImperfections:
        """The exact model: the report's equations, nothing else."""
        return cls(section_m=0.0, modulus_fraction=0.0, station_m=0.0, angle_rad=0.0,
                   real_poisson=False, gauge_factor_fraction=0.0, transverse_sensitivity=0.0,
                   transverse_sensitivity_spread=0.0, zero_offset=0.0,
                   temperature_coefficient_per_k=0.0, patch_radius_m=0.0)


@dataclass(frozen=True)
class GaugeUnit:
    """One pair of fingers with its gauges: the geometry the world really has."""

    beam: BeamParams
    stations_m: np.ndarray           # (2, 4): u of each gauge behind gauge 1 (its own at 0)
    angles_rad: np.ndarray           # (2, 4): each gauge's angle from the beam's axis
    gain: np.ndarray                 # (8,): gauge factor of each gauge / the nominal one
    transverse_sensitivity: np.ndarray   # (8,)
    zero_offset: np.ndarray          # (8,): strain each bridge reads unloaded, at 0 K change
    temperature_coefficient_per_k: np.ndarray   # (8,)
    real_poisson: bool
    patch_radius_m: float
    friction_coefficient: float

    @classmethod
    def exact(cls, beam: BeamParams) -> GaugeUnit:
        """The description's fingers, gauges exactly where it says (SPEC §6 term for term)."""
        return cls.draw(beam, GaugeImperfections.none(), np.random.default_rng(0))

    @classmethod
    def numbered(cls, beam: BeamParams, unit: int) -> GaugeUnit:
        """Simulated unit number ``unit`` (>= 0) with the default imperfections, drawn from
        its number; a negative number is the exact model."""
        if unit < 0:
            return cls.exact(beam)
        return cls.draw(beam, GaugeImperfections(), np.random.default_rng([unit, 0x6A9]))

    @classmethod
    def draw(cls, beam: BeamParams, spread: GaugeImperfections,
             rng: np.random.Generator) -> GaugeUnit:
        """A unit with its own imperfections drawn from ``spread`` (deterministic per rng)."""
        def normal(sigma: float, size=None):
            return rng.normal(0.0, sigma, size) if sigma > 0.0 else np.zeros(size or ())

        def scaled(value: float) -> float:
            return value * (1.0 + float(normal(spread.modulus_fraction)))

        true_beam = replace(
            beam, width_m=beam.width_m + float(normal(spread.section_m)),
            depth_m=beam.depth_m + float(normal(spread.section_m)),
            youngs_modulus_pa=scaled(beam.youngs_modulus_pa),
            shear_modulus_pa=scaled(beam.shear_modulus_pa))
        nominal = np.array([0.0, beam.gauge_spacing_12_m, beam.gauge_spacing_13_m,
                            beam.gauge_spacing_14_m])
        stations = nominal + normal(spread.station_m, (2, GAUGES_PER_FINGER))
        stations -= stations[:, :1]          # u is measured from each finger's own gauge 1
        stations[:, 0] = 0.0
        angles = np.array(NOMINAL_ANGLES_RAD) + normal(spread.angle_rad, (2, GAUGES_PER_FINGER))
        return cls(
            beam=true_beam, stations_m=stations, angles_rad=angles,
            gain=1.0 + normal(spread.gauge_factor_fraction, GAUGE_COUNT),
            transverse_sensitivity=spread.transverse_sensitivity
            + normal(spread.transverse_sensitivity_spread, GAUGE_COUNT),
            zero_offset=normal(spread.zero_offset, GAUGE_COUNT),
            temperature_coefficient_per_k=normal(spread.temperature_coefficient_per_k,
                                                 GAUGE_COUNT),
            real_poisson=spread.real_poisson, patch_radius_m=spread.patch_radius_m,
            friction_coefficient=spread.friction_coefficient)

    # the mechanics ------------------------------------------------------------------------
    def _moduli(self) -> tuple[float, float, float, float]:
        """(S, A, T, Q) of the unit's real section (eqs 4.30-4.33)."""
        b = self.beam
        a, d, e, g = b.width_m, b.depth_m, b.youngs_modulus_pa, b.shear_modulus_pa
        return (d * a * a * e / 6.0, a * d * e, TORSION_FACTOR * d * a * a * g,
                2.0 * a * d * g / 3.0)

    def pressure_centre_m(self, force_n, location_m) -> np.ndarray:
        """Where a contact patch's load really acts: the touch point, moved towards the
        tangential load by the patch radius times its share of the friction limit."""
        location = np.array(location_m, dtype=float)
        radius = self.patch_radius_m
        fz = float(force_n[2])
        if radius <= 0.0 or fz <= 0.0:
            return location
        tangential = np.array([force_n[0], force_n[1]], dtype=float)
        share = min(float(np.hypot(*tangential)) / (self.friction_coefficient * fz), 1.0)
        norm = float(np.hypot(*tangential))
        return location if norm == 0.0 else location + radius * share * tangential / norm

    def finger_strains(self, finger: int, force_n, location_m) -> np.ndarray:
        """What finger ``finger``'s four gauges read from its own-frame load (no zero offset,
        no temperature): the stress resultants at each station, the surface strains, then
        each gauge's angle and transverse sensitivity (module docstring)."""
        fx, fy, fz = (float(v) for v in force_n)
        dx, dy = self.pressure_centre_m(force_n, location_m)
        s_mod, a_mod, t_mod, q_mod = self._moduli()
        nu = self.beam.poisson_ratio
        mirror = MIRROR[finger]
        dz = self.beam.contact_plane_offset_m
        readings = np.empty(GAUGES_PER_FINGER)
        for k in range(GAUGES_PER_FINGER):
            u = self.stations_m[finger, k]
            if GAUGE_FACES[k] == FRONT:
                along = fy / a_mod + (fz * (dy + u) + fy * dz) / s_mod
                shear = fx / q_mod + (fz * dx + fx * dz) / t_mod
            else:
                along = fy / a_mod + mirror * fx * (dy + u) / s_mod
                shear = 0.0      # the side gauges sit on the neutral plane of the torsion term
            across = -nu * along if (self.real_poisson or k != 2) else 0.0
            theta = mirror * self.angles_rad[finger, k]
            c, s = math.cos(theta), math.sin(theta)
            normal = along * c * c + across * s * s + shear * s * c
            perpendicular = along * s * s + across * c * c - shear * s * c
            index = GAUGES_PER_FINGER * finger + k
            k_t = self.transverse_sensitivity[index]
            readings[k] = (normal + k_t * perpendicular) / (1.0 - GAUGE_FACTOR_POISSON_RATIO * k_t)
        return readings

    def strains(self, forces_n, locations_m) -> np.ndarray:
        """The eight readings, gauges 1-8, from each finger's own-frame force (2, 3) and touch
        point (2, 2), gauge factors and zero offsets included (the temperature's share of
        the zero is the sensors' to add: :mod:`gripper_sim.sensors`, step 4)."""
        forces = np.asarray(forces_n, dtype=float)
        locations = np.asarray(locations_m, dtype=float)
        strain = np.concatenate([self.finger_strains(i, forces[i], locations[i])
                                 for i in range(2)])
        return self.gain * strain + self.zero_offset
