"""An outside load along the finger faces, and the object sliding when friction gives way.

ROS-free. The load L(t) pulls the object along y (along the beams, + towards the tips): a
drag that ramps up, a sudden jerk, or the object's weight when the gripper works outside zero
gravity (:class:`FaceLoad`). Each finger face holds it by Coulomb friction, static
coefficient mu, kinetic ``KINETIC_FRACTION`` mu (:class:`SlidingObject`):

- on its support (a table, a fixture: no load on the faces) until both fingers first touch it;
- stuck (speed 0) while |L| <= mu (N_1 + N_2): the faces carry the load, each finger its
  share of it by its normal force, f_i = L N_i / (N_1 + N_2);
- sliding otherwise: each face rubs with mu_k N_i against the motion, and the object of mass m
  moves by m s'' = L - mu_k (N_1 + N_2) sgn(s'), until its speed crosses zero with the load
  back inside the cone (stuck again), or its contacts leave the faces (lost: it falls out).

Both fingers then carry the *same* global F_y, +f_i in each finger's own frame (both y axes
run along the beams towards the tips); SPEC §6 notes that this load case lies outside the
estimator's 7-unknown model. The contact points move with the object, d_y_i + s on both.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

GRAVITY_M_PER_S2 = 9.80665
# Kinetic friction as a share of static: rubber and metal on metal run at 0.6-0.9.
KINETIC_FRACTION = 0.8
LOAD_KINDS = ('ramp', 'jerk', 'weight')


@dataclass(frozen=True)
class FaceLoad:
    """An outside load on the object along +y (N), from ``start_s`` of simulated time.

    ``ramp``: rising at ``rate_n_per_s`` up to ``force_n``; ``jerk``: ``force_n`` at once;
    ``weight``: the object's weight m g (``force_n`` unused; the gripper's tips pointing down).
    """

    kind: str = 'ramp'
    force_n: float = 8.0
    rate_n_per_s: float = 2.0
    start_s: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in LOAD_KINDS:
            raise ValueError(f'face_load kind {self.kind!r}: expected one of {LOAD_KINDS}')
        for name in ('force_n', 'rate_n_per_s', 'start_s'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not math.isfinite(value):
                raise ValueError(f'face_load {name} must be a finite number, got {value!r}')
        if self.rate_n_per_s <= 0.0:
            raise ValueError(f'face_load rate_n_per_s={self.rate_n_per_s} must be > 0')
        if self.start_s < 0.0:
            raise ValueError(f'face_load start_s={self.start_s} must be >= 0')

    def at(self, time_s: float, mass_kg: float) -> float:
        """L(t), N."""
        if time_s < self.start_s:
            return 0.0
        if self.kind == 'weight':
            return mass_kg * GRAVITY_M_PER_S2
        if self.kind == 'jerk':
            return self.force_n
        ramp_n = self.rate_n_per_s * (time_s - self.start_s)
        return math.copysign(min(ramp_n, abs(self.force_n)), self.force_n)


class SlidingObject:
    """The object's slide s along y under the load and the faces' friction (module docstring).

    ``reach_m``: how far it may slide, either way, before its contacts leave the faces.
    """

    def __init__(self, load: FaceLoad, friction_coefficient: float, mass_kg: float,
                 reach_m: tuple[float, float]) -> None:
        self.load = load
        self.mu = friction_coefficient
        self.mass_kg = mass_kg
        self.reach_m = reach_m          # (towards -y, towards +y), both >= 0
        self.slide_m = 0.0
        self.speed_m_per_s = 0.0
        self.load_n = 0.0
        self.lost = False
        self.held = False               # both fingers have touched it
        self.face_forces_n = (0.0, 0.0)  # f_i: the force along +y the object puts on finger i

    @property
    def sliding(self) -> bool:
        return self.speed_m_per_s != 0.0

    def step(self, time_s: float, dt_s: float, normals_n: tuple[float, float]) -> None:
        """Advance ``dt_s`` to ``time_s`` with the fingers' normal forces ``normals_n``."""
        if self.lost:
            self.face_forces_n = (0.0, 0.0)
            return
        grip = normals_n[0] + normals_n[1]
        if not self.held:
            if normals_n[0] > 0.0 and normals_n[1] > 0.0:
                self.held = True    # from the first grasp on, the faces alone hold it
            else:
                self.face_forces_n = (0.0, 0.0)
                return              # still on its support (a table, a fixture)
        load = self.load.at(time_s, self.mass_kg)
        self.load_n = load
        if self.speed_m_per_s == 0.0 and grip > 0.0 and abs(load) <= self.mu * grip:
            self.face_forces_n = (load * normals_n[0] / grip, load * normals_n[1] / grip)
            return
        kinetic = KINETIC_FRACTION * self.mu
        direction = math.copysign(1.0, self.speed_m_per_s if self.speed_m_per_s != 0.0
                                  else load)
        friction = kinetic * grip * direction
        speed = self.speed_m_per_s + (load - friction) / self.mass_kg * dt_s
        if speed * direction <= 0.0 and abs(load) <= self.mu * grip:
            speed = 0.0                 # friction stopped it, and holds it
        self.slide_m += 0.5 * (self.speed_m_per_s + speed) * dt_s
        self.speed_m_per_s = speed
        self.face_forces_n = (kinetic * normals_n[0] * direction,
                              kinetic * normals_n[1] * direction)
        if not -self.reach_m[0] <= self.slide_m <= self.reach_m[1]:
            self.lost = True
            self.face_forces_n = (0.0, 0.0)
