"""The controller core the ROS node calls: measurement in, armature voltage and state out.

ROS-free. ``GripperController.step(measurement, dt_s)`` runs at the sensor rate (or a 250 Hz
timer); service and action callbacks call ``set_opening``, ``set_force``, ``stop`` and
``command_gripper``, which validate and record an intent and reply at once (STYLE: the loop
owns the state). Each step

1. checks the data: a faulted measurement, or no new sample for ``stale_timeout_s`` -> FAULT;
2. estimates (x, v) with a model observer on eq. 3.17 driven by the applied voltage - the
   potentiometer's 0.069 mm counts make a differentiated opening too coarse for the switching
   test - and filters the holding force of eq. 4.45 (largest finger);
3. lets the supervisor choose the law, then ramps the voltage (continuous switching) and
   clamps it at +/- U as the driver does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gripper_common.reasons import coded
from gripper_control.blocked_gain import BlockedGainPlan, BlockedGainRun
from gripper_control.end_stops import EndStopSearch
from gripper_control.identification import ExcitationPlan, IdentificationRun
from gripper_control.low_pass import low_pass
from gripper_control.modes import (
    ControllerConfig,
    Fault,
    ForceIntent,
    Mode,
    OpeningIntent,
    Refusal,
    Reply,
    validate_force_intent,
    validate_opening_intent,
)
from gripper_control.plant_check import PlantCheck
from gripper_control.supervisor import Estimate, GoalStatus, Supervisor
from gripper_control.time_optimal import PlantModel, VoltageRamp
from gripper_description.description import GripperDescription
from gripper_driver.calibration import CalibratedSample
from gripper_estimation.beam import BeamSections, finger_holding_forces_n
from gripper_estimation.tare import FreedomMonitor, FreeOpening, ZeroTracker

# The IDLE detail while no sample has ever arrived (after the stale limit).
NO_SAMPLE_YET = 'no sensor data yet: waiting at 0 V (is the driver running?)'


@dataclass(frozen=True)
class Measurement:
    """One sensor sample as the driver publishes it (SensorReadings), in SI.

    ``finger_forces_n`` are the two fingers' holding forces F_z of eq. 4.45;
    ``armature_voltage_v`` is the voltage the driver reports applying (None: unknown, the
    controller then assumes its own last command).
    """

    stamp_s: float
    opening_m: float
    finger_forces_n: tuple[float, float]
    opening_rate_m_per_s: float = 0.0
    armature_voltage_v: float | None = None
    sequence: int | None = None
    fault: bool = False
    fault_reason: str = ''
    potentiometer_counts: int | None = None


def measurement_from_strain(sections: BeamSections, strain, *, stamp_s: float,
                            opening_m: float, opening_rate_m_per_s: float = 0.0,
                            armature_voltage_v: float | None = None,
                            sequence: int | None = None, fault: bool = False,
                            fault_reason: str = '',
                            potentiometer_counts: int | None = None) -> Measurement:
    """A :class:`Measurement` from the eight gauges' strains and the rest of a sample: the
    suite's one conversion (the node's SensorReadings, the tests' calibrated samples). The
    fingers' forces are F_z of eq. 4.45 (:func:`gripper_estimation.beam.finger_holding_forces_n`,
    the one definition)."""
    forces = finger_holding_forces_n(sections, strain)
    return Measurement(stamp_s=stamp_s, opening_m=opening_m,
                       finger_forces_n=(float(forces[0]), float(forces[1])),
                       opening_rate_m_per_s=opening_rate_m_per_s,
                       armature_voltage_v=armature_voltage_v, sequence=sequence, fault=fault,
                       fault_reason=fault_reason, potentiometer_counts=potentiometer_counts)


def measurement_from_sample(sample: CalibratedSample, sections: BeamSections, *,
                            opening_rate_m_per_s: float = 0.0, fault: bool = False,
                            fault_reason: str = '') -> Measurement:
    """A :class:`Measurement` from a calibrated sample (:func:`measurement_from_strain`)."""
    return measurement_from_strain(sections, sample.strain, stamp_s=sample.raw.stamp_s,
                                   opening_m=sample.opening_m,
                                   opening_rate_m_per_s=opening_rate_m_per_s,
                                   armature_voltage_v=sample.raw.armature_voltage_v,
                                   sequence=sample.raw.sequence, fault=fault,
                                   fault_reason=fault_reason,
                                   potentiometer_counts=sample.raw.potentiometer_counts)


def holding_force_n(finger_forces_n, free_below_n: float = 0.0) -> float:
    """The holding force the loop regulates, from the two fingers' F_z (eq. 4.45).

    Both fingers loaded (the smaller above half the larger): their mean, which halves the
    noise variance and has no bias; one finger only (an object off centre): that finger's force.
    Both below ``free_below_n`` (neither touches): their mean too - the larger of two noises
    around zero is biased up (by 0.56 sigma), it is no force.
    """
    low, high = sorted(float(f) for f in finger_forces_n)
    return 0.5 * (low + high) if low > 0.5 * high or high < free_below_n else high


@dataclass(frozen=True)
class ControllerState:
    """Snapshot for gripper_msgs/GripperState (NaN targets when none is active)."""

    mode: Mode
    opening_m: float
    opening_rate_m_per_s: float
    target_opening_m: float
    holding_force_n: float
    target_force_n: float
    voltage_v: float
    at_target: bool
    stalled: bool
    detail: str
    slip_reflex_armed: bool = False
    slip_reflex_steps: int = 0
    slipping: bool = False


@dataclass(frozen=True)
class StepResult:
    voltage_v: float
    state: ControllerState


class MotionObserver:
    """Observer of (opening, rate, disturbance acceleration) on eq. 3.17 plus a constant d.

    x' = v, v' = -c2 v + c1 u + d, d' = 0; measured y = x. Each step predicts exactly over dt
    under the held voltage (closed-form ZOH) and corrects with a gain placing the
    discrete error poles at exp(-omega dt) (x 0.8, 1, 1.25). d absorbs friction and model
    error, so the rate estimate has no steady bias.
    """

    # A sample further than this from the prediction is an outlier (a wiper lifting off the
    # potentiometer track, a noise spike): the free speed covers 18 um per 2 ms sample and the
    # model's error over a 0.3 s stall about 0.3 mm. Only JUMP_PERSIST_SAMPLES in a row move
    # the estimate there (the opening really is elsewhere).
    JUMP_GATE_M = 1e-3
    JUMP_PERSIST_SAMPLES = 3

    def __init__(self, model: PlantModel, bandwidth_rad_per_s: float = 40.0) -> None:
        self.model = model
        self.bandwidth = bandwidth_rad_per_s
        self._cache: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.state: np.ndarray | None = None
        self.outliers = 0

    def reset(self, opening_m: float, rate_m_per_s: float = 0.0) -> None:
        self.state = np.array([opening_m, rate_m_per_s, 0.0])

    DT_QUANTUM_S = 5.0e-5

    def discretise(self, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact zero-order-hold discretisation of eq. 3.17 plus the disturbance state.

        With e = exp(-c2 dt) and s = (1 - e) / c2, r = (dt - s) / c2:
        Phi = [[1, s, r], [0, e, s], [0, 0, 1]], Gamma = c1 [r, s, 0].
        """
        c1, c2 = self.model.c1_m_per_v_s2, self.model.c2_per_s
        e = math.exp(-c2 * dt_s)
        s = (1.0 - e) / c2
        r = (dt_s - s) / c2
        phi = np.array([[1.0, s, r], [0.0, e, s], [0.0, 0.0, 1.0]])
        return phi, c1 * np.array([r, s, 0.0])

    def _matrices(self, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # Sample intervals of a real link jitter by microseconds: the matrices are cached on a
        # 50 us grid (a 2.5 % step at 2 ms), so they are computed once per distinct interval.
        key = max(1, int(round(dt_s / self.DT_QUANTUM_S)))
        if key not in self._cache:
            dt_s = key * self.DT_QUANTUM_S
            phi, gamma = self.discretise(dt_s)
            poles = np.exp(-self.bandwidth * dt_s * np.array([0.8, 1.0, 1.25]))
            # Current-estimator form: error e+ = (I - L C) Phi e. Ackermann's formula for the
            # pair (Phi, C Phi): L = alpha(Phi) O^-1 [0, 0, 1]^T, O = [C Phi; C Phi^2; C Phi^3].
            rows = [np.linalg.matrix_power(phi, k)[0] for k in (1, 2, 3)]
            alpha = np.poly(poles)
            alpha_phi = sum(coefficient * np.linalg.matrix_power(phi, 3 - k)
                            for k, coefficient in enumerate(alpha))
            gain = alpha_phi @ np.linalg.solve(np.array(rows), np.array([0.0, 0.0, 1.0]))
            self._cache[key] = (phi, gamma, gain)
        return self._cache[key]

    def update(self, opening_m: float, voltage_v: float, dt_s: float) -> np.ndarray:
        if self.state is None or dt_s <= 0.0:
            if self.state is None:
                self.reset(opening_m)
            return self.state
        phi, gamma, gain = self._matrices(dt_s)
        predicted = phi @ self.state + gamma * voltage_v
        innovation = opening_m - predicted[0]
        if abs(innovation) > self.JUMP_GATE_M:
            self.outliers += 1
            if self.outliers < self.JUMP_PERSIST_SAMPLES:
                self.state = predicted      # ride over it on the model
            else:
                self.state = np.array([opening_m, predicted[1], predicted[2]])
                self.outliers = 0
            return self.state
        self.outliers = 0
        self.state = predicted + gain * innovation
        return self.state


class GripperController:
    """The hybrid force/position controller core (see the module docstring).

    API for the node::

        controller = GripperController(description, ControllerConfig())
        reply = controller.set_opening(0.03)              # SetOpening
        reply = controller.set_force(12.0, level=0, expected_width_m=0.03)   # SetForce
        reply = controller.stop()                         # std_srvs/Trigger stop
        reply = controller.command_gripper(0.03, 20.0)    # GripperCommand goal
        result = controller.step(measurement, dt_s)       # every sample
        result.voltage_v, result.state                    # ArmatureCommand, GripperState
        controller.goal_status()                          # GripperCommand result / feedback
    """

    def __init__(self, description: GripperDescription, config: ControllerConfig | None = None,
                 *, model: PlantModel | None = None, observer_bandwidth_rad_per_s: float = 40.0,
                 force_filter_time_constant_s: float = 0.015,
                 contact_filter_time_constant_s: float = 0.004) -> None:
        self.description = description
        self.config = config or ControllerConfig()
        self.model = model or PlantModel.from_description(description)
        self.supervisor = Supervisor(self.model, description.stroke.min_opening_m, self.config)
        self.observer = MotionObserver(self.model, observer_bandwidth_rad_per_s)
        self._observer_bandwidth = observer_bandwidth_rad_per_s
        self.plant_check = PlantCheck(self.model)   # has the plant drifted from the model?
        self.ramp = VoltageRamp(self.model.max_voltage_v, self.config.positioning.ramp_time_s)
        self.force_time_constant_s = force_filter_time_constant_s
        self.contact_time_constant_s = contact_filter_time_constant_s
        self._fast_forces: np.ndarray | None = None
        # What the state reports as the holding force (GripperState, joint_states effort,
        # `gripper status`): the fingers' forces averaged as the hold band judges them
        # (force.hold_average_s), not one 15 ms-filtered sample of the regulation's filter.
        self.report_time_constant_s = self.config.force.hold_average_s
        self._reported_forces: np.ndarray | None = None
        self._reported_samples = 0
        self.force_zero = ZeroTracker(self.config.force_zero, channels=2)
        # The evidence that the fingers are free (the open quarter of the stroke, or motion
        # with flat forces): the start-up zero of gauges whose offsets read as newtons.
        self.freedom = FreedomMonitor(
            self.config.force_zero, FreeOpening.of(self.config.force_zero, description.stroke,
                                                   None), 0.0)
        self.time_s = 0.0
        self._filtered_forces: np.ndarray | None = None
        self._last_key: tuple | None = None
        self._last_fresh_s = 0.0
        self._healthy_since_s: float | None = None
        self._last_measurement: Measurement | None = None
        self.voltage_v = 0.0
        self._step_dt = 0.0
        self.identification: IdentificationRun | None = None   # the last one started
        self.blocked_identification: BlockedGainRun | None = None   # likewise
        self._state = self._snapshot(None)

    # Intents ----------------------------------------------------------------------------------

    def _refuse_in_fault(self) -> Reply | None:
        if self.supervisor.mode == Mode.FAULT:
            return Reply.refused(Refusal.IN_FAULT,
                                 f'the controller is in FAULT ({self.supervisor.detail}); '
                                 'commands are accepted again once fresh, fault-free sensor '
                                 f'data has arrived for {self.config.fault_recovery_s:g} s')
        return None

    def set_opening(self, opening_m: float) -> Reply:
        """SetOpening: move in minimum time without overshoot."""
        refused = self._refuse_in_fault()
        if refused:
            return refused
        intent, refusal = validate_opening_intent(opening_m, None, self.description.stroke,
                                                  self.config)
        if refusal:
            return refusal
        self.supervisor.accept_opening(intent)
        return Reply.accepted(f'moving to {intent.opening_m:.4f} m')

    def command_gripper(self, opening_m: float, max_force_n: float = 0.0) -> Reply:
        """GripperCommand goal: move to the opening; on contact hold at most max_force
        (0 = max_force_n). Progress and result: :meth:`goal_status`."""
        refused = self._refuse_in_fault()
        if refused:
            return refused
        intent, refusal = validate_opening_intent(opening_m, max_force_n,
                                                  self.description.stroke, self.config)
        if refusal:
            return refusal
        self.supervisor.accept_opening(intent, goal=True)
        return Reply.accepted(f'moving to {intent.opening_m:.4f} m, holding at most '
                              f'{intent.max_force_n:.2f} N on contact')

    def set_force(self, force_n: float | None = None, level: int | str | None = None,
                  expected_width_m: float | None = None, slip_reflex: int | None = None
                  ) -> Reply:
        """SetForce: close until contact, then regulate (level 0/None = custom force;
        slip_reflex one of SetForce's REFLEX_* constants, None = the parameter)."""
        refused = self._refuse_in_fault()
        if refused:
            return refused
        intent, refusal = validate_force_intent(force_n, level, expected_width_m,
                                                self.description.stroke, self.config,
                                                slip_reflex)
        if refusal:
            return refusal
        self.supervisor.accept_force(intent)
        width = ('unknown width' if intent.expected_width_m is None
                 else f'expected width {intent.expected_width_m:.4f} m')
        reflex = ', slip reflex on' if intent.slip_reflex else ''
        return Reply.accepted(f'grasping with {intent.force_n:.2f} N ({width}{reflex})')

    def identify(self, plan: ExcitationPlan | None = None, margin_m: float = 2e-3, *,
                 end_stops: bool = True) -> Reply:
        """Start the identification (:mod:`gripper_control.identification`): the plan's
        excitation, then with ``end_stops`` the potentiometer's check against both end stops
        (:mod:`gripper_control.end_stops`). Refused in FAULT, before the first sample, while a
        move or a grasp runs, with a force on the fingers, or without the stroke the plan
        needs (with ``margin_m`` to spare) on either side of the opening. Its record is
        :attr:`identification` once the mode has left IDENTIFYING; :meth:`use_model` puts a
        fitted model to work."""
        refused = self._refuse_in_fault()
        if refused:
            return refused
        plan = plan or ExcitationPlan()
        sup, last = self.supervisor, self._last_measurement
        if last is None:
            return Reply.refused(Refusal.NO_SENSOR_DATA, 'no sensor sample yet')
        if sup.mode not in (Mode.IDLE, Mode.POSITIONING) or (
                sup.mode == Mode.POSITIONING and not sup.positioner.at_target):
            return Reply.refused(Refusal.BUSY, f'the controller is {sup.mode.name} '
                                 f'({sup.detail}); stop it first')
        force_n = self.reported_force_n()
        limit_n = 0.5 * self.config.approach_contact_threshold_n
        if not math.isfinite(force_n) or force_n > limit_n:
            return Reply.refused(Refusal.IN_CONTACT, f'{force_n:.2f} N on the fingers (above '
                                 f'{limit_n:.2f} N): identification needs them free; open '
                                 'them away from the object first')
        closing_m, opening_m = plan.travel_m(self.model)
        stroke = self.description.stroke
        low, high = last.opening_m - closing_m - margin_m, last.opening_m + opening_m + margin_m
        if low < stroke.min_opening_m or high > stroke.max_opening_m:
            return Reply.refused(Refusal.TOO_LITTLE_STROKE, (
                f'the excitation moves the fingers {closing_m * 1e3:.1f} mm closed and '
                f'{opening_m * 1e3:.1f} mm open of {last.opening_m:.4f} m (plus '
                f'{margin_m * 1e3:.0f} mm): outside the stroke {stroke.min_opening_m:.4f}-'
                f'{stroke.max_opening_m:.4f} m; move to mid-stroke first'))
        search = None
        if end_stops:
            def search(start_m: float) -> EndStopSearch:
                return EndStopSearch(stroke, self.description.potentiometer, start_m)
        self.identification = IdentificationRun(plan, last.stamp_s, search)
        sup.accept_identification(self.identification)
        then = ', then both end stops' if end_stops else ''
        return Reply.accepted(f'identifying: {len(plan.segments())} voltage pieces, '
                              f'{plan.duration_s:.1f} s, up to {opening_m * 1e3:.1f} mm open'
                              f'{then}')

    def identify_blocked(self, plan: BlockedGainPlan | None = None,
                         margin_n: float = 5.0) -> Reply:
        """Start the blocked force per volt's ramp (:mod:`gripper_control.blocked_gain`) on
        the object held now: a rigid one, since the ramp raises the force by
        ``plan.rise_span_n`` (20 N) and leaves it held. Refused in FAULT, before the first
        sample, while a move, an approach or the force loop runs (wait for HOLDING), without a
        contact (the holding force below ``contact_force_threshold_n``) and with more held
        than the plan's limit (``max_force_n``) less the rise and ``margin_n`` (15 N at the
        defaults). Its record is :attr:`blocked_identification`."""
        refused = self._refuse_in_fault()
        if refused:
            return refused
        plan = plan or BlockedGainPlan.from_hold(max_force_n=self.config.max_force_n)
        sup = self.supervisor
        if self._last_measurement is None:
            return Reply.refused(Refusal.NO_SENSOR_DATA, 'no sensor sample yet')
        if sup.mode not in (Mode.IDLE, Mode.STOPPED_ON_CONTACT, Mode.HOLDING):
            return Reply.refused(Refusal.BUSY, f'the controller is {sup.mode.name} '
                                 f'({sup.detail}); wait for HOLDING or stop it first')
        force_n = self.reported_force_n()
        threshold_n = self.config.contact_force_threshold_n
        if not (math.isfinite(force_n) and force_n >= threshold_n):
            return Reply.refused(Refusal.NOT_IN_CONTACT, (
                f'{force_n:.2f} N on the fingers (below {threshold_n:.2f} N): the blocked gain '
                'is measured on a held rigid object; grasp one first (set_force 5)'))
        max_held_n = plan.max_force_n - plan.rise_span_n - margin_n
        if force_n > max_held_n:
            return Reply.refused(Refusal.FORCE_OUT_OF_RANGE, (
                f'{force_n:.2f} N held (above {max_held_n:.2f} N): the ramp raises it by '
                f'{plan.rise_span_n:g} N, within {margin_n:g} N of the {plan.max_force_n:g} N '
                'limit (max_force_n); grasp more lightly first'))
        self.blocked_identification = BlockedGainRun(plan)
        sup.accept_blocked_identification(self.blocked_identification)
        return Reply.accepted(f'identifying the blocked force per volt on {force_n:.1f} N '
                              f'held: a closing ramp of {plan.ramp_rate_v_per_s:g} V/s until '
                              f'the force has risen {plan.rise_span_n:g} N (it stays held)')

    def use_model(self, model: PlantModel) -> Reply:
        """Control with ``model`` (identified c1, c2, G_b) from now on; only while IDLE, since
        the laws are rebuilt (their state is that of the model they were built on), and only
        within :data:`PLAUSIBLE_FACTOR` of the description (:meth:`PlantModel.departure`)."""
        if self.supervisor.mode != Mode.IDLE:
            return Reply.refused(Refusal.BUSY, f'the controller is {self.supervisor.mode.name};'
                                 ' a model is changed only while IDLE')
        departure = model.departure(PlantModel.from_description(self.description))
        if departure:
            return Reply.refused(Refusal.IMPLAUSIBLE_MODEL, f'not used: {departure}')
        self.model = model
        self.supervisor = self.supervisor.idle_with(model)
        self.observer = MotionObserver(model, self._observer_bandwidth)
        self.plant_check = PlantCheck(model)
        return Reply.accepted(f'controlling with c1 {model.c1_m_per_v_s2:.4e} m/(V s^2), '
                              f'c2 {model.c2_per_s:.3f} 1/s, blocked force per volt '
                              f'{model.blocked_force_n_per_v:.3f} N/V')

    def observe_slip(self, stamp_s: float, report) -> None:
        """The estimator's slip report for the sample stamped ``stamp_s``
        (:meth:`gripper_control.slip_reflex.SlipReflex.observe`)."""
        self.supervisor.reflex.observe(stamp_s, report)

    def stop(self) -> Reply:
        """Stop moving and hold with zero voltage (the self-locking screw keeps the force)."""
        refused = self._refuse_in_fault()
        if refused:
            return refused
        self.supervisor.stop()
        return Reply.accepted('stopped: holding with 0 V')

    def goal_status(self) -> GoalStatus | None:
        return self.supervisor.goal_status()

    @property
    def state(self) -> ControllerState:
        return self._state

    @property
    def intent(self) -> OpeningIntent | ForceIntent | None:
        return self.supervisor.intent

    # The loop ---------------------------------------------------------------------------------

    def step(self, measurement: Measurement | None, dt_s: float) -> StepResult:
        """One control cycle; ``measurement`` is the latest sample (the same one again, or
        None, when nothing new arrived), ``dt_s`` the time since the last cycle (it times the
        data's staleness). The laws, filters and the observer run on the samples' stamps: a
        burst of samples read late is not a burst of time. Returns the voltage and state."""
        dt_s = max(float(dt_s), 0.0)
        self._step_dt = 0.0     # the laws' time: sample time, set below for a fresh sample
        self.time_s += dt_s
        sup = self.supervisor
        fresh = measurement is not None and self._is_new(measurement)
        if fresh:
            self._last_fresh_s = self.time_s
        age_s = self.time_s - self._last_fresh_s
        reason = self._fault_reason(measurement, age_s)
        if reason is not None:
            sup.fault(reason)
            self._healthy_since_s = None
            self._filtered_forces = None
            self.observer.state = None
            return self._output(0.0, immediate=True)
        if sup.mode == Mode.FAULT:
            if self._healthy_since_s is None:
                self._healthy_since_s = self.time_s
            if self.time_s - self._healthy_since_s < self.config.fault_recovery_s:
                return self._output(0.0, immediate=True)
            sup.stop(f'recovered from fault after {self.config.fault_recovery_s:g} s of '
                     'healthy data: idle')
        m = measurement
        if m is None:
            # No sample ever: IDLE at 0 V, not FAULT (the node refuses intents until the first
            # sample, Refusal.NO_SENSOR_DATA). A driver still activating is no fault; a FAULT
            # here latched every start-up and restart for the stale limit plus the recovery.
            if self.time_s > self.config.stale_timeout_s and sup.mode == Mode.IDLE:
                sup.detail = NO_SAMPLE_YET
            return self._output(0.0, immediate=True)
        if fresh:
            applied = m.armature_voltage_v if m.armature_voltage_v is not None else self.voltage_v
            if self.observer.state is None:
                self.observer.reset(m.opening_m, m.opening_rate_m_per_s)
            elif self._last_measurement is not None:
                sample_dt = m.stamp_s - self._last_measurement.stamp_s
                if 0.0 < sample_dt <= self.config.stale_timeout_s:
                    self.observer.update(m.opening_m, applied, sample_dt)
                    self._step_dt = sample_dt
                else:   # stamps out of order or jumped (clock change): restart the observer
                    self.observer.reset(m.opening_m, m.opening_rate_m_per_s)
            self._filter_forces(m, self._step_dt)
            self._last_measurement = m
            if sup.mode == Mode.IDENTIFYING and sup.blocked is None:
                self.identification.record(m.stamp_s, m.opening_m, applied,
                                           m.potentiometer_counts)
            self.plant_check.update(m.stamp_s, applied, m.opening_rate_m_per_s,
                                    sup.mode == Mode.POSITIONING)
        if self.observer.state is None:   # after a fault: restart from the latest sample
            self.observer.reset(m.opening_m, m.opening_rate_m_per_s)
        if self._filtered_forces is None:
            self._filter_forces(m, 0.0)
        if self.observer.state is None or self._filtered_forces is None:
            return self._output(0.0, immediate=True)     # no sample yet
        x, v, _ = self.observer.state
        estimate = Estimate(time_s=self.time_s, opening_m=float(x), velocity_m_per_s=float(v),
                            force_n=holding_force_n(self._filtered_forces),
                            contact_force_n=float(self._fast_forces.max()),
                            voltage_v=self.voltage_v, applied_voltage_v=m.armature_voltage_v,
                            sample_time_s=m.stamp_s)
        desired = sup.update(estimate, self._step_dt)
        if fresh:
            self._track_force_zero(m, estimate)
        immediate = sup.mode in (Mode.IDLE, Mode.STOPPED_ON_CONTACT, Mode.FAULT)
        return self._output(desired, immediate=immediate, estimate=estimate)

    # Helpers ----------------------------------------------------------------------------------

    def _is_new(self, m: Measurement) -> bool:
        key = (m.sequence, m.stamp_s)
        if key == self._last_key:
            return False
        self._last_key = key
        return True

    def _fault_reason(self, m: Measurement | None, age_s: float) -> str | None:
        """The FAULT detail for this sample, ``"<Fault code>: <text>"``, or None if healthy."""
        limit = self.config.stale_timeout_s
        if m is None:
            return None     # waiting for the first sample (step: IDLE at 0 V)
        if age_s > limit:
            return coded(Fault.STALE_DATA,
                         f'no new sample for {age_s:.3f} s (limit {limit:g} s)')
        if m.fault:
            return coded(Fault.SENSOR_FAULT, m.fault_reason or 'reported by the driver')
        values = (m.opening_m, *m.finger_forces_n, m.opening_rate_m_per_s,
                  0.0 if m.armature_voltage_v is None else m.armature_voltage_v)
        if not all(math.isfinite(value) for value in values):
            return coded(Fault.INVALID_MEASUREMENT,
                         f'opening {m.opening_m}, forces {m.finger_forces_n}, rate '
                         f'{m.opening_rate_m_per_s}, voltage {m.armature_voltage_v}')
        return None

    def _track_force_zero(self, m: Measurement, estimate: Estimate) -> None:
        """The fingers' force zeros (as the estimator's gauge zeros, gripper_estimation.tare).

        Idle, and evidence that the fingers are free (the opening in the open quarter of the
        stroke, or the motion before it with flat forces): the start-up zero while it is not
        done (zero offsets of tens of microstrain read as tens of newtons; a gripper that
        starts in contact has no such evidence and keeps the nominal zero), then fast
        tracking. Otherwise, with neither finger above half the approach's contact
        threshold, the slow drift tracking."""
        raw = np.asarray(m.finger_forces_n, dtype=float)
        self.freedom.observe(m.opening_m, raw)
        ungrasped = self.supervisor.mode in (Mode.IDLE, Mode.POSITIONING, Mode.APPROACHING)
        # Only at rest: a move may run onto an object (set_opening onto it), and the force
        # that rises with the opening must not be zeroed away before the motion evidence
        # (judged per chunk of samples) sees it.
        free_by = self.freedom.free_by if self.supervisor.mode == Mode.IDLE else None
        if free_by is not None and not self.force_zero.startup_done:
            self.force_zero.startup(m.stamp_s, raw, free_by)
            return
        if not self.force_zero.startup_done:
            self.force_zero.startup_pause()
        free = ungrasped and (free_by is not None or estimate.contact_force_n
                              < 0.5 * self.config.approach_contact_threshold_n)
        self.force_zero.track(m.stamp_s, raw, any_contact=not free, fast=free_by is not None)

    def _filter_forces(self, m: Measurement, dt_s: float) -> None:
        """First-order low-passes of the fingers' forces, less their zeros:
        ``force_filter_time_constant_s`` for regulation, ``contact_filter_time_constant_s``
        for contact detection."""
        forces = np.asarray(m.finger_forces_n, dtype=float) - self.force_zero.offsets
        if self._filtered_forces is None:
            self._filtered_forces = forces
            self._fast_forces = forces
            self._reported_forces = forces
            self._reported_samples = 1
            return
        if dt_s > 0.0:
            # The running mean until the average's time constant is covered: its first
            # sample's noise would otherwise linger for a time constant.
            self._reported_samples += 1
            self._reported_forces = low_pass(self._reported_forces, forces, dt_s,
                                             self.report_time_constant_s,
                                             min_weight=1.0 / self._reported_samples)
        self._filtered_forces = low_pass(self._filtered_forces, forces, dt_s,
                                         self.force_time_constant_s)
        self._fast_forces = low_pass(self._fast_forces, forces, dt_s,
                                     self.contact_time_constant_s)

    def _output(self, desired_v: float, *, immediate: bool,
                estimate: Estimate | None = None) -> StepResult:
        if immediate:
            self.ramp.reset(desired_v)
            voltage = desired_v
        else:
            voltage = self.ramp.step(desired_v, self._last_dt())
        limit = self.model.max_voltage_v
        self.voltage_v = min(max(voltage, -limit), limit)
        self._state = self._snapshot(estimate)
        return StepResult(self.voltage_v, self._state)

    def reported_force_n(self) -> float:
        """The holding force the state reports: the fingers' forces averaged over
        ``force.hold_average_s``, less their zeros; both below half the approach's contact
        threshold (no finger touches, as the zero tracker judges it): their mean, ~0 N."""
        if self._reported_forces is None:
            return float('nan')
        return holding_force_n(self._reported_forces,
                               free_below_n=0.5 * self.config.approach_contact_threshold_n)

    def _last_dt(self) -> float:
        return self._step_dt

    def _snapshot(self, e: Estimate | None) -> ControllerState:
        sup = self.supervisor
        nan = float('nan')
        at_target = False
        if sup.mode == Mode.POSITIONING:
            at_target = sup.positioner.at_target
        elif sup.mode == Mode.HOLDING:
            at_target = True
        return ControllerState(
            mode=sup.mode,
            opening_m=e.opening_m if e else nan,
            opening_rate_m_per_s=e.velocity_m_per_s if e else nan,
            target_opening_m=nan if sup.target_opening_m is None else sup.target_opening_m,
            holding_force_n=self.reported_force_n() if e else nan,
            target_force_n=nan if sup.target_force_n is None else sup.target_force_n,
            voltage_v=self.voltage_v, at_target=at_target, stalled=sup.stalled,
            detail=sup.detail, slip_reflex_armed=sup.reflex.armed,
            slip_reflex_steps=sup.reflex.steps, slipping=sup.reflex.slipping)
