"""Objects between the fingers and their contact: scenarios by name or from YAML.

ROS-free. Geometry, in a frame along the opening with its origin midway between the finger
faces: finger 1's face is at -x/2, finger 2's at +x/2 (x the opening; the rack and pinion
moves them symmetrically). An object of width w centred at c has faces at c -/+ w/2, so the
penetrations, and the one-sided contact forces with stiffness k, are::

    p1 = w/2 - c - x/2,   p2 = w/2 + c - x/2,   F_i = k max(p_i, 0)

and the generalised load on the opening is Q = (F_1 + F_2) / 2 (see :mod:`gripper_sim.plant`).
Finger 1 touches first when c < 0 (at x = w - 2c), finger 2 when c > 0 (at x = w + 2c).

- A bolted object is fixed in space (the report's zero-gravity targets): once both fingers
  touch, the opening stops changing apart from the contact compliance; a bolted object off
  centre stops the fingers when the first one touches (one-finger contact).
- A loose object is quasi-static and slides when the difference of the finger forces exceeds
  ``sliding_force_n`` (its fixture's friction): the first finger pushes it with that force
  until the second touches; then it is squeezed, centred.

An outside load along the faces (``face_load``: a ramping drag, a jerk, the object's weight)
is held by Coulomb friction at each face (``friction_coefficient``, ``mass_kg``); past the
friction limit the object slides along both faces and falls out (:mod:`gripper_sim.slip`).
"Bolted" concerns the opening axis only.

Tangential forces of a tilted object, in finger 1's frame: (F_x, F_y) =
``tangential_force_n`` + ``tangential_per_normal`` * F_z on each finger in contact; finger 2
sees (F_x, -F_y, F_z) in its own frame (SPEC §6: the tangential loads on the object
cancel). Contact
points are given as offsets (d_x, d_y - d_y,centre) from the face centre, so a scenario does
not restate the finger geometry (description.beam.face_centre_y_m).
"""
from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass, field, fields

import numpy as np
import yaml

from gripper_description.description import BeamParams
from gripper_sim.slip import FaceLoad, SlidingObject

SCENARIO_DIR = pathlib.Path(__file__).resolve().parent / 'scenarios'
DEFAULT_SCENARIO = 'centred'
# Contact stiffness range the simulator accepts (1e5-5e6 N/m is the tested, stable range).
STIFFNESS_RANGE_N_PER_M = (1.0e4, 1.0e8)


@dataclass(frozen=True)
class ObjectSpec:
    """An object between the fingers (defaults: the centred, bolted 3 cm object)."""

    width_m: float = 0.03
    centre_offset_m: float = 0.0
    bolted: bool = True
    contact_stiffness_n_per_m: float = 1.0e6
    sliding_force_n: float = 1.0
    contact_offset_m: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))
    tangential_force_n: tuple[float, float] = (0.0, 0.0)
    tangential_per_normal: tuple[float, float] = (0.0, 0.0)
    # An outside load along the faces (gripper_sim.slip): None, the object cannot move along
    # them (its fixture holds it, as in the report's zero-gravity targets).
    face_load: FaceLoad | None = None
    friction_coefficient: float = 0.5     # static, at each face (kinetic: slip.KINETIC_FRACTION)
    mass_kg: float = 0.1

    def __post_init__(self) -> None:
        if isinstance(self.face_load, dict):
            object.__setattr__(self, 'face_load', FaceLoad(**self.face_load))
        # Normalise YAML lists to tuples, then check each value with a reason naming its bound.
        object.__setattr__(self, 'contact_offset_m',
                           tuple(tuple(float(v) for v in row) for row in self.contact_offset_m))
        object.__setattr__(self, 'tangential_force_n',
                           tuple(float(v) for v in self.tangential_force_n))
        object.__setattr__(self, 'tangential_per_normal',
                           tuple(float(v) for v in self.tangential_per_normal))
        if not isinstance(self.bolted, bool):
            raise ValueError(f'bolted must be true or false, got {self.bolted!r}')
        _check('width_m', self.width_m, low=0.0, low_open=True)
        _check('centre_offset_m', self.centre_offset_m)
        low, high = STIFFNESS_RANGE_N_PER_M
        _check('contact_stiffness_n_per_m', self.contact_stiffness_n_per_m, low=low, high=high)
        _check('sliding_force_n', self.sliding_force_n, low=0.0)
        _check('friction_coefficient', self.friction_coefficient, low=0.0, low_open=True,
               high=5.0)
        _check('mass_kg', self.mass_kg, low=0.0, low_open=True, high=100.0)
        if self.face_load is not None and not isinstance(self.face_load, FaceLoad):
            raise ValueError(f'face_load must be a mapping (kind, force_n, rate_n_per_s, '
                             f'start_s), got {self.face_load!r}')
        if len(self.contact_offset_m) != 2 or any(len(row) != 2 for row in self.contact_offset_m):
            raise ValueError('contact_offset_m needs two (d_x, d_y) pairs, one per finger, '
                             f'got {self.contact_offset_m}')
        for name in ('tangential_force_n', 'tangential_per_normal'):
            if len(getattr(self, name)) != 2:
                raise ValueError(f'{name} needs two values (F_x, F_y), got {getattr(self, name)}')
        for value in (*sum(self.contact_offset_m, ()), *self.tangential_force_n,
                      *self.tangential_per_normal):
            _check('contact offsets and tangential forces', value)


@dataclass(frozen=True)
class Scenario:
    """A named situation: the object (None: nothing to grasp) and the starting opening."""

    name: str
    description: str = ''
    object: ObjectSpec | None = field(default_factory=ObjectSpec)
    initial_opening_m: float | None = None  # None: fully open (the stroke's maximum)

    def __post_init__(self) -> None:
        if self.initial_opening_m is not None:
            _check('initial_opening_m', self.initial_opening_m, low=0.0)


def _check(name: str, value: float, *, low: float | None = None, high: float | None = None,
           low_open: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f'{name} must be a finite number, got {value!r}')
    if low is not None and (value <= low if low_open else value < low):
        raise ValueError(f'{name}={value} is below its minimum {low}'
                         + (' (exclusive)' if low_open else ''))
    if high is not None and value > high:
        raise ValueError(f'{name}={value} is above its maximum {high}')


def scenario_from_mapping(mapping: dict, default_name: str = 'custom') -> Scenario:
    """Build a scenario from a YAML-style mapping; unknown keys are refused, not ignored."""
    known = {f.name for f in fields(Scenario)}
    unknown = set(mapping) - known
    if unknown:
        raise ValueError(f'unknown scenario keys {sorted(unknown)}; known: {sorted(known)}')
    values = dict(mapping)
    values.setdefault('name', default_name)
    raw_object = values.get('object', {})
    if raw_object is not None:
        object_keys = {f.name for f in fields(ObjectSpec)}
        unknown = set(raw_object) - object_keys
        if unknown:
            raise ValueError(f'unknown object keys {sorted(unknown)}; known: {sorted(object_keys)}')
        values['object'] = ObjectSpec(**raw_object)
    return Scenario(**values)


def list_scenarios() -> list[str]:
    """Names of the scenarios shipped in gripper_sim/scenarios/."""
    return sorted(path.stem for path in SCENARIO_DIR.glob('*.yaml'))


def load_scenario(name_or_path: str | pathlib.Path = DEFAULT_SCENARIO) -> Scenario:
    """A shipped scenario by name ("centred", ...) or a scenario YAML file by path."""
    path = pathlib.Path(name_or_path)
    if path.suffix not in ('.yaml', '.yml'):
        path = SCENARIO_DIR / f'{name_or_path}.yaml'
        if not path.is_file():
            raise ValueError(f'unknown scenario {name_or_path!r}; shipped: {list_scenarios()}')
    elif not path.is_file():
        raise ValueError(f'scenario file {path} does not exist')
    mapping = yaml.safe_load(path.read_text()) or {}
    if not isinstance(mapping, dict):
        raise ValueError(f'{path}: a scenario is a mapping, got {type(mapping).__name__}')
    try:
        return scenario_from_mapping(mapping, default_name=path.stem)
    except (TypeError, ValueError) as error:
        raise ValueError(f'{path}: {error}') from error


@dataclass(frozen=True)
class FingerContacts:
    """Per-finger contact at one instant: forces in each finger's own frame, (d_x, d_y)."""

    in_contact: tuple[bool, bool]
    force_n: np.ndarray      # (2, 3): (F_x, F_y, F_z) per finger, own frame
    location_m: np.ndarray   # (2, 2): (d_x, d_y) per finger, d_y from its lower front gauge


class Contact:
    """The object's run-time state (its centre moves if it is loose) and its contact forces."""

    def __init__(self, spec: ObjectSpec, beam: BeamParams) -> None:
        self.spec = spec
        self.half_width_m = 0.5 * spec.width_m
        self.stiffness = spec.contact_stiffness_n_per_m
        self.sliding_force_n = spec.sliding_force_n
        self.bolted = spec.bolted
        self.centre_m = spec.centre_offset_m
        self.location_m = np.array([[dx, beam.face_centre_y_m + dy]
                                    for dx, dy in spec.contact_offset_m])
        self.slider: SlidingObject | None = None
        if spec.face_load is not None:
            bottom = beam.face_centre_y_m - 0.5 * beam.face_length_m
            top = beam.face_centre_y_m + 0.5 * beam.face_length_m
            ys = self.location_m[:, 1]
            self.slider = SlidingObject(spec.face_load, spec.friction_coefficient, spec.mass_kg,
                                        (max(float(np.min(ys - bottom)), 0.0),
                                         max(float(np.min(top - ys)), 0.0)))

    def slide(self, time_s: float, dt_s: float, opening_m: float) -> None:
        """Advance the object along the faces (gripper_sim.slip) by ``dt_s`` to ``time_s``."""
        if self.slider is not None:
            self.slider.step(time_s, dt_s, self.normal_forces_n(opening_m))

    def state_key(self) -> tuple:
        """What the contact forces depend on besides the normal forces (a cache key)."""
        slider = self.slider
        return () if slider is None else (slider.slide_m, slider.face_forces_n, slider.lost)

    def normal_forces_n(self, opening_m: float) -> tuple[float, float]:
        """(F_1, F_2) = k max(p_i, 0) at the current object position (0 once it fell out)."""
        if self.slider is not None and self.slider.lost:
            return 0.0, 0.0
        reach = self.half_width_m - 0.5 * opening_m
        p1, p2 = reach - self.centre_m, reach + self.centre_m
        k = self.stiffness
        return (k * p1 if p1 > 0.0 else 0.0), (k * p2 if p2 > 0.0 else 0.0)

    def load_n(self, opening_m: float) -> float:
        """Q = (F_1 + F_2) / 2 on the opening, after sliding a loose object to equilibrium."""
        if not self.bolted:
            self.settle(opening_m)
        f1, f2 = self.normal_forces_n(opening_m)
        return 0.5 * (f1 + f2)

    def settle(self, opening_m: float) -> None:
        """Slide a loose object until |F_1 - F_2| <= sliding force (closed form, both cases)."""
        if self.bolted:
            return
        f1, f2 = self.normal_forces_n(opening_m)
        limit, k = self.sliding_force_n, self.stiffness
        reach = self.half_width_m - 0.5 * opening_m
        if f1 - f2 > limit:
            # Finger 1 pushes towards +: alone if finger 2 still has not reached the object.
            centre = reach - limit / k
            self.centre_m = centre if centre + reach <= 0.0 else -limit / (2.0 * k)
        elif f2 - f1 > limit:
            centre = limit / k - reach
            self.centre_m = centre if reach - centre <= 0.0 else limit / (2.0 * k)

    def contacts(self, opening_m: float) -> FingerContacts:
        """Forces (own frames) and locations of both fingers at ``opening_m``."""
        normals = self.normal_forces_n(opening_m)
        tangential = np.asarray(self.spec.tangential_force_n)
        per_normal = np.asarray(self.spec.tangential_per_normal)
        forces = np.zeros((2, 3))
        for finger, normal in enumerate(normals):
            if normal > 0.0:
                fx, fy = tangential + per_normal * normal
                forces[finger] = (fx, fy, normal)
        forces[1, 1] = -forces[1, 1]      # finger 2's own frame: (F_x, -F_y, F_z)
        location = self.location_m.copy()
        if self.slider is not None:       # the same global F_y on both, +y in both frames
            for finger, normal in enumerate(normals):
                if normal > 0.0:
                    forces[finger, 1] += self.slider.face_forces_n[finger]
            location[:, 1] += self.slider.slide_m
        return FingerContacts(in_contact=(normals[0] > 0.0, normals[1] > 0.0),
                              force_n=forces, location_m=location)
