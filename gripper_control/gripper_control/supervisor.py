"""The hybrid supervisor: which law drives the motor, and why (SPEC §4-5, report §4.3).

ROS-free. Modes (gripper_msgs/GripperState numbers, :class:`gripper_control.modes.Mode`):

- POSITIONING: time-optimal move (:mod:`gripper_control.time_optimal`). On a closing move, a
  holding force above ``contact_force_threshold_n`` is an unexpected obstacle: 0 V,
  STOPPED_ON_CONTACT (the report's hybrid controller "stops if the preset force is reached
  during positioning"). A closing GripperCommand goal (it always has a max_force) travels
  time-optimally only to ``approach_gap_m`` short of its opening, then closes at contact speed
  (APPROACHING) and holds a contact at that force (FORCE_CONTROL, result stalled): the goal's
  opening is taken as the planner's expected width, since a stiff object met at travelling
  speed is an impact of order v sqrt(k M) (SPEC §5, 200 N at 1e6 N/m), far above any
  max_force. A move without position progress over a window is stalled; a move slower than
  factor * T* + margin has timed out.
- APPROACHING: travel time-optimally to just short of the expected width, then close slowly
  (:class:`gripper_control.force_control.ApproachController`) until the force shows contact.
- FORCE_CONTROL -> HOLDING: the force loop, then 0 V in the dead band (self-locking screw).
  A held grasp with its slip reflex armed goes back to FORCE_CONTROL at a higher target
  while slip is reported (:mod:`gripper_control.slip_reflex`).
- IDENTIFYING: the identification (:mod:`gripper_control.identification`): the plan's
  voltage steps and sweep with the fingers free, then the end-stop search; a force on the
  fingers ends it (IDLE), as does its end. Or, from a hold on an object, the blocked force
  per volt (:mod:`gripper_control.blocked_gain`): a slow closing ramp that raises the held
  force, ending IDLE with the raised force held at 0 V.
- FAULT: set by the controller on a faulted or stale measurement; 0 V; intents refused. The
  first fault stays the detail (the root cause) until FAULT is left; later ones are kept
  beside it (``latest_fault``).

Every mode change, with what makes it, is in :data:`TRANSITION_TABLE`; ``Supervisor._enter`` is
the only place the mode changes, and it refuses a change the table does not list.
"""
from __future__ import annotations

import collections
from dataclasses import dataclass, replace

from gripper_control.blocked_gain import BlockedGainRun
from gripper_control.force_control import ApproachController, ForceRegulator
from gripper_control.identification import IdentificationRun
from gripper_control.modes import ControllerConfig, ForceIntent, Mode, OpeningIntent
from gripper_control.slip_reflex import SlipReflex, Step
from gripper_control.time_optimal import PlantModel, TimeOptimalPositioner, minimum_time_s


@dataclass(frozen=True)
class Estimate:
    """What the supervisor sees each cycle (SI; forces are the largest finger's F_z, eq. 4.45).

    ``force_n`` is low-pass filtered for regulation, ``contact_force_n`` (largest finger,
    lightly filtered) is for fast contact detection. ``voltage_v`` is the last commanded
    voltage, ``applied_voltage_v`` the one the driver reports applying with this sample (None:
    not reported): a stall is a motor that gets a voltage and does not move, not a command
    that has not reached it yet (a publisher not yet matched, a late link).
    """

    time_s: float
    sample_time_s: float     # stamp of the sample it is from (the stall check's clock)
    opening_m: float
    velocity_m_per_s: float
    force_n: float
    contact_force_n: float
    voltage_v: float
    applied_voltage_v: float | None = None

    @property
    def driving(self) -> bool:
        """The motor gets more than the stall test's 2 V (Coulomb friction needs 0.55 V)."""
        applied = self.voltage_v if self.applied_voltage_v is None else self.applied_voltage_v
        return abs(applied) > 2.0


@dataclass(frozen=True)
class GoalStatus:
    """control_msgs/GripperCommand-style outcome of the active goal; made by the named
    constructors, one per outcome."""

    active: bool
    done: bool
    reached_goal: bool
    stalled: bool
    detail: str

    @classmethod
    def in_progress(cls, detail: str) -> GoalStatus:
        return cls(active=True, done=False, reached_goal=False, stalled=False, detail=detail)

    @classmethod
    def reached(cls, detail: str) -> GoalStatus:
        """Done at the goal's opening."""
        return cls(active=False, done=True, reached_goal=True, stalled=False, detail=detail)

    @classmethod
    def stalled_at(cls, detail: str) -> GoalStatus:
        """Done short of the goal's opening: held on contact, stopped by an obstacle."""
        return cls(active=False, done=True, reached_goal=False, stalled=True, detail=detail)

    @classmethod
    def aborted(cls, detail: str) -> GoalStatus:
        """Done without reaching the opening or stalling: stopped, timed out, a fault."""
        return cls(active=False, done=True, reached_goal=False, stalled=False, detail=detail)


_RESTING = frozenset({Mode.IDLE, Mode.STOPPED_ON_CONTACT})
_MOVING = frozenset({Mode.POSITIONING, Mode.APPROACHING, Mode.IDENTIFYING})
_PRESSING = frozenset({Mode.FORCE_CONTROL, Mode.HOLDING})
_NOT_FAULT = _RESTING | _MOVING | _PRESSING

# Every mode change of the supervisor: (from modes, to mode, what makes it). Supervisor._enter
# is the only place the mode is assigned, and it refuses a change this table does not list.
TRANSITION_TABLE: tuple[tuple[frozenset[Mode], Mode, str], ...] = (
    (_NOT_FAULT, Mode.POSITIONING, 'set_opening or a GripperCommand goal (accept_opening); '
                                   "a goal's slow close reaching its opening (_goal_reached)"),
    (_RESTING | _MOVING, Mode.APPROACHING, 'set_force without contact (accept_force)'),
    (frozenset({Mode.POSITIONING}), Mode.APPROACHING, "a closing goal's last approach_gap_m "
                                                      '(_goal_approach)'),
    (_PRESSING, Mode.APPROACHING, 'a re-grasp opens (_regrasp), or a contact that was none '
                                  'closes again (_approach_again, free_travel_m)'),
    (_NOT_FAULT, Mode.FORCE_CONTROL, 'set_force while the fingers press (accept_force)'),
    (frozenset({Mode.POSITIONING}), Mode.FORCE_CONTROL, "contact on a goal's way: hold at its "
                                                        'max_force (_positioning)'),
    (frozenset({Mode.APPROACHING}), Mode.FORCE_CONTROL, 'contact (_approaching)'),
    (_PRESSING, Mode.FORCE_CONTROL, 'the force is outside the hold band (_force), or the slip '
                                    'reflex raised the target (_reflex_raise)'),
    (_PRESSING, Mode.HOLDING, 'the force is inside the hold band (_force)'),
    (frozenset({Mode.POSITIONING}), Mode.STOPPED_ON_CONTACT, 'an unexpected contact, or a '
                                                             'stall (_stop_on_contact)'),
    (frozenset({Mode.IDLE, Mode.POSITIONING}), Mode.IDENTIFYING,
     'identify with the fingers free and at rest (accept_identification)'),
    (_RESTING | frozenset({Mode.HOLDING}), Mode.IDENTIFYING,
     'identify_blocked on a held object (accept_blocked_identification)'),
    (_NOT_FAULT, Mode.IDLE, 'stop, a timeout, no contact found, a re-grasp still loaded, the '
                            "identification's end (stop)"),
    (frozenset({Mode.FAULT}), Mode.IDLE, 'fresh, healthy data for fault_recovery_s (stop)'),
    (frozenset(Mode), Mode.FAULT, 'a faulted, invalid or stale measurement (fault)'),
)
TRANSITIONS: frozenset[tuple[Mode, Mode]] = frozenset(
    (source, target) for sources, target, _ in TRANSITION_TABLE for source in sources)


class TransitionError(RuntimeError):
    """A mode change that :data:`TRANSITION_TABLE` does not allow (a bug, not bad input)."""


class StallDetector:
    """No position progress over a window while driving -> stalled (not a noisy velocity).

    Progress is the decrease of |target - opening| between the oldest sample kept in the
    window and now, on the samples' stamps: steps on a sample seen before (the watchdog's,
    while the stream pauses) add no time. The window refills after every new target, and
    after a gap of more than ``max_gap_s`` between samples: the controller heard none, the
    driver heard no command it could time, and its command timeout (0.2 s by default) stopped
    the motor. Without that, a stream paused for 0.5 s on a loaded machine read as a stall (a
    fresh-clone run with one core busy: "stalled at 0.0356 m", then the stale-data FAULT of
    the same pause).
    """

    def __init__(self, window_s: float, progress_m: float, max_gap_s: float = 0.1) -> None:
        self.window_s = window_s
        self.progress_m = progress_m
        self.max_gap_s = max_gap_s
        self.reset()

    def reset(self) -> None:
        self._history: collections.deque[tuple[float, float]] = collections.deque()

    def update(self, time_s: float, distance_m: float, driving: bool) -> bool:
        if not driving:
            self.reset()
            return False
        history = self._history
        if history and time_s <= history[-1][0]:
            return False    # a sample seen before: nothing new about progress
        if history and time_s - history[-1][0] > self.max_gap_s:
            history.clear()
        history.append((time_s, distance_m))
        while len(history) > 1 and time_s - history[1][0] >= self.window_s:
            history.popleft()
        oldest_time, oldest_distance = history[0]
        return (time_s - oldest_time >= self.window_s
                and oldest_distance - distance_m < self.progress_m)


class Supervisor:
    """Mode logic over the positioning and force laws; returns the desired voltage."""

    def __init__(self, model: PlantModel, stroke_min_m: float,
                 config: ControllerConfig | None = None) -> None:
        self.model = model
        self.config = config or ControllerConfig()
        self.stroke_min_m = stroke_min_m
        self.positioner = TimeOptimalPositioner(model, self.config.positioning)
        self.approach = ApproachController(model.c1_m_per_v_s2, model.c2_per_s,
                                           model.max_voltage_v)
        self.regulator = ForceRegulator(model.blocked_force_n_per_v, model.max_voltage_v,
                                        self.config.force)
        self.stall = StallDetector(self.config.stall_window_s, self.config.stall_progress_m)
        self.reflex = SlipReflex(self.config.slip_reflex)
        # FORCE_CONTROL towards a target the reflex raised: set there, and cleared by the
        # one other way into the force loop (_start_force), so no other place needs it.
        self._reflex_raising = False
        self._mode = Mode.IDLE      # the initial mode; every change goes through _enter
        self.detail = 'idle'
        self.latest_fault: str | None = None   # in FAULT: the newest fault (detail: the first)
        self.later_faults = 0                  # faults reported while FAULT was latched
        self.stalled = False
        self.intent: OpeningIntent | ForceIntent | None = None
        self.target_opening_m: float | None = None
        self.target_force_n: float | None = None
        self._deadline_s: float | None = None
        self._goal: GoalStatus | None = None
        self._travelling = False
        self._contact_opening_m: float | None = None   # where the force loop began
        self._approach_width_m: float | None = None    # the face the approach slows for
        self._regrasp_clearing = False
        self._regrasp_since_s = 0.0
        self._regrasp_from_m = 0.0
        self._goal_approach_from_m: float | None = None   # a closing goal slows from here
        self._last: Estimate | None = None
        self._dt_s = 0.0
        self.identification: IdentificationRun | None = None
        self.blocked: BlockedGainRun | None = None

    @property
    def mode(self) -> Mode:
        return self._mode

    def idle_with(self, model: PlantModel) -> Supervisor:
        """A supervisor on ``model`` in this one's place (IDLE only: the laws' state is that of
        the model they were built on): the same detail, runs and last estimate (the clock of
        the next intent's deadline)."""
        if self._mode != Mode.IDLE:
            raise TransitionError(f'a model is changed only while IDLE, not {self._mode.name}')
        other = Supervisor(model, self.stroke_min_m, self.config)
        other.detail, other._last = self.detail, self._last
        other.regulator.learnt_lead_s = self.regulator.learnt_lead_s   # the loop's delay
        other.identification, other.blocked = self.identification, self.blocked
        return other

    def _enter(self, mode: Mode, detail: str) -> None:
        """Change to ``mode`` (or stay in it), saying why in ``detail``: the one place the mode
        changes, checked against :data:`TRANSITION_TABLE`."""
        if (self._mode, mode) not in TRANSITIONS:
            raise TransitionError(f'{self._mode.name} -> {mode.name} is not in the transition '
                                  f'table ({detail})')
        self._mode = mode
        self.detail = detail
        if mode != Mode.FAULT:
            self.latest_fault, self.later_faults = None, 0

    # Intents (already validated) -------------------------------------------------------------

    def accept_opening(self, intent: OpeningIntent, goal: bool = False) -> None:
        now = self._now()
        self._abort_runs(f'a move to {intent.opening_m:.4f} m')
        self.intent = intent
        self.reflex.arm(False)
        self.target_opening_m = intent.opening_m
        self.target_force_n = None
        self.positioner.set_target(intent.opening_m)
        self.regulator.reset()
        self.stall.reset()
        self.stalled = False
        distance = abs(intent.opening_m - self._last.opening_m) if self._last else 0.0
        cfg = self.config
        self._deadline_s = now + cfg.move_timeout_factor * minimum_time_s(
            distance, self.model) + cfg.move_timeout_margin_s
        self._enter(Mode.POSITIONING, f'moving to {intent.opening_m:.4f} m')
        self._goal = GoalStatus.in_progress(self.detail) if goal else None
        self._goal_approach_from_m = None
        if goal and intent.max_force_n is not None and self._last is not None and \
                intent.opening_m < self._last.opening_m:
            slow_from = intent.opening_m + cfg.approach_gap_m
            if self._last.opening_m <= slow_from + cfg.positioning.restart_error_m:
                self._goal_approach(self._last)
                return
            self._goal_approach_from_m = slow_from
            self.target_opening_m = slow_from
            self.positioner.set_target(slow_from)
            self.detail = (f'moving to {slow_from:.4f} m, {cfg.approach_gap_m * 1e3:.2f} mm '
                           f'short of the goal {intent.opening_m:.4f} m')

    def accept_force(self, intent: ForceIntent) -> None:
        now = self._now()
        self._abort_runs(f'a grasp at {intent.force_n:.2f} N')
        self.intent = intent
        self.reflex.arm(intent.slip_reflex)
        self.target_force_n = intent.force_n
        self.stalled = False
        self._goal = None
        self.stall.reset()
        self._deadline_s = now + self.config.grasp_timeout_s
        if intent.expected_width_m is None and self._last is not None:
            # a search may cover the whole stroke left at its slow speed
            self._deadline_s += max(self._last.opening_m - self.stroke_min_m, 0.0) / \
                self._search_speed_m_per_s()
        self.regulator.regrasps = 0
        self._goal_approach_from_m = None
        self._approach_width_m = intent.expected_width_m
        if self.mode in (Mode.FORCE_CONTROL, Mode.HOLDING) or (
                self._last is not None
                and self._last.force_n > self._contact_threshold_n(intent.force_n)):
            # Pressing already: the force held now is judged first. Only the force loop
            # leaves the motor bearing on the closing side of the backlash.
            engaged = self.mode in (Mode.FORCE_CONTROL, Mode.HOLDING) and \
                self.regulator.engaged_closing
            self._contact_opening_m = self._last.opening_m if self._last is not None else None
            self._start_force(f'in contact: judging the held force against '
                              f'{intent.force_n:.2f} N', keep_drive=False, settle_first=True,
                              engaged_closing=engaged)
            return
        self._end_travel()
        self._regrasp_clearing = False
        if intent.expected_width_m is not None and self._last is not None:
            stop_at = intent.expected_width_m + self.config.approach_gap_m
            if self._last.opening_m > stop_at + self.config.positioning.restart_error_m:
                self._travelling = True
                self.target_opening_m = stop_at
                self.positioner.set_target(stop_at)
        if not self._travelling:
            self.approach.start(self._last.opening_m if self._last else 0.0)
        self._enter(Mode.APPROACHING, self._approach_detail())

    def accept_identification(self, run: IdentificationRun) -> None:
        """Run the identification's excitation (already judged safe by the controller)."""
        self._halt('identification')
        self.reflex.arm(False)
        self.identification, self.blocked = run, None
        self._enter(Mode.IDENTIFYING, f'identifying: {len(run.plan.segments())} voltage '
                                      f'pieces, {run.plan.duration_s:.1f} s')

    def accept_blocked_identification(self, run: BlockedGainRun) -> None:
        """Run the blocked-gain ramp on the object held now (judged by the controller)."""
        self._halt('blocked-gain identification')
        self.reflex.arm(False)
        self.identification, self.blocked = None, run
        self._enter(Mode.IDENTIFYING, run.detail)

    def stop(self, reason: str = 'stopped by request: holding with 0 V') -> None:
        """IDLE with 0 V; an open goal ends (stalled if the supervisor found a stall)."""
        self._halt(reason)
        self._enter(Mode.IDLE, reason)

    def fault(self, reason: str) -> None:
        """FAULT with 0 V (``reason`` starts with a :class:`gripper_control.modes.Fault` code).

        The first fault is the root cause and stays the detail while FAULT is latched: a
        later one (the stale data that follows a sensor fault on a loaded machine, the
        stream's age growing each cycle) is kept in ``latest_fault`` and counted in
        ``later_faults``, never in its place."""
        if self.mode == Mode.FAULT:
            self.latest_fault = reason
            self.later_faults += 1
            return
        self._halt(reason)
        self._enter(Mode.FAULT, reason)
        self.latest_fault = reason
        self.later_faults = 0

    def goal_status(self) -> GoalStatus | None:
        return self._goal

    # The loop ---------------------------------------------------------------------------------

    def update(self, estimate: Estimate, dt_s: float) -> float:
        """Desired armature voltage for this cycle (before the ramp)."""
        self._last = estimate
        self._dt_s = dt_s
        mode = self.mode
        if mode in (Mode.IDLE, Mode.STOPPED_ON_CONTACT, Mode.FAULT):
            return 0.0
        if self._deadline_s is not None and estimate.time_s > self._deadline_s \
                and mode in (Mode.POSITIONING, Mode.APPROACHING, Mode.FORCE_CONTROL):
            what = {Mode.POSITIONING: 'move', Mode.APPROACHING: 'approach',
                    Mode.FORCE_CONTROL: 'force regulation'}[mode]
            self.stop(f'{what} timed out: holding with 0 V')
            return 0.0
        if mode == Mode.POSITIONING:
            return self._positioning(estimate)
        if mode == Mode.IDENTIFYING:
            return self._identifying(estimate)
        if mode == Mode.APPROACHING:
            return self._approaching(estimate, dt_s)
        return self._force(estimate, dt_s)

    def _identifying(self, e: Estimate) -> float:
        if self.blocked is not None:
            return self._blocked(e)
        run = self.identification
        if e.contact_force_n > self.config.contact_force_threshold_n:
            why = (f'identification stopped: {e.contact_force_n:.1f} N on the fingers at '
                   f'{e.opening_m:.4f} m (they must be free)')
            run.abort(why)
            self.stop(why)
            return 0.0
        voltage = run.voltage(e.sample_time_s)
        if voltage is None:
            run.done = True
            self.stop(f'identification: done, {run.samples} samples recorded')
            return 0.0
        self.detail = run.detail
        return voltage

    def _blocked(self, e: Estimate) -> float:
        """The ramp on the held object; the force stays held at its end (self-locking)."""
        run = self.blocked
        voltage = run.voltage(e.sample_time_s, e.force_n, e.opening_m)
        if voltage is None:
            self.stop(f'{run.detail}; holding {e.force_n:.1f} N with 0 V (open or set_force '
                      'to release)')
            return 0.0
        self.detail = run.detail
        return voltage

    def _positioning(self, e: Estimate) -> float:
        target = self.target_opening_m
        # Closing, up to the target itself: a target on an object's face (or inside it) within
        # the positioning tolerance must stop on the contact too, not press on unchecked
        # (one potentiometer count, 0.069 mm, is 69 N on a 1e6 N/m object).
        closing = target < e.opening_m
        if closing and e.contact_force_n > self.config.contact_force_threshold_n:
            intent = self.intent
            if isinstance(intent, OpeningIntent) and intent.max_force_n is not None:
                self.stalled = True
                self.target_force_n = intent.max_force_n
                self._deadline_s = e.time_s + self.config.grasp_timeout_s
                self._start_force(f'contact at {e.opening_m:.4f} m before the goal '
                                  f'{target:.4f} m: holding at most {intent.max_force_n:.2f} N',
                                  keep_drive=False, settle_first=True)
                return 0.0
            self._stop_on_contact(e, f'unexpected contact at {e.opening_m:.4f} m '
                                     f'({e.contact_force_n:.1f} N > '
                                     f'{self.config.contact_force_threshold_n:.1f} N) on the '
                                     f'way to {target:.4f} m: stopped with 0 V')
            return 0.0
        out = self.positioner.command(e.opening_m, e.velocity_m_per_s, self._dt_s)
        if out.at_target:
            return self._arrived(e, target)
        if out.overshot:
            # Past the target: the fingers move, whatever the stall window says; and the
            # positioner has slowed down for a slow loop, so the move gets the margin again
            # at its new pace (time_optimal docstring, loop delay).
            self.stall.reset()
            if self._deadline_s is not None:
                self._deadline_s = max(self._deadline_s, e.time_s + (
                    self.config.move_timeout_margin_s / self.positioner.gain_scale))
        if self.stall.update(e.sample_time_s, abs(target - e.opening_m), e.driving):
            if abs(target - e.opening_m) <= self.config.positioning.restart_error_m:
                # Friction holds the fingers this close to the target (where the positioner
                # would not restart a move either): arrived, not an obstacle.
                self.positioner.at_target = True
                return self._arrived(e, target)
            self.stalled = True
            self._stop_on_contact(e, f'stalled at {e.opening_m:.4f} m: less than '
                                     f'{self.config.stall_progress_m * 1e3:.2f} mm progress '
                                     f'in {self.config.stall_window_s:.2f} s towards '
                                     f'{target:.4f} m (obstacle or end stop)')
            return 0.0
        return out.voltage_v

    def _arrived(self, e: Estimate, target: float) -> float:
        if self._goal_approach_from_m is not None:
            self._goal_approach(e)
            return 0.0
        self.detail = f'at {e.opening_m:.4f} m (target {target:.4f} m)'
        if self._goal is not None and not self._goal.done:
            self._goal = GoalStatus.reached(self.detail)
        self.stall.reset()
        self._deadline_s = None
        return 0.0

    def _approaching(self, e: Estimate, dt_s: float) -> float:
        target_n = self.target_force_n    # a set_force, or a goal's max_force on a re-grasp
        threshold = self._contact_threshold_n(target_n)
        if self._regrasp_clearing:
            # Re-grasp: open gently (never the time-optimal law: its braking half closes, and
            # under latency it drove a 0.3 mm move into the object at 300 N) until the
            # fingers are free, then meet the object again at contact speed from there.
            cfg = self.config
            opened_m = e.opening_m - self._regrasp_from_m
            if e.contact_force_n > 0.5 * threshold:
                if opened_m > cfg.regrasp_max_gap_m or \
                        e.time_s - self._regrasp_since_s > cfg.regrasp_timeout_s:
                    self.stalled = True
                    self.stop(f're-grasp: still {e.contact_force_n:.1f} N after opening '
                              f'{opened_m * 1e3:.2f} mm in {e.time_s - self._regrasp_since_s:.1f}'
                              ' s: holding with 0 V')
                    return 0.0
                return cfg.regrasp_voltage_v
            self._regrasp_clearing = False
            self._approach_width_m = e.opening_m - cfg.approach_margin_m
            self.stall.reset()
            self.approach.start(e.opening_m)
            self.detail = f're-grasp: free at {e.opening_m:.4f} m; closing at contact speed'
        if e.contact_force_n > threshold:
            self._contact_opening_m = e.opening_m
            self._start_force(f'contact at {e.opening_m:.4f} m: regulating towards '
                              f'{target_n:.2f} N', keep_drive=not self._travelling,
                              hold_off_s=self.config.contact_hold_off_s)
            self._travelling = False
            return self.regulator.step(e.force_n, dt_s).voltage_v
        if self._travelling:
            out = self.positioner.command(e.opening_m, e.velocity_m_per_s, self._dt_s)
            if not out.at_target:
                return out.voltage_v
            self._end_travel()
            self.approach.start(e.opening_m)
            self.detail = self._approach_detail()
        cfg = self.config
        intent = self.intent
        if isinstance(intent, OpeningIntent) and \
                e.opening_m <= intent.opening_m + cfg.positioning.tolerance_m:
            return self._goal_reached(e, intent.opening_m)
        width = self._approach_width_m
        face = None if width is None else width + cfg.approach_margin_m
        speed = self.approach.speed_m_per_s(
            e.opening_m, face, cfg.contact_speed_for_m_per_s(target_n),
            self._search_speed_m_per_s(), cfg.approach_gain_per_s)
        if isinstance(intent, OpeningIntent):
            # The object's face may be anywhere in the gap above the goal (a squeeze goal
            # lies inside the object): never faster than the search speed there.
            speed = min(speed, cfg.search_speed_m_per_s)
        if self.stall.update(e.sample_time_s, e.opening_m - self.stroke_min_m, e.driving):
            self.stalled = True
            self.stop(f'no contact found: stalled at {e.opening_m:.4f} m while closing with '
                      f'{e.contact_force_n:.1f} N')
            return 0.0
        return self.approach.step(e.opening_m, speed, dt_s)

    def _force(self, e: Estimate, dt_s: float) -> float:
        # A grasp is held in HOLDING, and in the FORCE_CONTROL the reflex itself started.
        held = self.mode == Mode.HOLDING or self._reflex_raising
        step = self.reflex.step(held, e.sample_time_s, self.target_force_n,
                                self.config.max_force_n)
        if step is not None:
            self._reflex_raise(e, step)
        contact_m = self._contact_opening_m
        if self.mode == Mode.FORCE_CONTROL and isinstance(self.intent, ForceIntent) and \
                contact_m is not None and contact_m - e.opening_m > self.config.free_travel_m \
                and e.force_n < 0.5 * self.target_force_n:
            return self._approach_again(e, contact_m)
        out = self.regulator.step(e.force_n, dt_s)
        if out.regrasp:
            return self._regrasp(e, out.detail)
        if out.in_band:
            if self.mode != Mode.HOLDING:
                self._deadline_s = None
            self._enter(Mode.HOLDING, out.detail)
            if self._goal is not None and not self._goal.done:
                self._goal = GoalStatus.stalled_at(out.detail)
        else:
            if self.mode == Mode.HOLDING:
                self._deadline_s = e.time_s + self.config.grasp_timeout_s
            self._enter(Mode.FORCE_CONTROL, out.detail)
        if self.reflex.last_step is not None:   # the state says the reflex raised it
            self.detail = f'{self.reflex.last_step.detail}; {self.detail}'
        return out.voltage_v

    # Helpers ----------------------------------------------------------------------------------

    def _halt(self, reason: str) -> None:
        """End what runs - intent, targets, deadline - before IDLE or FAULT; an open goal ends
        with ``reason``."""
        self._abort_runs(reason)
        self.intent = None
        self.positioner.clear()
        self.regulator.reset()
        self._goal_approach_from_m = None
        self.target_opening_m = None
        self.target_force_n = None
        self._deadline_s = None
        if self._goal is not None and not self._goal.done:
            self._goal = GoalStatus.stalled_at(reason) if self.stalled else \
                GoalStatus.aborted(reason)

    def _abort_runs(self, reason: str) -> None:
        for run in (self.identification, self.blocked):
            if run is not None:
                run.abort(reason)

    def _start_force(self, detail: str, keep_drive: bool, hold_off_s: float = 0.0,
                     settle_first: bool = False, engaged_closing: bool = True) -> None:
        """Switch to the force loop; with ``keep_drive`` it resumes from the approach's drive
        (which already overcomes friction), capped at the target; with ``settle_first`` (the
        fingers already press) the held force is judged before anything moves."""
        self._reflex_raising = False
        last = self._last
        drive = 0.0
        if keep_drive and last is not None and last.voltage_v < 0.0:
            drive = min(-last.voltage_v * self.model.blocked_force_n_per_v, self.target_force_n)
        elif last is not None:
            drive = last.force_n
        self.positioner.clear()
        self.target_opening_m = None
        self.regulator.start(self.target_force_n, drive, hold_off_s, settle_first=settle_first,
                             engaged_closing=engaged_closing)
        self._enter(Mode.FORCE_CONTROL, detail)

    def _reflex_raise(self, e: Estimate, step: Step) -> None:
        """The slip reflex's step: the force loop takes the held grip to the higher target
        without letting go of it (:meth:`ForceRegulator.raise_target`); the intent keeps its
        width and reflex, the grasp's deadline starts again."""
        self.target_force_n = step.to_n
        if isinstance(self.intent, ForceIntent):
            self.intent = replace(self.intent, force_n=step.to_n)
        self._deadline_s = e.time_s + self.config.grasp_timeout_s
        self.regulator.raise_target(step.to_n)
        self._reflex_raising = True
        self._enter(Mode.FORCE_CONTROL, step.detail)

    def _end_travel(self) -> None:
        """No positioning move under way: the approach's travel (or a goal's move) is over
        and the stall window starts again for what comes next."""
        self._travelling = False
        self.target_opening_m = None
        self.positioner.clear()
        self.stall.reset()

    def _regrasp(self, e: Estimate, why: str) -> float:
        """Open until the fingers are free, then close onto the object again at contact speed
        (ForceRegulator's docstring says why)."""
        cfg = self.config
        self._contact_opening_m = None
        self._regrasp_clearing = True
        self._regrasp_since_s = e.time_s
        self._regrasp_from_m = e.opening_m
        self._end_travel()
        self._enter(Mode.APPROACHING, f'{why}: opening until the fingers are free')
        return cfg.regrasp_voltage_v

    def _approach_again(self, e: Estimate, contact_m: float) -> float:
        """The contact detected at ``contact_m`` was not one (see free_travel_m): close
        slowly again from here, at 0 V for this cycle."""
        self.regulator.reset()
        self._contact_opening_m = None
        self.stall.reset()
        self.approach.start(e.opening_m)
        self._enter(Mode.APPROACHING,
                    f'no contact after all: {e.force_n:.2f} N at {e.opening_m:.4f} m, '
                    f'{(contact_m - e.opening_m) * 1e3:.2f} mm past the contact detected at '
                    f'{contact_m:.4f} m; approaching again')
        return 0.0

    def _goal_approach(self, e: Estimate) -> None:
        """A closing goal's last ``approach_gap_m``: close as set_force does onto an expected
        width (the goal's opening), ready to hold a contact at the goal's max_force."""
        intent = self.intent
        self._goal_approach_from_m = None
        self.target_force_n = intent.max_force_n
        self._approach_width_m = intent.opening_m
        self._end_travel()
        self._regrasp_clearing = False
        self.approach.start(e.opening_m)
        self._deadline_s = e.time_s + self.config.grasp_timeout_s
        self._enter(Mode.APPROACHING, self._approach_detail())

    def _goal_reached(self, e: Estimate, opening_m: float) -> float:
        """The slow close reached the goal's opening without a contact: at the goal."""
        self.target_force_n = None
        self.target_opening_m = opening_m
        self.positioner.set_target(opening_m)
        self.positioner.at_target = True
        self._enter(Mode.POSITIONING, f'at {e.opening_m:.4f} m')
        return self._arrived(e, opening_m)

    def _stop_on_contact(self, e: Estimate, detail: str) -> None:
        self.positioner.clear()
        self.intent = None
        self._deadline_s = None
        self._enter(Mode.STOPPED_ON_CONTACT, detail)
        if self._goal is not None and not self._goal.done:
            self._goal = GoalStatus.stalled_at(detail)

    def _contact_threshold_n(self, target_n: float) -> float:
        return min(self.config.approach_contact_threshold_n, 0.5 * target_n)

    def _approach_detail(self) -> str:
        intent = self.intent
        if self._travelling:
            return (f'travelling to {self.target_opening_m:.4f} m, '
                    f'{self.config.approach_gap_m * 1e3:.2f} mm short of the expected width')
        if isinstance(intent, OpeningIntent):
            return (f'closing slowly onto the goal {intent.opening_m:.4f} m, holding at most '
                    f'{intent.max_force_n:.2f} N on contact')
        if isinstance(intent, ForceIntent) and intent.expected_width_m is not None:
            return f'closing slowly onto the expected width {intent.expected_width_m:.4f} m'
        return (f'closing at {self._search_speed_m_per_s() * 1e3:.3f} mm/s until contact '
                '(no expected width: the speed at which the stiffest object takes no more '
                'than the force goal)')

    def _search_speed_m_per_s(self) -> float:
        target_n = self.target_force_n if self.target_force_n is not None else 0.0
        return self.config.search_speed_for_m_per_s(target_n, self.model.reflected_mass_kg)

    def _now(self) -> float:
        return self._last.time_s if self._last is not None else 0.0
