"""Holding-force regulation once the fingers touch (SPEC §5, report §4.3).

ROS-free. With the fingers blocked (v = 0) the plant is first order,
``F_m(s)/e_a(s) = mu rho K k_i / (L_a s + R_a)`` (eq. 2.15; 18.07 N/V static), and the screw
is self-locking: the held force stays when the voltage is removed, and it only grows while the
motor force exceeds the load plus friction. The regulator therefore

- commands a motor force ("drive") F_d, voltage ``u = -F_d / G_b`` (negative closes), with a
  feed-forward start at the drive the approach already had, so the voltage is continuous;
- raises F_d by integral feedback on the holding-force error, ``dF_d/dt = kappa (F* - F)``,
  limited to ``max_drive_rate_n_per_s``; the rate falls as the force nears the target, so
  the contact's mass-spring (reflected mass M ~ 4473 kg) is never kicked;
- stops at once (0 V) when the force enters the dead band: the screw holds it, and the
  strain gauges' slow release cannot excite the loop (report §4.3's dead band);
- re-engages only when the force leaves a wider band (hysteresis), and if the force is too
  high, opens with a slowly rising drive until it is back inside the band.

The feed-forward target F*/G_b is the voltage the motor needs at stall; friction of the screw
(the report's "disturbance") is overcome by the integral term.
"""
from __future__ import annotations

import collections
from dataclasses import dataclass


@dataclass(frozen=True)
class ForceControlConfig:
    """Tuning of :class:`ForceRegulator` (defaults documented per field).

    dead_band_n = 0.12, dead_band_fraction = 0.012: half-width of the dead band,
        max(dead_band_n, fraction * F*) (0.12 N at 5 N, 0.3 N at 25 N); inside it, 0 V.
    stop_margin_fraction = 0.5: the regulator stops when the force is this share of the
        band short of the target, leaving room for the gauge filter's lag.
    stop_lead_s = 0.015, slope_window_s = 0.08: the stop test uses the force predicted
        ``stop_lead_s`` ahead from its rise over the last ``slope_window_s`` - the gauge
        filter's lag plus the time the fingers need to stop once the voltage is cut (on a
        soft object the force still rises at several N/s when the band is reached).
    rearm_factor = 2: a held force is corrected again only when the error exceeds this
        many dead bands (hysteresis: no chatter at the band edge from noise); the correction
        restarts the drive at the held force plus the friction learnt at the last stop.
    hold_average_s = 0.3: while holding, the re-arm test uses the force averaged over this
        time constant, so the gauges' noise does not trigger corrections.
    integral_gain_per_s = 3: kappa of dF_d/dt = kappa (F* - F).
    max_drive_rate_n_per_s = 30: cap on dF_d/dt.
    release_enabled = False: open to shed a force above the band. Off by default: the
        opening motor first crosses the 50 um gear backlash with the fingers locked, then drags
        them open abruptly, and the gauges' slow release hides the drop, so shedding force
        overshoots and cycles. A force above the band is held and reported instead.
    release_rate_n_per_s = 5: rise rate of the opening drive when releasing.
    """

    dead_band_n: float = 0.12
    dead_band_fraction: float = 0.012
    stop_margin_fraction: float = 0.5
    stop_lead_s: float = 0.015
    slope_window_s: float = 0.08
    rearm_factor: float = 2.0
    hold_average_s: float = 0.3
    integral_gain_per_s: float = 3.0
    max_drive_rate_n_per_s: float = 30.0
    release_enabled: bool = False
    release_rate_n_per_s: float = 5.0


@dataclass(frozen=True)
class ForceOutput:
    voltage_v: float
    in_band: bool
    detail: str


class ForceRegulator:
    """Integral force loop with a dead band and zero-voltage holding (see module docstring)."""

    def __init__(self, blocked_force_n_per_v: float, max_voltage_v: float,
                 config: ForceControlConfig | None = None) -> None:
        self.gain_n_per_v = blocked_force_n_per_v
        self.max_voltage_v = max_voltage_v
        self.config = config or ForceControlConfig()
        self.target_n: float | None = None
        self.reset()

    def reset(self) -> None:
        self._held_n: float | None = None
        self.friction_n = 0.0
        self._time_s = 0.0
        self._history: collections.deque[tuple[float, float]] = collections.deque()
        self.hold_off_s = 0.0
        self.drive_n = 0.0
        self.release_n = 0.0
        self.holding = False

    def band_n(self, target_n: float | None = None) -> float:
        """Half-width of the dead band at ``target_n`` (default the current target)."""
        target = self.target_n if target_n is None else target_n
        cfg = self.config
        return max(cfg.dead_band_n, cfg.dead_band_fraction * (target or 0.0))

    def start(self, target_n: float, drive_n: float = 0.0, hold_off_s: float = 0.0) -> None:
        """Begin regulating ``target_n`` from a closing drive ``drive_n`` (continuity), after
        ``hold_off_s`` at 0 V (at contact: friction and the locking screw absorb the impact
        before the drive resumes where the approach left it, just above friction)."""
        self.target_n = target_n
        self.drive_n = max(drive_n, 0.0)
        self.release_n = 0.0
        self.holding = False
        self.hold_off_s = hold_off_s

    def step(self, force_n: float, dt_s: float) -> ForceOutput:
        """Voltage for the measured holding force ``force_n`` (filtered, N)."""
        if self.target_n is None:
            return ForceOutput(0.0, False, 'no force target')
        if self.hold_off_s > 0.0:
            self.hold_off_s -= dt_s
            return ForceOutput(0.0, False, f'contact: letting the impact settle at '
                                           f'{force_n:.2f} N')
        cfg = self.config
        self._time_s += dt_s
        history = self._history
        history.append((self._time_s, force_n))
        while len(history) > 2 and self._time_s - history[1][0] >= cfg.slope_window_s:
            history.popleft()
        span = history[-1][0] - history[0][0]
        rising = max((force_n - history[0][1]) / span, 0.0) if span > 0.0 else 0.0
        target = self.target_n
        band = self.band_n()
        error = target - force_n
        if self.holding:
            # Decide on a slow average: a held force does not change, its noise does.
            keep = dt_s / (cfg.hold_average_s + dt_s)
            self._held_n = force_n if self._held_n is None else \
                self._held_n + keep * (force_n - self._held_n)
            error = target - self._held_n
            if error <= cfg.rearm_factor * band and (
                    error >= -cfg.rearm_factor * band or not cfg.release_enabled):
                return ForceOutput(0.0, True, f'holding {self._held_n:.2f} N '
                                              f'(target {target:.2f} N)')
            self.holding = False
            self._held_n = None
            error = target - force_n
            # The screw moves only above load + friction: re-engage just below where it last
            # moved (held force + the friction learnt at the last stop).
            self.drive_n = (max(force_n, 0.0) + 0.9 * self.friction_n) if error > 0.0 else 0.0
            self.release_n = 0.0
        if error > 0.0:
            if error - cfg.stop_lead_s * rising <= cfg.stop_margin_fraction * band:
                return self._hold(force_n)
            self.release_n = 0.0
            rate = min(cfg.integral_gain_per_s * error, cfg.max_drive_rate_n_per_s)
            self.drive_n += rate * dt_s
            voltage = -self.drive_n / self.gain_n_per_v
        else:
            if -error <= band:
                return self._hold(force_n)
            if not cfg.release_enabled:
                self.holding = True
                self.drive_n = 0.0
                return ForceOutput(0.0, True, f'holding {force_n:.2f} N, above the target '
                                              f'{target:.2f} N + {band:.2f} N (no release)')
            # Too much force: open with a slowly rising drive until back in the band.
            self.drive_n = 0.0
            self.release_n += cfg.release_rate_n_per_s * dt_s
            voltage = self.release_n / self.gain_n_per_v
        voltage = min(max(voltage, -self.max_voltage_v), self.max_voltage_v)
        return ForceOutput(voltage, False,
                           f'regulating {force_n:.2f} N towards {target:.2f} N')

    def _hold(self, force_n: float) -> ForceOutput:
        if self.drive_n > force_n:
            # The drive that was moving the fingers, less the force they made: the friction.
            self.friction_n = self.drive_n - force_n
        self.holding = True
        self._held_n = None
        self.drive_n = 0.0
        self.release_n = 0.0
        return ForceOutput(0.0, True, f'holding {force_n:.2f} N (target {self.target_n:.2f} N)')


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
