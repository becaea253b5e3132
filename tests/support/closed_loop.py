"""A ROS-free closed loop for tests and benchmarks: simulator -> driver path -> controller.

Each cycle at the sample rate: the simulator's :class:`RawSample` goes through the driver's
:class:`Calibration` (eqs 5.47, 5.48) and :class:`RateEstimator`; the holding forces are eq.
4.45 (:func:`gripper_estimation.beam.finger_holding_forces_n`, no estimator); the controller's
voltage is clamped at +/- max_voltage_v as the driver does and held for one period
(zero-order hold). A saturated strain code is reported as a sensor fault, as the driver would.
``delay_samples`` hands the controller each sample that many periods late (stamps and all):
the loop delay of DDS, a serial link and a loaded CPU. ``loss_probability`` drops that share
of the samples before the controller (seeded): it is not stepped then, and the voltage it
last commanded stays on the motor, as the driver holds it within its lease; its next step
is told the time since its last one. With an ``estimator`` (a
:class:`gripper_estimation.estimator.ContactEstimator`) every sample also goes through it, as
the estimator node takes every sample, and the controller is told its slip report
(:meth:`GripperController.observe_slip`), as the controller node is by ``contact``.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field, replace

import numpy as np

from gripper_control.controller import (
    GripperController,
    Measurement,
    StepResult,
    measurement_from_sample,
)
from gripper_control.modes import Mode, refusal_code
from gripper_description.description import GripperDescription
from gripper_driver.calibration import Calibration, RateEstimator
from gripper_estimation.beam import BeamSections
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from gripper_sim.units import PlantUnit


@dataclass
class Trace:
    """Per-cycle record: time, true opening/speed/finger forces, mode, voltage."""

    time_s: list[float] = field(default_factory=list)
    opening_m: list[float] = field(default_factory=list)
    velocity_m_per_s: list[float] = field(default_factory=list)
    force_n: list[tuple[float, float]] = field(default_factory=list)
    mode: list[int] = field(default_factory=list)
    voltage_v: list[float] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: np.asarray(getattr(self, name)) for name in
                ('time_s', 'opening_m', 'velocity_m_per_s', 'force_n', 'mode', 'voltage_v')}


class ClosedLoop:
    """Simulator + calibration + controller at a fixed sample rate (default 500 Hz)."""

    def __init__(self, simulator, controller: GripperController | None = None, *,
                 sample_rate_hz: float = 500.0, record: bool = True,
                 delay_samples: int = 0, loss_probability: float = 0.0,
                 loss_seed: int = 0, estimator=None,
                 description: GripperDescription | None = None) -> None:
        self.sim = simulator
        self.estimator = estimator
        self.contact = None             # the estimator's last result
        # the suite's description (calibration, controller); by default the simulator's, a
        # simulated unit's own is not the suite's (gripper_sim.units)
        description = description or simulator.description
        self.controller = controller or GripperController(description)
        self.calibration = Calibration(description.potentiometer, description.bridge)
        self.rate = RateEstimator()
        self.sections = BeamSections.from_params(description.beam)
        self.period_s = 1.0 / sample_rate_hz
        self.max_voltage_v = description.motor.max_voltage_v
        self._code_limits = description.bridge.code_limits()
        self.record = record
        self.trace = Trace()
        self.last: StepResult | None = None
        self.measurement: Measurement | None = None
        self._in_flight: collections.deque[Measurement] = collections.deque()
        self.delay_samples = delay_samples
        self.loss_probability = loss_probability
        self._loss_rng = np.random.default_rng(loss_seed)
        self._voltage_v = 0.0           # on the motor now
        self._since_step_s = 0.0        # since the controller last stepped

    def set_sample_rate(self, sample_rate_hz: float) -> None:
        """Sample (and step the controller) at ``sample_rate_hz`` from now on: a long hold
        at a fraction of the driver's rate, as a loaded controller steps (its averages see
        fewer samples, so more noise), in a fraction of the time."""
        self.period_s = 1.0 / sample_rate_hz

    def measure(self) -> Measurement:
        raw = self.sim.sample()
        calibrated = self.calibration.apply(raw)
        rate = self.rate.update(raw.stamp_s, calibrated.opening_m)
        codes = np.asarray(raw.strain_codes)
        low, high = self._code_limits
        saturated = np.flatnonzero((codes <= low) | (codes >= high))
        fault_reason = (f'strain channel(s) {[int(c) + 1 for c in saturated]} saturated'
                        if saturated.size else '')
        if self.estimator is not None:
            self.contact = self.estimator.update(raw.stamp_s, calibrated.strain,
                                                 calibrated.opening_m)
            self.controller.observe_slip(raw.stamp_s, self.contact.slip)
        return measurement_from_sample(calibrated, self.sections, opening_rate_m_per_s=rate,
                                       fault=bool(saturated.size), fault_reason=fault_reason)

    def step(self, measurement: Measurement | None = None) -> StepResult:
        """One cycle; ``measurement`` overrides the fresh sample (e.g. to test stale data)."""
        lost = False
        if measurement is None:
            self._in_flight.append(self.measure())
            while len(self._in_flight) > self.delay_samples + 1:
                self._in_flight.popleft()
            measurement = self._in_flight[0]
            lost = self.loss_probability > 0.0 and \
                self._loss_rng.random() < self.loss_probability
        self._since_step_s += self.period_s
        if lost and self.last is not None:
            result = self.last                # not stepped: its last voltage stays on
        else:
            self.measurement = measurement
            result = self.controller.step(measurement, self._since_step_s)
            self._since_step_s = 0.0
            self._voltage_v = min(max(result.voltage_v, -self.max_voltage_v),
                                  self.max_voltage_v)
        voltage = self._voltage_v
        self.sim.advance(voltage, self.period_s)
        self.last = result
        if self.record:
            truth = self.sim.truth
            t = self.trace
            t.time_s.append(truth.time_s)
            t.opening_m.append(truth.opening_m)
            t.velocity_m_per_s.append(truth.velocity_m_per_s)
            t.force_n.append((float(truth.force_n[0, 2]), float(truth.force_n[1, 2])))
            t.mode.append(int(result.state.mode) if result.state is not None else -1)
            t.voltage_v.append(voltage)
        return result

    def run(self, duration_s: float, *, until=None, settle_s: float = 0.0) -> StepResult:
        """Run for ``duration_s``, or until ``until(result)`` has held for ``settle_s``."""
        steps = int(round(duration_s / self.period_s))
        held_since: float | None = None
        result = self.last
        for _ in range(steps):
            result = self.step()
            if until is not None:
                if until(result):
                    now = self.sim.time_s
                    held_since = now if held_since is None else held_since
                    if now - held_since >= settle_s:
                        break
                else:
                    held_since = None
        return result

    def run_until_mode(self, modes: tuple[Mode, ...], timeout_s: float,
                       settle_s: float = 0.0) -> StepResult:
        return self.run(timeout_s, until=lambda r: r.state.mode in modes, settle_s=settle_s)


# Moves from the open end stop, for the positioning tests and bench ------------------------
ZERO_VOLTAGE_V = 0.05     # |V| below this has no sign (the ramp passes through 0 V)


@dataclass
class ClosingMove:
    """A closing move of ``distance_m`` and what the loop recorded from its command on:
    the trace's arrays with time from the command, the target and the controller's last
    state."""

    target_m: float
    trace: dict[str, np.ndarray]
    state: object

    def settle_s(self, band_m: float) -> float:
        """The first time after which the opening stays within ``band_m`` of the target
        (inf if it is outside at the end, 0 if it never leaves)."""
        t, x = self.trace['time_s'], self.trace['opening_m']
        outside = np.flatnonzero(np.abs(x - self.target_m) > band_m)
        if not outside.size:
            return 0.0
        return math.inf if outside[-1] + 1 >= t.size else float(t[outside[-1] + 1])

    def overshoot_m(self) -> float:
        """How far the closing move went past (below) its target."""
        return max(0.0, float(np.max(self.target_m - self.trace['opening_m'])))

    def final_error_m(self) -> float:
        return abs(float(self.trace['opening_m'][-1]) - self.target_m)

    def sign_changes(self) -> int:
        """Sign changes of the voltage the motor got (|V| < ZERO_VOLTAGE_V is no sign)."""
        voltage = self.trace['voltage_v']
        signs = np.sign(voltage[np.abs(voltage) > ZERO_VOLTAGE_V])
        return int(np.sum(signs[1:] != signs[:-1]))

    def first_braking(self) -> tuple[float, float]:
        """(distance to the target, speed the sample before) at the first sample the motor
        brakes (a closing move brakes at positive voltage); NaNs if it never does."""
        braking = np.flatnonzero(self.trace['voltage_v'] > ZERO_VOLTAGE_V)
        if not braking.size:
            return math.nan, math.nan
        k = int(braking[0])
        return (float(self.trace['opening_m'][k] - self.target_m),
                float(-self.trace['velocity_m_per_s'][max(k - 1, 0)]))


def closing_move(simulator, controller, distance_m: float, duration_s: float, *,
                 delay_samples: int = 0, loss_probability: float = 0.0,
                 loss_seed: int = 0, description: GripperDescription | None = None
                 ) -> ClosingMove:
    """Close by ``distance_m`` from where ``simulator`` starts (10 samples first, so the
    controller has a state), for ``duration_s`` of simulated time; the target is judged on
    the simulator's true opening. ``description``: the suite's, for :class:`ClosedLoop`."""
    loop = ClosedLoop(simulator, controller, delay_samples=delay_samples,
                      loss_probability=loss_probability, loss_seed=loss_seed,
                      description=description)
    for _ in range(10):
        loop.step()
    target = simulator.truth.opening_m - distance_m
    start_s = simulator.time_s
    controller.set_opening(target)
    loop.trace = Trace()
    loop.run(duration_s)
    trace = loop.trace.arrays()
    trace['time_s'] = trace['time_s'] - start_s
    return ClosingMove(target, trace, loop.last.state)


def unit_loop(description: GripperDescription, seed: int = 0, opening_m: float = 0.04,
              scenario: str = 'none', *, model=None, line=None):
    """Drawn unit ``seed`` of gripper_sim.units at ``opening_m`` in ``scenario``, under a
    controller on ``description`` (and ``model``, a PlantModel; default the description's),
    the driver reading the unit through ``line`` (default the description's nominal line, as
    the suite does), run for 0.5 s: (unit, loop)."""
    unit = PlantUnit.draw(description, seed)
    sim = Simulator(unit.description,
                    replace(load_scenario(scenario), initial_opening_m=opening_m),
                    seed=seed, plant_config=unit.plant)
    suite = description if line is None else replace(description, potentiometer=line)
    loop = ClosedLoop(sim, GripperController(suite, model=model), record=False,
                      description=suite)
    loop.run(0.5)
    return unit, loop


def assert_refused_unchanged(loop: ClosedLoop, start, code, record) -> None:
    """``start()`` is refused with ``code``; the next step's mode is the one before and
    ``record()`` (the run it would have started) is still None."""
    before = loop.last.state.mode
    reply = start()
    assert not reply.success and refusal_code(reply.message) == code, reply.message
    assert loop.step().state.mode == before and record() is None
