"""The gripper's mechanics: armature, reflected mass, self-locking screw, backlash, end stops.

ROS-free. Every constant of the gripper comes from :class:`GripperDescription`; only the
disturbances that the report names but does not quantify (friction, backlash) are settings of
:class:`PlantConfig`.

Model (SPEC §3, report eqs 2.11-2.16). The state is the opening x (m) - the distance between
the finger faces, so the free speed 8.86 mm/s is the speed of the opening - its rate v, and the
armature current i. With K = 2 pi / l and the losses mu rho::

    L_a di/dt = e_a - R_a i - k_b K v            (armature, eq. 2.12)
    F_m       = mu rho K k_i i                    (motor force on the opening)
    M dv/dt   = F_m - F_L,   M = K^2 J_m + m      (eq. 2.11)

where F_L is the force the fingers deliver: contact load and friction. With L_a = 0 this is
P(s)/e_a(s) = c1 / (s (s + c2)) (eq. 2.16) and its constant-voltage solutions are eqs
3.22-3.23; the blocked fingers give F_m/e_a = mu rho K k_i / (L_a s + R_a) (18.07 N/V static).

Contact load on the opening. A finger i pressing with normal force F_i moves at v/2, so by
virtual work the generalised load on the opening is Q = (F_1 + F_2) / 2: with both fingers on
a bolted object each finger's holding force equals the motor force at standstill.

Nonlinear parts, handled between exact linear steps:

- Self-locking screw: the load cannot back-drive the screw. Q only ever resists a closing
  motor; it decelerates closing fingers to rest but never reverses them, and it neither helps
  nor hinders an opening motor. At rest the fingers stay locked unless the motor force
  exceeds the load (closing) or friction (opening), so a grasp keeps its force at 0 V.
- Coulomb friction F_c (static = kinetic) and viscous friction b v on the opening: the
  disturbances that make the measured gain lower than the model (report Fig. 1).
- Gear backlash: a dead zone of width ``backlash_m`` between the motor (gearbox input) and the
  screw. The screw side is self-locking, so inside the gap the fingers stand still and the
  motor turns free of the contact load (the backlash "play" operator). The moving mass m is
  0.03 % of M and is kept on the motor side.
- End stops of the stroke are hard stops: the fingers stop there with v = 0.

Integration. The linear part (x, v, i) with inputs (e_a, f) - f the friction and contact load,
held over a step - is discretised exactly under a zero-order hold with ``scipy.linalg.expm``,
once, so the 0.29 ms electrical time constant is exact at any step. A reversal of v within a
step that the motor did not cause (friction, load) ends the step at rest. The stepping loop
runs on plain floats, which is several times faster than small numpy arrays.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.linalg import expm

from gripper_description.description import GripperDescription

# Below this gap (m) the motor is taken as engaged with the screw on that side.
_ENGAGE_TOLERANCE_M = 1e-12


@dataclass(frozen=True)
class PlantConfig:
    """Disturbances of the mechanics (simulator settings, not constants of the gripper).

    Defaults, all referred to the opening coordinate:

    - ``coulomb_friction_n`` = 10 N: about 2 % of the 434 N stall force, a dead zone of
      0.55 V (10 N / 18.07 N/V) in the voltage; lowers the free speed by 2.3 %.
    - ``viscous_friction_n_s_per_m`` = 2000 N s/m: raises c2 by b / M = 0.45 1/s (4 %), so the
      low-frequency gain c1 / (c2 w) is about 4 % lower. With Coulomb friction the free speed at
      24 V is 6 % below the model's and the gain measured with a 12 V sine (bench/figure_bode.py)
      10 % below it at 0.1-1.5 Hz, as in the report's Fig. 1 ("a bit below").
    - ``backlash_m`` = 50 um of the opening for the three gear stages: well within the
      +/-0.25 cm accuracy (SPEC §3), yet larger than the motor's 24 um response amplitude to a
      24 V sine at 10 Hz, so the response above ~3 Hz is poor, as the report measured.
    """

    coulomb_friction_n: float = 10.0
    viscous_friction_n_s_per_m: float = 2000.0
    backlash_m: float = 5e-5

    def __post_init__(self) -> None:
        for name in ('coulomb_friction_n', 'viscous_friction_n_s_per_m', 'backlash_m'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'PlantConfig.{name} must be finite and >= 0, got {value}')

    @classmethod
    def ideal(cls) -> PlantConfig:
        """The report's model exactly: no friction, no backlash (control benchmarks, tests)."""
        return cls(coulomb_friction_n=0.0, viscous_friction_n_s_per_m=0.0, backlash_m=0.0)


class ContactLoad(Protocol):
    """What the plant needs of the contact: the generalised load Q >= 0 at an opening."""

    def load_n(self, opening_m: float) -> float: ...


@dataclass
class PlantState:
    """The plant's state: fingers' opening, motor-side opening (backlash), rates, current."""

    opening_m: float
    motor_opening_m: float
    velocity_m_per_s: float = 0.0
    finger_velocity_m_per_s: float = 0.0
    current_a: float = 0.0


def discretise(description: GripperDescription, config: PlantConfig,
               step_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold matrices (Phi, Gamma) of z = (x, v, i) with inputs (e_a, f).

    dz/dt = A z + B u with, for L_a > 0::

        A = [[0, 1, 0], [0, -b/M, mu rho K k_i / M], [0, -k_b K / L_a, -R_a / L_a]]
        B = [[0, 0], [0, 1/M], [1/L_a, 0]]

    Phi = exp(A h) and Gamma = int_0^h exp(A s) ds B, both from one matrix exponential of the
    augmented matrix [[A, B], [0, 0]] h. For L_a = 0 the current is algebraic,
    i = (e_a - k_b K v) / R_a, and its row of Phi, Gamma is that of the new velocity.
    """
    motor = description.motor
    m = description.reflected_mass_kg
    force_per_a = description.transmission_efficiency * description.screw_gain_rad_per_m \
        * motor.torque_constant_nm_per_a
    emf_per_m_s = motor.back_emf_constant_v_s_per_rad * description.screw_gain_rad_per_m
    b = config.viscous_friction_n_s_per_m
    r, ell = motor.armature_resistance_ohm, motor.armature_inductance_h
    if ell > 0.0:
        a = np.array([[0.0, 1.0, 0.0],
                      [0.0, -b / m, force_per_a / m],
                      [0.0, -emf_per_m_s / ell, -r / ell]])
        bmat = np.array([[0.0, 0.0], [0.0, 1.0 / m], [1.0 / ell, 0.0]])
    else:
        a = np.array([[0.0, 1.0], [0.0, -(b + force_per_a * emf_per_m_s / r) / m]])
        bmat = np.array([[0.0, 0.0], [force_per_a / (r * m), 1.0 / m]])
    n = a.shape[0]
    augmented = np.zeros((n + 2, n + 2))
    augmented[:n, :n] = a
    augmented[:n, n:] = bmat
    exponential = expm(augmented * step_s)
    phi, gamma = exponential[:n, :n], exponential[:n, n:]
    if ell > 0.0:
        return phi, gamma
    phi3 = np.zeros((3, 3))
    gamma3 = np.zeros((3, 2))
    phi3[:2, :2], gamma3[:2] = phi, gamma
    phi3[2, :2] = -emf_per_m_s / r * phi[1]
    gamma3[2] = -emf_per_m_s / r * gamma[1]
    gamma3[2, 0] += 1.0 / r
    return phi3, gamma3


class Plant:
    """The gripper's mechanics at a fixed step, deterministic (it has no randomness)."""

    def __init__(self, description: GripperDescription, config: PlantConfig | None = None,
                 *, step_s: float, opening_m: float) -> None:
        if not (math.isfinite(step_s) and 0.0 < step_s <= 0.01):
            raise ValueError(f'step_s must be in (0, 0.01] s, got {step_s}')
        self.description = description
        self.config = config or PlantConfig()
        self.step_s = step_s
        phi, gamma = discretise(description, self.config, step_s)
        if abs(phi[0, 0] - 1.0) > 1e-12 or np.any(np.abs(phi[1:, 0]) > 1e-12):
            raise AssertionError('the opening must not feed back into v, i')
        self._rows = (float(phi[0, 1]), float(phi[0, 2]), float(gamma[0, 0]), float(gamma[0, 1]),
                      float(phi[1, 1]), float(phi[1, 2]), float(gamma[1, 0]), float(gamma[1, 1]),
                      float(phi[2, 1]), float(phi[2, 2]), float(gamma[2, 0]), float(gamma[2, 1]))
        motor = description.motor
        self.force_per_a = description.transmission_efficiency \
            * description.screw_gain_rad_per_m * motor.torque_constant_nm_per_a
        # Locked fingers (v = 0): L_a di/dt = e_a - R_a i, exactly.
        r, ell = motor.armature_resistance_ohm, motor.armature_inductance_h
        decay = math.exp(-r * step_s / ell) if ell > 0.0 else 0.0
        self._locked = (decay, (1.0 - decay) / r)
        self.reset(opening_m)

    def reset(self, opening_m: float) -> None:
        """Put the fingers at rest at ``opening_m`` (clipped to the stroke), no current."""
        stroke = self.description.stroke
        opening_m = min(max(opening_m, stroke.min_opening_m), stroke.max_opening_m)
        self.state = PlantState(opening_m=opening_m, motor_opening_m=opening_m)

    @property
    def motor_force_n(self) -> float:
        """F_m = mu rho K k_i i, the motor's force on the opening."""
        return self.force_per_a * self.state.current_a

    def advance(self, voltage_v: float, steps: int, contact: ContactLoad | None = None) -> None:
        """Integrate ``steps`` fixed steps with the armature voltage held (zero-order hold)."""
        (p01, p02, g00, g01, p11, p12, g10, g11, p21, p22, g20, g21) = self._rows
        lock_decay, lock_gain = self._locked
        lock_input = lock_gain * voltage_v
        friction = self.config.coulomb_friction_n
        half_gap = 0.5 * self.config.backlash_m
        engaged_gap = half_gap - _ENGAGE_TOLERANCE_M
        stroke = self.description.stroke
        x_min, x_max = stroke.min_opening_m, stroke.max_opening_m
        e = voltage_v
        s = self.state
        x, xm, v, i = s.opening_m, s.motor_opening_m, s.velocity_m_per_s, s.current_a
        finger_v = s.finger_velocity_m_per_s
        load_n = contact.load_n if contact is not None else None
        for _ in range(steps):
            # Q acts on the motor only when it pushes the fingers closed through the gears.
            if load_n is not None and x - xm >= engaged_gap:
                load = load_n(x)
            else:
                load = 0.0
            if v > 0.0:
                direction, f = 1, -friction
            elif v < 0.0:
                direction, f = -1, friction + load
            else:
                # From rest the fingers move only if the motor, averaged over the step, beats
                # friction (opening) or friction plus load (closing); otherwise they stay locked.
                f = -friction
                if p12 * i + g10 * e + g11 * f > 0.0:
                    direction = 1
                else:
                    f = friction + load
                    direction = -1 if p12 * i + g10 * e + g11 * f < 0.0 else 0
            if direction == 0:
                # Self-locked (or stuck by friction): only the current changes.
                i = lock_decay * i + lock_input
                finger_v = 0.0
                continue
            xm_new = xm + p01 * v + p02 * i + g00 * e + g01 * f
            v_new = p11 * v + p12 * i + g10 * e + g11 * f
            i = p21 * v + p22 * i + g20 * e + g21 * f
            if v_new * direction < 0.0:
                # Friction or load stopped the motion within the step: they cannot reverse it.
                v_new = 0.0
                if (xm_new - xm) * direction < 0.0:
                    xm_new = xm
            xm, v = xm_new, v_new
            x_old = x
            if x < xm - half_gap:
                x = xm - half_gap
            elif x > xm + half_gap:
                x = xm + half_gap
            if x > x_max:
                x = x_max
                if xm > x_max + half_gap:
                    xm = x_max + half_gap
                    if v > 0.0:
                        v = 0.0
            elif x < x_min:
                x = x_min
                if xm < x_min - half_gap:
                    xm = x_min - half_gap
                    if v < 0.0:
                        v = 0.0
            finger_v = v if x != x_old else 0.0
        s.opening_m, s.motor_opening_m, s.velocity_m_per_s, s.current_a = x, xm, v, i
        s.finger_velocity_m_per_s = finger_v
