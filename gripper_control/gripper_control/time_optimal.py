"""Time-optimal positioning of the opening (SPEC §4, report §3.3).

ROS-free. The plant is the position transfer function of eq. 2.16 with L_a = 0,
``P(s)/e_a(s) = c1 / (s (s + c2))``: ``x' = v``, ``v' = -c2 v + c1 u`` (state space eq. 3.17).

Under a constant voltage u from (x0, v0), generalising eqs 3.22-3.23 to v0 != 0::

    v(t) = u_inf + (v0 - u_inf) exp(-c2 t),          u_inf = c1 u / c2
    x(t) = x0 + u_inf t + (v0 - u_inf) (1 - exp(-c2 t)) / c2

Braking. From speed w > 0 towards the target under -U, v reaches 0 after
``t_b = ln(1 + c2 w / (c1 U)) / c2`` and a distance (substitute t_b into x(t))::

    d_brake(w) = w / c2 - (c1 U / c2^2) ln(1 + c2 w / (c1 U))

The optimal control switches once (Pontryagin): +U until the remaining distance equals
d_brake(w), then -U until w = 0. Eq. 3.24 implements it as position feedback; here the switching
test is evaluated on the *current* estimated state every cycle, which handles a new target
mid-motion and parameter error. The braking branch is followed by tracking the switching curve
``w_ref(d) = d_brake^-1(d)`` (position feedback on the curve, as in a proximate time-optimal
servo), with a linear tail ``w_ref = k d`` near the target so the voltage goes to zero
continuously; a slew limit ramps +U to -U instead of jumping.

One switch. The speed loop alone, fed a speed estimate with the noise of a differentiated
0.07 mm potentiometer count, swung the voltage across zero 5-16 times while braking. So each
move runs in sign phases (:class:`Phase`): TRAVEL drives at +U until the switching test
(on the speed brought forward by ``TRAVEL_SPEED_LEAD_S``), BRAKE keeps the voltage on the braking
side or at 0 V while the fingers still move, and FINAL, only if they come to rest short of the
tolerance, creeps the rest at drive or 0 V, slow enough (``FINAL_COAST_FRACTION``) that 0 V
stops it short. The loop's noise then moves the voltage between one side and zero: one sign
change on the ideal plant, two at most when friction stops the fingers short.

Loop delay. The switching curve assumes a delay of ``latency_s`` (4 ms: sample-and-hold and
ramp) and the speed loop's bandwidth K_v = 60 1/s needs the delay well under 1/K_v. Through DDS,
a serial link and a loaded CPU the delay from a sample to the voltage it causes can be ten times
that (measured: 50 ms of sample delay made a 2.4 mm move chatter at +/-24 V around its target
for 30 s). The delay is not measurable from one end of the loop, but its effect is: an overshoot
past the target beyond the tolerance, or a second change of side in one move (a limit cycle
inside the tolerance; ``OVERSHOOT_FLOOR_M``). Each overshoot doubles the delay the positioner
assumes and halves its gains k and K_v (gain scheduling on the observed limit cycle, up to
``MAX_DELAY_DOUBLINGS``); a move that ends without overshoot takes one doubling back. The
supervisor gives a move that slowed down its timeout margin again at the new pace.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from scipy.optimize import brentq
from scipy.special import lambertw

from gripper_control.config_fields import param
from gripper_description.description import GripperDescription

# 3 doublings: an assumed delay of 48 ms and gains of 1/8 (K_v = 7.5 1/s, k = 5 1/s), stable
# with 100 ms of delay; their stiffness near the target, K_v k / c1 = 9 V/mm, still overcomes
# the 0.55 V of Coulomb friction 0.06 mm from the target, inside the 0.1 mm tolerance.
MAX_DELAY_DOUBLINGS = 3
# A change of side counts from this far past the target: 3x the observer's ~0.01 mm position
# noise. One such change within the tolerance is a well-tuned move's small overshoot (the
# 50 um backlash); the second in a move is a limit cycle (20 ms of delay made the tail chatter
# +/-0.08 mm around the target, never at rest, until the move timed out).
OVERSHOOT_FLOOR_M = 0.03e-3
# The final creep's speed is at most this share of c2 d: at 0 V the fingers coast w / c2,
# so a creep cut off anywhere stops short of the target by at least a fifth of the way left.
FINAL_COAST_FRACTION = 0.8
# How far ahead the switching test reads the speed while travelling (_travel_speed).
TRAVEL_SPEED_LEAD_S = 0.03


class Phase(enum.Enum):
    """The sign phases of a move (TimeOptimalPositioner._phase_voltage)."""

    TRAVEL = 'travel'   # drive (or 0 V) until the switch
    BRAKE = 'brake'     # brake (or 0 V) until the fingers rest
    FINAL = 'final'     # drive (or 0 V): creep the rest of the way, only if short


# An identified constant further than this factor from the description's is refused.
PLAUSIBLE_FACTOR = 2.0


@dataclass(frozen=True)
class PlantModel:
    """The controller's model of the gripper: c1, c2 of eq. 2.16, the voltage limit U,
    the blocked-motor gain F_m/e_a (eq. 2.15 at s = 0) and the reflected mass M.

    Built from the one description; ``c1_scale``/``c2_scale`` model a wrong model (robustness
    tests) without writing the constants again.
    """

    c1_m_per_v_s2: float
    c2_per_s: float
    max_voltage_v: float
    blocked_force_n_per_v: float
    reflected_mass_kg: float

    @classmethod
    def from_description(cls, description: GripperDescription, *, c1_scale: float = 1.0,
                         c2_scale: float = 1.0) -> PlantModel:
        return cls(c1_m_per_v_s2=description.c1_m_per_v_s2 * c1_scale,
                   c2_per_s=description.c2_per_s * c2_scale,
                   max_voltage_v=description.motor.max_voltage_v,
                   blocked_force_n_per_v=description.blocked_force_n_per_v,
                   reflected_mass_kg=description.reflected_mass_kg)

    def departure(self, nominal: PlantModel, factor: float = PLAUSIBLE_FACTOR) -> str | None:
        """Why this model (identified constants) is too far from ``nominal`` to control with -
        c1, c2 or the blocked force per volt not finite and positive, or beyond ``factor``
        of the description's either way (a failed fit, a typo in a params file) - or None."""
        for name in ('c1_m_per_v_s2', 'c2_per_s', 'blocked_force_n_per_v'):
            value, reference = getattr(self, name), getattr(nominal, name)
            if not (math.isfinite(value) and reference / factor <= value <= reference * factor):
                return (f'{name} {value:.4g} is not within {1 / factor:g}-{factor:g} x the '
                        f"description's {reference:.4g}")
        return None

    def free_speed_m_per_s(self, voltage_v: float | None = None) -> float:
        """Steady speed under a constant voltage, c1 u / c2 (8.86 mm/s at 24 V)."""
        u = self.max_voltage_v if voltage_v is None else voltage_v
        return self.c1_m_per_v_s2 * u / self.c2_per_s

    def voltage_for_speed_v(self, speed_m_per_s: float) -> float:
        """Voltage whose steady speed is ``speed_m_per_s``: u = c2 v / c1."""
        return self.c2_per_s * speed_m_per_s / self.c1_m_per_v_s2


def constant_voltage_state(model: PlantModel, opening_m: float, velocity_m_per_s: float,
                           voltage_v: float, duration_s: float) -> tuple[float, float]:
    """State after ``duration_s`` under a constant voltage (eqs 3.22-3.23 with v0 != 0)."""
    c2 = model.c2_per_s
    u_inf = model.c1_m_per_v_s2 * voltage_v / c2
    decay = math.exp(-c2 * duration_s)
    velocity = u_inf + (velocity_m_per_s - u_inf) * decay
    opening = opening_m + u_inf * duration_s + (velocity_m_per_s - u_inf) * (1.0 - decay) / c2
    return opening, velocity


def braking_distance_m(model: PlantModel, speed_m_per_s: float,
                       voltage_v: float | None = None) -> float:
    """d_brake(w) = w/c2 - (c1 U / c2^2) ln(1 + c2 w / (c1 U)): distance to stop from speed
    w >= 0 under the braking voltage U (default the maximum). 0.248 mm from the free speed."""
    w = max(speed_m_per_s, 0.0)
    c1, c2 = model.c1_m_per_v_s2, model.c2_per_s
    b = c1 * (model.max_voltage_v if voltage_v is None else voltage_v)
    return w / c2 - (b / (c2 * c2)) * math.log1p(c2 * w / b)


def braking_time_s(model: PlantModel, speed_m_per_s: float,
                   voltage_v: float | None = None) -> float:
    """t_b = ln(1 + c2 w / (c1 U)) / c2: time to stop from speed w under -U."""
    b = model.c1_m_per_v_s2 * (model.max_voltage_v if voltage_v is None else voltage_v)
    return math.log1p(model.c2_per_s * max(speed_m_per_s, 0.0) / b) / model.c2_per_s


def braking_speed_m_per_s(model: PlantModel, distance_m: float,
                          voltage_v: float | None = None) -> float:
    """Inverse of :func:`braking_distance_m`: the speed from which -U stops in ``distance_m``.

    With z = c2 w / (c1 U) and y = d c2^2 / (c1 U), d_brake = w gives z - ln(1 + z) = y, so
    1 + z = -W_{-1}(-exp(-(1 + y))) (Lambert W, lower branch).
    """
    if distance_m <= 0.0:
        return 0.0
    c2 = model.c2_per_s
    b = model.c1_m_per_v_s2 * (model.max_voltage_v if voltage_v is None else voltage_v)
    y = distance_m * c2 * c2 / b
    if y < 1e-8:
        z = math.sqrt(2.0 * y) + 2.0 * y / 3.0      # series of the inverse near 0
    else:
        z = -lambertw(-math.exp(-(1.0 + y)), k=-1).real - 1.0
    return z * b / c2


def minimum_time_s(distance_m: float, description: GripperDescription | PlantModel) -> float:
    """T*: the minimum rest-to-rest transfer time over ``distance_m`` with |u| <= U (SPEC §4).

    +U for t1, then -U for t2 until v = 0. With a = c1 U / c2, the end of the first arc is
    v1 = a (1 - exp(-c2 t1)), the second lasts t2 = ln(1 + v1 / a) / c2, and the distances of
    eqs 3.22-3.23 add up to D = a (t1 - t2). Solved for t1; T* = t1 + t2 (0.69 s for 0.5 cm,
    8.03 s for 7 cm).
    """
    model = description if isinstance(description, PlantModel) else PlantModel.from_description(
        description)
    d = abs(distance_m)
    if d == 0.0:
        return 0.0
    a = model.free_speed_m_per_s()
    c2 = model.c2_per_s

    def second_arc_s(t1: float) -> float:
        return math.log(2.0 - math.exp(-c2 * t1)) / c2

    t1 = brentq(lambda t: a * (t - second_arc_s(t)) - d, 0.0, d / a + 10.0 / c2, xtol=1e-12)
    return t1 + second_arc_s(t1)


@dataclass(frozen=True)
class PositioningConfig:
    """Tuning of :class:`TimeOptimalPositioner`: each field's default, range and description
    (ROS parameters ``positioning.*``); why the numbers: docs/controller-parameters.md."""

    braking_fraction: float = param(
        0.97, 0.05, 1.0, 'share alpha of U the switching curve assumes for braking '
        '(the rest of U corrects the tracking)')
    ramp_time_s: float = param(0.008, 0.0, 1.0, 'time to ramp the voltage from +U to -U (the '
                               'continuous switch), s')
    latency_s: float = param(0.004, 0.0, 0.5, 'sample-and-hold and ramp delay, added to the '
                             'braking distance as w * latency_s, s')
    tail_gain_per_s: float = param(40.0, 0.1, 1000.0, 'slope k of the linear tail w_ref = k d '
                                   'near the target, 1/s')
    velocity_gain_per_s: float = param(60.0, 0.1, 1000.0, 'bandwidth of the speed loop that '
                                       'tracks w_ref, 1/s')
    tolerance_m: float = param(1.0e-4, 1.0e-6, 0.01, '|error| below which, at rest, a move is '
                               'done and the voltage zero, m')
    rest_speed_m_per_s: float = param(5.0e-4, 1.0e-6, 0.01, 'speed counted as rest for the '
                                      'settle test, m/s')
    restart_error_m: float = param(3.0e-4, 0.0, 0.01, 'error that restarts a finished move '
                                   '(hysteresis above tolerance_m), m')
    rest_confirm_s: float = param(0.03, 0.0, 1.0, 'how long the settle test must hold before '
                                  'the voltage is cut, s')


class VoltageRamp:
    """Slew limit on the commanded voltage: the +U -> -U switch takes ``ramp_time_s``.

    u_k = u_{k-1} + clip(u_desired - u_{k-1}, -r dt, r dt), r = 2 U / ramp_time_s.
    """

    def __init__(self, max_voltage_v: float, ramp_time_s: float) -> None:
        self.max_voltage_v = max_voltage_v
        self.rate_v_per_s = (2.0 * max_voltage_v / ramp_time_s if ramp_time_s > 0.0
                             else math.inf)
        self.voltage_v = 0.0

    def reset(self, voltage_v: float = 0.0) -> None:
        self.voltage_v = voltage_v

    def step(self, desired_v: float, dt_s: float) -> float:
        limit = self.max_voltage_v
        desired = min(max(desired_v, -limit), limit)
        step = self.rate_v_per_s * max(dt_s, 0.0)
        self.voltage_v += min(max(desired - self.voltage_v, -step), step)
        return self.voltage_v


@dataclass(frozen=True)
class PositioningOutput:
    """Desired voltage (before the ramp), and whether the move is finished."""

    voltage_v: float
    at_target: bool
    braking: bool
    overshot: bool = False      # this step found the opening past the target (it moves)


class TimeOptimalPositioner:
    """Bang-bang positioning with the switch planned from the current state (SPEC §4).

    In the frame of the move (d = remaining distance, w = speed towards the target, both
    signed), the reference speed is ``w_ref = sgn(d) min(D^-1(|d|), k |d|)`` where
    ``D(w) = d_brake(w; alpha U) + w * latency`` is the switching curve. The speed loop
    ``u = (c2 w + a_ff + K_v (w_ref - w)) / c1`` (feedback linearisation of eq. 3.17) saturates
    at +U while w < w_ref - i.e. while d > D(w), the switching test - and follows the curve
    with about -alpha U after the switch (a_ff is the curve's own deceleration). Inside the
    tolerance at rest it returns 0 V: the self-locking screw holds the opening.

    ``delay_doublings`` (n) is the loop-delay schedule of the module docstring: the curve
    assumes ``latency_s * 2^n`` and k, K_v are scaled by ``2^-n``. It outlives moves.
    """

    def __init__(self, model: PlantModel, config: PositioningConfig | None = None) -> None:
        self.model = model
        self.config = config or PositioningConfig()
        self.target_m: float | None = None
        self.at_target = False
        self.delay_doublings = 0
        self._rest_s = 0.0
        self._error_sign = 0.0      # side of the target the opening was last seen on
        self._overshot = False      # this move has overshot
        self._side_changes = 0      # changes of side in this move
        self._phase = Phase.TRAVEL  # the move's sign phase (_phase_voltage)
        self._move_direction = 0.0  # the sign of target - opening the phase set out with

    def set_target(self, opening_m: float) -> None:
        if self.target_m is None or opening_m != self.target_m:
            self._start_move()
        self.target_m = opening_m

    def clear(self) -> None:
        self.target_m = None
        self._start_move()

    def _start_move(self) -> None:
        self.at_target = False
        self._rest_s = 0.0
        self._restart_phase()
        self._forget_sides()

    def _forget_sides(self) -> None:
        """A move's overshoot record starts empty (a new move, or a move that settled)."""
        self._error_sign = 0.0
        self._overshot = False
        self._side_changes = 0

    @property
    def latency_s(self) -> float:
        """The loop delay the switching curve assumes now, s."""
        return self.config.latency_s * 2.0 ** self.delay_doublings

    @property
    def gain_scale(self) -> float:
        """The factor on the gains k and K_v now (2^-n)."""
        return 0.5 ** self.delay_doublings

    def switching_distance_m(self, speed_m_per_s: float) -> float:
        """D(w): remaining distance at which braking must start from speed w."""
        cfg = self.config
        w = max(speed_m_per_s, 0.0)
        return (braking_distance_m(self.model, w, cfg.braking_fraction * self.model.max_voltage_v)
                + w * self.latency_s)

    def reference_speed_m_per_s(self, distance_m: float) -> tuple[float, float]:
        """(w_ref, dw_ref/dd) for a remaining distance d >= 0: min(D^-1(d), k d)."""
        cfg = self.config
        d = max(distance_m, 0.0)
        tail_gain_per_s = self._tail_slope_per_s()
        latency_s = self.latency_s
        tail = tail_gain_per_s * d
        b_v = cfg.braking_fraction * self.model.max_voltage_v
        b = self.model.c1_m_per_v_s2 * b_v
        c2 = self.model.c2_per_s
        # D(w) - d is convex and increasing; Newton from the latency-free inverse (which lies
        # to the right of the root) converges monotonically.
        w = braking_speed_m_per_s(self.model, d, b_v)
        slope = w / (c2 * w + b) + latency_s
        for _ in range(50):
            step = (self.switching_distance_m(w) - d) / slope
            w = max(w - step, 0.0)
            slope = w / (c2 * w + b) + latency_s
            if abs(step) < 1e-12:
                break
        if tail <= w:
            return tail, tail_gain_per_s
        return w, 1.0 / slope

    def _track_overshoot(self, error_m: float) -> bool:
        """Note which side of the target the opening is on (beyond ``OVERSHOOT_FLOOR_M``); a
        change of side beyond the tolerance, or the second in this move, is an overshoot: one
        more delay doubling. True on an overshoot."""
        if abs(error_m) <= OVERSHOOT_FLOOR_M:
            return False
        side = math.copysign(1.0, error_m)
        changed = self._error_sign != 0.0 and side != self._error_sign
        self._error_sign = side
        if not changed:
            return False
        self._side_changes += 1
        overshot = abs(error_m) > self.config.tolerance_m or self._side_changes >= 2
        if overshot:
            self._overshot = True
            self.delay_doublings = min(self.delay_doublings + 1, MAX_DELAY_DOUBLINGS)
        return overshot

    def _settled(self) -> None:
        """The move is done: a clean one (no overshoot) takes one delay doubling back."""
        if not self._overshot and self.delay_doublings > 0:
            self.delay_doublings -= 1
        self._forget_sides()

    def command(self, opening_m: float, velocity_m_per_s: float,
                dt_s: float = 0.0) -> PositioningOutput:
        """Desired voltage for the current (estimated) state; 0 V without a target.

        ``dt_s`` is the time since the last call (for the rest confirmation)."""
        if self.target_m is None:
            return PositioningOutput(0.0, False, False)
        cfg = self.config
        error = self.target_m - opening_m
        if self.at_target and abs(error) > cfg.restart_error_m:
            self.at_target = False
            self._restart_phase()
        overshot = False
        if not self.at_target:
            overshot = self._track_overshoot(error)
            if overshot and abs(error) > cfg.tolerance_m:
                # past the target beyond the tolerance: back towards it, a move of its own
                # (a limit cycle inside the tolerance stays in its phase, which then coasts)
                self._restart_phase()
            # A leaky count, so that one noisy rate estimate does not restart the wait.
            if abs(error) <= cfg.tolerance_m and abs(velocity_m_per_s) <= cfg.rest_speed_m_per_s:
                self._rest_s += dt_s
                self.at_target = self._rest_s >= cfg.rest_confirm_s - 1e-9
                if self.at_target:
                    self._settled()
            else:
                self._rest_s = max(self._rest_s - dt_s, 0.0)
        if self.at_target:
            return PositioningOutput(0.0, True, False, overshot)
        direction = 1.0 if error >= 0.0 else -1.0
        d = abs(error)
        w = direction * velocity_m_per_s
        w_ref, slope = self.reference_speed_m_per_s(d)
        if self._phase == Phase.FINAL:
            # Slow enough that 0 V (coasting w / c2) stops inside the remaining distance.
            creep = FINAL_COAST_FRACTION * self.model.c2_per_s
            if creep * d < w_ref:
                w_ref, slope = creep * d, creep
        # Feed-forward: the curve's deceleration dw_ref/dt = -slope * w while approaching.
        a_ff = -slope * w if w > 0.0 else 0.0
        c1, c2 = self.model.c1_m_per_v_s2, self.model.c2_per_s
        velocity_gain_per_s = cfg.velocity_gain_per_s * self.gain_scale
        u = (c2 * w + a_ff + velocity_gain_per_s * (w_ref - w)) / c1
        limit = self.model.max_voltage_v
        u = min(max(u, -limit), limit)
        if self._phase == Phase.TRAVEL:
            w_seen = self._travel_speed(w, limit)   # travelling at +U
            if w_seen < w_ref and slope != self._tail_slope_per_s():
                u = limit     # bang-bang before the switch, not the speed loop's approach to it
        voltage_v = self._phase_voltage(direction * u, error, velocity_m_per_s)
        return PositioningOutput(voltage_v, False, w_ref < w or direction * voltage_v < 0.0,
                                 overshot)

    def _travel_speed(self, speed_m_per_s: float, voltage_v: float) -> float:
        """The speed the switching test reads while travelling: the estimate brought forward
        by the model's acceleration under ``voltage_v`` over ``TRAVEL_SPEED_LEAD_S``,
        w + (c1 u - c2 w) lead. Zero at the free speed of the model; while the fingers still
        gather speed it switches earlier, by the speed the observer has yet to see."""
        acceleration = self.model.c1_m_per_v_s2 * voltage_v - self.model.c2_per_s * speed_m_per_s
        return speed_m_per_s + TRAVEL_SPEED_LEAD_S * acceleration

    def _restart_phase(self, direction: float = 0.0) -> None:
        """TRAVEL again, setting out in ``direction`` (0: the sign of the next error)."""
        self._phase, self._move_direction = Phase.TRAVEL, direction

    def _tail_slope_per_s(self) -> float:
        return self.config.tail_gain_per_s * self.gain_scale

    def _phase_voltage(self, voltage_v: float, error_m: float, velocity_m_per_s: float) -> float:
        """The speed loop's voltage (absolute frame) held to the sign of the move's phase, so
        that it changes sign once per move (SPEC §4), in the frame of the direction the move
        set out in (``_move_direction``): TRAVEL drives until the loop first asks to brake
        (the switch); BRAKE brakes or coasts (0 V: the shorted motor and the screw's friction
        slow the fingers) while the fingers still move that way, past the target too, and
        coasts once they rest; FINAL, only if they rest short of the tolerance, creeps on at
        drive or 0 V. The loop's noise (a 0.07 mm potentiometer count, differentiated) then
        moves the voltage between one side and zero, never across it. ``error_m`` is
        target - opening."""
        if self._phase == Phase.TRAVEL and self._move_direction == 0.0:
            self._move_direction = 1.0 if error_m >= 0.0 else -1.0
        along = voltage_v * self._move_direction   # > 0 drives the way the move set out
        past_m = -error_m * self._move_direction    # > 0: beyond the target
        moving_m_per_s = velocity_m_per_s * self._move_direction
        if self._phase != Phase.TRAVEL and past_m > self.config.tolerance_m and (
                self._phase == Phase.FINAL or moving_m_per_s <= self.config.rest_speed_m_per_s):
            # At rest (or creeping) beyond the tolerance past the target: a move back.
            self._restart_phase(-self._move_direction)
            return voltage_v
        if self._phase == Phase.TRAVEL:
            if along < 0.0:
                self._phase = Phase.BRAKE
            return voltage_v
        if self._phase == Phase.BRAKE:
            if moving_m_per_s > self.config.rest_speed_m_per_s:
                return voltage_v if along < 0.0 else 0.0
            if error_m * self._move_direction > self.config.tolerance_m:
                self._phase = Phase.FINAL     # at rest short of the target: creep on
                return voltage_v if along > 0.0 else 0.0
            return 0.0      # at rest, inside the tolerance or past it: no push back
        return voltage_v if along > 0.0 else 0.0
