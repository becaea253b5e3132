"""Holding-force regulation once the fingers touch (SPEC §5, report §4.3).

ROS-free. With the fingers blocked (v = 0) the plant is first order,
``F_m(s)/e_a(s) = mu rho K k_i / (L_a s + R_a)`` (eq. 2.15; 18.07 N/V static), and the screw
is self-locking: the held force stays when the voltage is removed, it only grows while the
motor force exceeds the load plus friction, and it only falls when the fingers are opened.
The regulator works in phases (:class:`Phase`), timed on the samples' own clock:

- CLOSING: a closing motor force ("drive") F_d, voltage ``u = -F_d / G_b`` (negative closes),
  started where the approach left it so the voltage is continuous, raised by integral
  feedback ``dF_d/dt = kappa (F* - F)`` (capped at ``max_drive_rate_n_per_s``); it stops
  (0 V) when the force predicted a filter lag ahead enters the dead band;
- SETTLING: 0 V for ``settle_s`` after every stop: the screw holds the force and the strain
  gauges' slow release (report §4.3, §5.3: a falling strain is reported late) dies out, so
  the force that is judged is the one held;
- HELD: the averaged force is inside the hold band ``max(hold_band_n, hold_band_fraction F*)``
  (the supervisor's HOLDING); 0 V. At 0 V the self-locking screw cannot raise the force, and on
  a bolted object it cannot lower it either: only the object can (it slips, it creeps). So a
  held force is left only on evidence of a real loss, with hysteresis against the estimator's
  noise and the gauges' drift (:meth:`ForceRegulator._held`): the average must read below
  ``F* - (1 + hold_exit_margin_fraction) band`` for ``hold_exit_s`` without a break, and have
  fallen by at least a band within ``hold_fall_window_s`` (a slip; the gauges' zero drift,
  ~0.02 N/sqrt(s), takes minutes for that) or read more than ``hold_drift_limit_bands`` bands
  low. A slower fall, like a reading that climbs above the band, is the gauges' drift: reported,
  not acted on (closing on it would add the drift to the true force).

A force below the band closes again from the held force plus the friction learnt at the last
stop (the breakaway drive), if the motor is known to bear on the closing side of the 50 um
gear backlash (it drove the last closing). Otherwise - a grasp that starts pressing after a
positioning move, whose motor may rest on the opening side - and for a force above the band,
the regulator asks for a *re-grasp* (:attr:`ForceOutput.regrasp`): the supervisor opens the
fingers a little and closes again at contact speed, the one way into a grasp that meets the
band. Opening in small steps to shed force does not: the motor first crosses the backlash with
the fingers locked, then drags them open at speed, and the gauges report the drop late, so a
step sheds several newtons at once (a 13.5 N hold asked for 12 N fell to 0.7 N; closing again
across the backlash overshot to 14.7 N, and the cycle ratcheted).

Loop delay. The stop test leads the force by ``stop_lead_s`` for the delay from a sample to the
0 V it causes; through DDS and a loaded CPU that delay can be 50-100 ms, and the force goes on
rising for it (measured: 12 N asked, 12.6-13.6 N held, re-grasped, the same again). The delay
is read from its effect: a settled force above the force the stop test predicted, divided by
the rise rate at the stop, is delay the lead lacked. :attr:`ForceRegulator.learnt_lead_s` adds
it to the lead of the next stop (learnt on every stop, at least 0, at most ``MAX_LEARNT_LEAD_S``;
it outlives a grasp, as the delay does), so a re-grasp lands in the band.
"""
from __future__ import annotations

import collections
import enum
from dataclasses import dataclass

from gripper_control.config_fields import flag, param
from gripper_control.low_pass import low_pass

MAX_LEARNT_LEAD_S = 0.3       # the lead a delay can add to the stop test, s
MIN_LEARNING_RISE_N_PER_S = 1.0   # a slower rise at the stop teaches nothing about the delay


class Phase(enum.Enum):
    CLOSING = 'closing'
    SETTLING = 'settling'
    HELD = 'held'


@dataclass(frozen=True)
class ForceControlConfig:
    """Tuning of :class:`ForceRegulator`: each field's default, range and description (ROS
    parameters ``force.*``); why the numbers: docs/controller-parameters.md."""

    dead_band_n: float = param(0.12, 0.0, 5.0, 'half-width of the CLOSING stop band at small '
                               'targets, max(dead_band_n, dead_band_fraction F*), N')
    dead_band_fraction: float = param(0.012, 0.0, 0.2, 'half-width of the CLOSING stop band as '
                                      'a share of the target force F*')
    stop_margin_fraction: float = param(0.5, 0.0, 1.0, 'CLOSING stops this share of the dead '
                                        'band short of F*')
    stop_lead_s: float = param(0.015, 0.0, 0.5, 'the stop test uses the force predicted this far '
                               'ahead from its rise over slope_window_s, s')
    slope_window_s: float = param(0.08, 0.004, 1.0, 'window of samples over which the force\'s '
                                  'rise is measured for the stop test, s')
    stop_average_s: float = param(0.03, 0.0, 1.0, 'time constant of the force average the stop '
                                  'test reads (and leads by as much more), s')
    hold_band_n: float = param(0.3, 0.05, 5.0, 'half-width of the HOLDING band at small targets, '
                               'max(hold_band_n, hold_band_fraction F*), N')
    hold_band_fraction: float = param(0.03, 0.005, 0.2, 'half-width of the HOLDING band as a '
                                      'share of the target force F*')
    settle_s: float = param(0.6, 0.0, 5.0, 'zero-voltage wait after each force-loop stop before '
                            'the held force is judged, s')
    hold_exit_s: float = param(1.0, 0.0, 30.0, 'HOLDING is left only after the held force has '
                               'read below the exit threshold this long without a break, s')
    hold_exit_margin_fraction: float = param(0.5, 0.0, 5.0, 'the exit threshold lies this share '
                                             'of the hold band beyond the band (hysteresis)')
    hold_fall_window_s: float = param(5.0, 0.5, 120.0, 'a held force that fell by a band within '
                                      'this window lost force (a slip); a slower fall at 0 V is '
                                      'gauge drift, s')
    hold_drift_limit_bands: float = param(3.0, 1.0, 20.0, 'a held force this many hold bands '
                                          'below F* is closed again however slowly it fell')
    hold_average_s: float = param(0.3, 0.0, 5.0, 'time constant of the averaged force that is '
                                  'judged, s')
    integral_gain_per_s: float = param(3.0, 0.01, 100.0, 'kappa of the drive\'s integral law '
                                       'dF_d/dt = kappa (F* - F), 1/s')
    max_drive_rate_n_per_s: float = param(30.0, 0.1, 1000.0, 'cap on the drive\'s rise '
                                          'dF_d/dt, N/s')
    release_enabled: bool = flag(True, 'a force outside the band that closing cannot correct is '
                                 're-grasped; false: held and reported')
    max_regrasps: int = param(2, 0, 10, 're-grasps a force request may make before it holds and '
                              'reports')


@dataclass(frozen=True)
class ForceOutput:
    voltage_v: float
    in_band: bool
    detail: str
    regrasp: bool = False


class ForceRegulator:
    """Phased force loop with zero-voltage holding (see module docstring)."""

    def __init__(self, blocked_force_n_per_v: float, max_voltage_v: float,
                 config: ForceControlConfig | None = None) -> None:
        self.gain_n_per_v = blocked_force_n_per_v
        self.max_voltage_v = max_voltage_v
        self.config = config or ForceControlConfig()
        self.target_n: float | None = None
        self.regrasps = 0
        self.learnt_lead_s = 0.0
        self.reset()

    def reset(self) -> None:
        self.phase = Phase.SETTLING
        self.friction_n = 0.0
        self.engaged_closing = False
        self._time_s = 0.0
        self._history: collections.deque[tuple[float, float]] = collections.deque()
        self._average_n: float | None = None
        self._stop_force_n: float | None = None
        self._closing_from_n: float | None = None
        self._stop_prediction: tuple[float, float] | None = None   # (predicted N, rise N/s)
        self._phase_s = 0.0
        self.hold_off_s = 0.0
        self.drive_n = 0.0
        self._held_history: collections.deque[tuple[float, float]] = collections.deque()
        self._low_since_s: float | None = None

    @property
    def holding(self) -> bool:
        """The force is held at 0 V inside the hold band."""
        return self.phase == Phase.HELD

    def band_n(self, target_n: float | None = None) -> float:
        """Half-width of the CLOSING dead band at ``target_n`` (default the current target)."""
        target = self.target_n if target_n is None else target_n
        cfg = self.config
        return max(cfg.dead_band_n, cfg.dead_band_fraction * (target or 0.0))

    def hold_band(self, target_n: float | None = None) -> float:
        """Half-width of the hold band at ``target_n`` (default the current target)."""
        target = self.target_n if target_n is None else target_n
        cfg = self.config
        return max(cfg.hold_band_n, cfg.hold_band_fraction * (target or 0.0))

    def start(self, target_n: float, drive_n: float = 0.0, hold_off_s: float = 0.0, *,
              settle_first: bool = False, engaged_closing: bool = True) -> None:
        """Regulate ``target_n``. From a contact just made: CLOSING from the drive ``drive_n``
        after ``hold_off_s`` at 0 V (the impact settles, then the drive resumes where the
        approach left it). With ``settle_first`` (the fingers already press on something):
        SETTLING, so the force held now is judged before anything moves; ``engaged_closing``
        says whether the motor is known to bear on the closing side of the backlash."""
        self.target_n = target_n
        self.drive_n = max(drive_n, 0.0)
        self.hold_off_s = hold_off_s
        self.engaged_closing = engaged_closing
        self._average_n = None
        self._history.clear()
        self._stop_prediction = None
        self._enter(Phase.SETTLING if settle_first else Phase.CLOSING)

    def raise_target(self, target_n: float) -> None:
        """A higher target for the grasp being regulated (the slip reflex): CLOSING goes on
        towards it, SETTLING judges against it, HELD closes at once from the held force plus
        the friction learnt at the last stop, as a held force that fell would (the force
        held is known: no settling first). Raising needs no re-grasp: closing across the
        backlash can only add force."""
        self.target_n = target_n
        if self.phase == Phase.HELD:
            held_n = self._average_n if self._average_n is not None else 0.0
            self._enter(Phase.CLOSING)
            self._history.clear()
            self.drive_n = max(held_n, 0.0) + self.friction_n

    def _enter(self, phase: Phase) -> None:
        self.phase = phase
        self._phase_s = 0.0
        self._stop_force_n = None
        self._closing_from_n = None
        self._held_history.clear()
        self._low_since_s = None

    def step(self, force_n: float, dt_s: float) -> ForceOutput:
        """Voltage for the measured holding force ``force_n`` (filtered, N) after ``dt_s`` of
        sample time (0 when no new sample arrived)."""
        if self.target_n is None:
            return ForceOutput(0.0, False, 'no force target')
        if self.hold_off_s > 0.0:
            self.hold_off_s -= dt_s
            return ForceOutput(0.0, False, f'contact: letting the impact settle at '
                                           f'{force_n:.2f} N')
        cfg = self.config
        self._time_s += dt_s
        self._phase_s += dt_s
        self._average_n = low_pass(self._average_n, force_n, dt_s, cfg.hold_average_s)
        if self.phase == Phase.CLOSING:
            return self._closing(force_n, dt_s)
        return self._judge(force_n)

    def _rise_n_per_s(self, force_n: float) -> float:
        history = self._history
        history.append((self._time_s, force_n))
        while len(history) > 2 and self._time_s - history[1][0] >= self.config.slope_window_s:
            history.popleft()
        span = history[-1][0] - history[0][0]
        # Over less than half the window the slope is the noise's (0.1 N in 2 ms reads as
        # 50 N/s): no prediction until the window has filled that far.
        if span < 0.5 * self.config.slope_window_s:
            return 0.0
        return max((force_n - history[0][1]) / span, 0.0)

    def _closing(self, force_n: float, dt_s: float) -> ForceOutput:
        cfg = self.config
        target = self.target_n
        rising = self._rise_n_per_s(force_n)
        # The stop test reads the force averaged over stop_average_s (one filtered sample has
        # 0.1 N of noise, half the hold band at 5 N) and leads it by that lag too.
        self._stop_force_n = low_pass(self._stop_force_n, force_n, dt_s, cfg.stop_average_s)
        if self._closing_from_n is None:
            self._closing_from_n = force_n
        error = target - self._stop_force_n
        lead_s = cfg.stop_lead_s + cfg.stop_average_s + self.learnt_lead_s
        # A stop needs progress too: half the gap from where this closing began, so noise
        # cannot stop a drive that has not yet moved the screw.
        progressed = self._stop_force_n - self._closing_from_n >= \
            0.5 * (target - self._closing_from_n)
        if progressed and error - lead_s * rising <= cfg.stop_margin_fraction * self.band_n():
            if self.drive_n > force_n:
                # The drive that was moving the fingers, less the force they made: friction.
                self.friction_n = self.drive_n - force_n
            self.drive_n = 0.0
            predicted_n = self._stop_force_n + lead_s * rising
            self._enter(Phase.SETTLING)
            self._stop_prediction = (predicted_n, rising)
            return ForceOutput(0.0, False, f'settling at {force_n:.2f} N '
                                           f'(target {target:.2f} N)')
        self.engaged_closing = True
        rate = min(cfg.integral_gain_per_s * (target - force_n), cfg.max_drive_rate_n_per_s)
        self.drive_n += rate * dt_s
        voltage = max(-self.drive_n / self.gain_n_per_v, -self.max_voltage_v)
        return ForceOutput(voltage, False, f'regulating {force_n:.2f} N towards {target:.2f} N')

    def _judge(self, force_n: float) -> ForceOutput:
        """SETTLING or HELD: 0 V; after the settling time, act on the averaged force."""
        cfg = self.config
        target, band = self.target_n, self.hold_band()
        held_n = self._average_n
        if self.phase == Phase.SETTLING and self._phase_s < cfg.settle_s:
            if self._phase_s < cfg.settle_s - cfg.hold_average_s:
                self._average_n = force_n    # the judged average covers the settle's end
            return ForceOutput(0.0, False, f'settling at {force_n:.2f} N '
                                           f'(target {target:.2f} N)')
        settled = self.phase == Phase.SETTLING
        if settled:
            self._learn_lead(held_n)
        # Held at 0 V, the self-locking screw lets the force fall (the object creeps or
        # slips) but never rise: a held force that reads higher is the gauges drifting, not
        # a force to shed (a re-grasp for it would swap a drift for an impact).
        if settled:
            below, above = held_n < target - 0.5 * band, held_n > target + band
        else:
            below, above = self._held(held_n), False
        if below and self.engaged_closing:
            self._enter(Phase.CLOSING)
            self._history.clear()
            self.drive_n = max(held_n, 0.0) + self.friction_n
            return self._closing(force_n, 0.0)
        if (below or above) and cfg.release_enabled and self.regrasps < cfg.max_regrasps:
            self.regrasps += 1
            self._enter(Phase.SETTLING)
            why = 'above' if above else 'below'
            return ForceOutput(0.0, False, f'held {held_n:.2f} N is {why} the band '
                                           f'{target:.2f} +/- {band:.2f} N: re-grasping',
                               regrasp=True)
        if below or above:
            return ForceOutput(0.0, False, f'held {held_n:.2f} N outside the band {target:.2f} '
                                           f'+/- {band:.2f} N: not corrected (re-grasps '
                                           f'{self.regrasps} of {cfg.max_regrasps})')
        if self.phase != Phase.HELD:
            self._enter(Phase.HELD)
        if held_n > target + band:
            drift = ' (reads above the band at 0 V: gauge drift)'
        elif held_n < target - band:
            drift = ' (reads below the band at 0 V: gauge drift, or a slow creep)'
        else:
            drift = ''
        return ForceOutput(0.0, True, f'holding {held_n:.2f} N (target {target:.2f} N){drift}')

    def _learn_lead(self, held_n: float) -> None:
        """After a stop has settled: the force held beyond the prediction, over the rise
        rate, is lead the stop test lacked (module docstring, loop delay)."""
        if self._stop_prediction is None:
            return
        predicted_n, rising = self._stop_prediction
        self._stop_prediction = None
        if rising >= MIN_LEARNING_RISE_N_PER_S:
            self.learnt_lead_s = min(max(self.learnt_lead_s + (held_n - predicted_n) / rising,
                                         0.0), MAX_LEARNT_LEAD_S)

    def _held(self, held_n: float) -> bool:
        """HELD: whether the held force ``held_n`` (averaged) lost force for real, so that it
        must be closed again (module docstring). Noise does not: the average must stay beyond
        the exit threshold ``(1 + hold_exit_margin_fraction) band`` below F* for
        ``hold_exit_s``. Drift does not: the fall must be a band within ``hold_fall_window_s``,
        unless the force reads ``hold_drift_limit_bands`` bands low."""
        cfg = self.config
        target, band = self.target_n, self.hold_band()
        now = self._time_s
        history = self._held_history
        # The held average once per tenth of the fall window is enough to find its peak.
        if not history or now - history[-1][0] >= 0.1 * cfg.hold_fall_window_s:
            history.append((now, held_n))
        while len(history) > 1 and now - history[0][0] > cfg.hold_fall_window_s:
            history.popleft()
        if held_n >= target - (1.0 + cfg.hold_exit_margin_fraction) * band:
            self._low_since_s = None
            return False
        if self._low_since_s is None:
            self._low_since_s = now
        if now - self._low_since_s < cfg.hold_exit_s:
            return False
        fell_n = max(force for _, force in history) - held_n
        return fell_n >= band or held_n < target - cfg.hold_drift_limit_bands * band


@dataclass(frozen=True)
class ApproachConfig:
    """Tuning of :class:`ApproachController`.

    position_gain_v_per_m = 8000: the creep loop's stiffness; Coulomb friction (10 N,
        0.55 V) costs a lag of ~70 um behind the moving reference, and the observer's
        ~0.01 mm position noise moves the voltage by only ~0.1 V (a stiffer loop turns that
        noise into speed jitter that doubles the contact speed).
    max_lag_m = 0.3e-3: the reference never runs further ahead than this, which bounds the
        drive the loop can build against an object before contact is detected (2.4 V).
    """

    position_gain_v_per_m: float = 8000.0
    max_lag_m: float = 0.3e-3


class ApproachController:
    """Slow closing towards an object: a position reference moving at the approach speed.

    v_ref = max(v_contact, k (x - w_expected)) with an expected width (exponential slow-down
    towards the expected face), else the search speed. The voltage is the steady-speed
    feed-forward u = c2 v / c1 (eq. 2.16 at steady state) plus a proportional term on the
    reference, which also overcomes friction; the contact itself is detected by the caller
    from the holding force. Negative voltages close.
    """

    def __init__(self, c1_m_per_v_s2: float, c2_per_s: float, max_voltage_v: float,
                 config: ApproachConfig | None = None) -> None:
        self.c1 = c1_m_per_v_s2
        self.c2 = c2_per_s
        self.max_voltage_v = max_voltage_v
        self.config = config or ApproachConfig()
        self.reference_m: float | None = None

    def start(self, opening_m: float) -> None:
        self.reference_m = opening_m

    def speed_m_per_s(self, opening_m: float, expected_width_m: float | None,
                      contact_speed_m_per_s: float, search_speed_m_per_s: float,
                      gain_per_s: float) -> float:
        """Closing speed (>= 0) the reference moves at."""
        if expected_width_m is None:
            return search_speed_m_per_s
        return max(contact_speed_m_per_s, gain_per_s * (opening_m - expected_width_m))

    def step(self, opening_m: float, speed_m_per_s: float, dt_s: float) -> float:
        """Voltage that closes at ``speed_m_per_s`` from the estimated opening."""
        if self.reference_m is None:
            self.reference_m = opening_m
        cfg = self.config
        self.reference_m -= speed_m_per_s * dt_s
        self.reference_m = max(self.reference_m, opening_m - cfg.max_lag_m)
        voltage = (-self.c2 * speed_m_per_s / self.c1
                   + cfg.position_gain_v_per_m * (self.reference_m - opening_m))
        return min(max(voltage, -self.max_voltage_v), self.max_voltage_v)
