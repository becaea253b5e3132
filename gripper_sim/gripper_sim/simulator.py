"""The simulated gripper: plant, contact, sensors and faults behind one small class.

ROS-free. ``Simulator.advance(voltage_v, duration_s)`` integrates the mechanics
(:mod:`gripper_sim.plant`, report eqs 2.11-2.16) at a fixed step with the voltage held;
``sample()`` returns what the converters would read, a
:class:`gripper_driver.calibration.RawSample` (eqs 5.47, 5.48); ``truth`` is the ground truth
the tests and benchmarks compare against. The voltage is never clipped here (the +/-24 V limit
is the driver's job): a voltage beyond description.motor.max_voltage_v is applied and counted
in ``truth.overvoltage_count``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gripper_description.description import GripperDescription
from gripper_driver.calibration import RawSample
from gripper_sim.faults import FaultInjector, Faults
from gripper_sim.gauges import GaugeUnit
from gripper_sim.plant import Plant, PlantConfig
from gripper_sim.scenario import Contact, Scenario, load_scenario
from gripper_sim.sensors import SensorConfig, Sensors

# 0.5 ms: four steps per 500 Hz sample. The electrical part is exact at any step (ZOH); the
# step only limits how finely contact onset, locking and end stops are resolved (4.4 um of
# travel at the free speed) and the contact oscillation (<= 24 rad/s at 5e6 N/m, h w = 0.012).
DEFAULT_STEP_S = 5e-4


@dataclass(frozen=True)
class GroundTruth:
    """The simulator's true state. Per-finger arrays: index 0 finger 1, index 1 finger 2."""

    time_s: float
    opening_m: float
    velocity_m_per_s: float
    motor_velocity_m_per_s: float
    current_a: float
    voltage_v: float
    motor_force_n: float
    in_contact: tuple[bool, bool]
    force_n: np.ndarray        # (2, 3) (F_x, F_y, F_z) in each finger's own frame
    location_m: np.ndarray     # (2, 2) (d_x, d_y), d_y from each finger's lower front gauge
    strain: np.ndarray         # (8,) noiseless strains of gauges 1-8 (the unit's, offsets in)
    object_centre_m: float | None
    overvoltage_count: int     # advance() calls whose |voltage| exceeded motor.max_voltage_v
    peak_voltage_v: float      # largest |voltage| applied since reset()

    @property
    def holding_force_n(self) -> float:
        """Mean of the two fingers' normal forces (the holding force of a proper grasp)."""
        return float(0.5 * (self.force_n[0, 2] + self.force_n[1, 2]))


class Simulator:
    """The gripper in simulation. Deterministic for a seed."""

    def __init__(self, description: GripperDescription, scenario: Scenario | None = None, *,
                 seed: int = 0, step_s: float = DEFAULT_STEP_S, ideal: bool = False,
                 plant_config: PlantConfig | None = None,
                 sensor_config: SensorConfig | None = None,
                 gauges: GaugeUnit | None = None) -> None:
        if ideal and plant_config is not None:
            raise ValueError('give either ideal=True or a plant_config, not both')
        self.description = description
        # The gauges the world has: the exact model (SPEC §6) unless a unit is given.
        self.gauges = gauges if gauges is not None else GaugeUnit.exact(description.beam)
        self.seed = seed
        self.scenario = scenario if scenario is not None else load_scenario()
        self.plant = Plant(description, PlantConfig.ideal() if ideal else plant_config,
                           step_s=step_s, opening_m=self._initial_opening_m())
        self.sensor_config = sensor_config or SensorConfig()
        self._faults = Faults()
        self.reset()

    @property
    def step_s(self) -> float:
        return self.plant.step_s

    @property
    def time_s(self) -> float:
        return self._steps * self.plant.step_s

    def _initial_opening_m(self) -> float:
        initial = self.scenario.initial_opening_m
        return self.description.stroke.max_opening_m if initial is None else initial

    def reset(self, opening_m: float | None = None) -> None:
        """Back to time 0 at rest (at ``opening_m`` or the scenario's start), re-seeded."""
        rng = np.random.default_rng(self.seed)
        sensor_rng, fault_rng = rng.spawn(2)
        self.plant.reset(self._initial_opening_m() if opening_m is None else opening_m)
        self.contact = Contact(self.scenario.object, self.description.beam) \
            if self.scenario.object is not None else None
        self.sensors = Sensors(self.description, self.sensor_config, rng=sensor_rng)
        self.injector = FaultInjector(self.description, fault_rng)
        self.injector.set(self._faults)
        self._cache_key: tuple | None = None
        self._steps = 0
        self._target_steps = 0.0
        self._sequence = 0
        self.voltage_v = 0.0
        self.overvoltage_count = 0
        self.peak_voltage_v = 0.0

    def set_scenario(self, scenario: Scenario) -> None:
        """Replace the object at the current time; the fingers keep their state."""
        self.scenario = scenario
        self.contact = Contact(scenario.object, self.description.beam) \
            if scenario.object is not None else None
        self._cache_key = None

    @property
    def faults(self) -> Faults:
        return self._faults

    @faults.setter
    def faults(self, faults: Faults) -> None:
        """Activate sensor faults at run time (``Faults()`` clears them)."""
        self._faults = faults
        self.injector.set(faults)

    def advance(self, voltage_v: float, duration_s: float) -> None:
        """Integrate ``duration_s`` with ``voltage_v`` held (zero-order hold), not clipped.

        Durations that are not a multiple of the step accumulate, so repeated calls keep time.
        """
        if not math.isfinite(voltage_v):
            raise ValueError(f'voltage_v must be finite, got {voltage_v}')
        if not (math.isfinite(duration_s) and duration_s >= 0.0):
            raise ValueError(f'duration_s must be finite and >= 0, got {duration_s}')
        self.voltage_v = float(voltage_v)
        magnitude = abs(self.voltage_v)
        if magnitude > self.description.motor.max_voltage_v:
            self.overvoltage_count += 1
        self.peak_voltage_v = max(self.peak_voltage_v, magnitude)
        self._target_steps += duration_s / self.plant.step_s
        steps = int(self._target_steps - self._steps + 1e-6)
        if steps > 0:
            self.plant.advance(self.voltage_v, steps, self.contact)
            self._steps += steps
            if self.contact is not None and self.contact.slider is not None:
                step_s = self.plant.step_s
                opening_m = self.plant.state.opening_m
                for k in range(steps):    # the slide at the plant's step (0.5 ms)
                    self.contact.slide(self.time_s - (steps - 1 - k) * step_s, step_s,
                                       opening_m)

    def advance_powered(self, voltage_v: float, duration_s: float, powered_s: float) -> float:
        """Integrate ``duration_s`` as a board does: ``voltage_v`` for its first ``powered_s``
        (what is left of the command's lease or the watchdog), zero volts after. Returns the
        voltage held at the end (0 once the lease ran out)."""
        powered_s = min(max(0.0, powered_s), duration_s)
        self.advance(voltage_v, powered_s)
        if powered_s >= duration_s:
            return voltage_v
        self.advance(0.0, duration_s - powered_s)
        return 0.0

    def _contacts(self) -> tuple[tuple[bool, bool], np.ndarray, np.ndarray, np.ndarray]:
        """(in_contact, force (2, 3), location (2, 2), noiseless strain (8,)) now.

        Cached on the normal forces (they determine the tangential ones; the locations are fixed
        per object): a held grasp (self-locked) or free motion reuses the strains instead of
        re-evaluating eqs 4.34-4.44 at every sample.
        """
        opening_m = self.plant.state.opening_m
        contact = self.contact
        if contact is not None:
            contact.settle(opening_m)   # a loose object is in equilibrium at any opening
        key = (id(contact), None if contact is None else
               (contact.normal_forces_n(opening_m), contact.state_key()))
        if key == self._cache_key:
            return self._cache
        if contact is None:
            in_contact = (False, False)
            force = np.zeros((2, 3))
            location = np.array([[0.0, self.description.beam.face_centre_y_m]] * 2)
        else:
            contacts = contact.contacts(opening_m)
            in_contact, force, location = contacts.in_contact, contacts.force_n, contacts.location_m
        self._cache_key = key
        self._cache = (in_contact, force, location, self.gauges.strains(force, location))
        return self._cache

    def strain(self) -> np.ndarray:
        """Noiseless strains of gauges 1-8 now (:mod:`gripper_sim.gauges`, eqs 4.34-4.44)."""
        return self._contacts()[3].copy()

    def sample(self, stamp_s: float | None = None) -> RawSample:
        """What the converters read now; ``stamp_s`` defaults to the simulated time."""
        time_s = self.time_s
        faults = self._faults
        counts, codes = self.sensors.read(
            time_s, self.plant.state.opening_m, self._contacts()[3],
            extra_strain_noise=faults.burst_strain_noise,
            extra_potentiometer_noise_counts=faults.burst_potentiometer_noise_counts,
            temperature_coefficient_per_k=self.gauges.temperature_coefficient_per_k)
        self._sequence += 1
        raw = RawSample(sequence=self._sequence, stamp_s=time_s if stamp_s is None else stamp_s,
                        potentiometer_counts=counts, strain_codes=codes,
                        armature_voltage_v=self.voltage_v)
        return self.injector.apply(raw)

    @property
    def truth(self) -> GroundTruth:
        state = self.plant.state
        in_contact, force, location, strain = self._contacts()
        return GroundTruth(
            time_s=self.time_s, opening_m=state.opening_m,
            velocity_m_per_s=state.finger_velocity_m_per_s,
            motor_velocity_m_per_s=state.velocity_m_per_s, current_a=state.current_a,
            voltage_v=self.voltage_v, motor_force_n=self.plant.motor_force_n,
            in_contact=in_contact, force_n=force.copy(), location_m=location.copy(),
            strain=strain.copy(),
            object_centre_m=None if self.contact is None else self.contact.centre_m,
            overvoltage_count=self.overvoltage_count, peak_voltage_v=self.peak_voltage_v)
