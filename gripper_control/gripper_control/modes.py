"""Modes, configuration, intents and their validation for the hybrid controller (SPEC §4-5).

ROS-free. An intent (set_opening, set_force, stop, a GripperCommand goal) is checked here and
either accepted as an immutable record or refused with a reason a person can act on; the
control loop (:mod:`gripper_control.supervisor`) reads the latest accepted intent.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from enum import IntEnum

from gripper_control.force_control import ForceControlConfig
from gripper_control.time_optimal import PositioningConfig
from gripper_driver.description import StrokeParams
from gripper_estimation.tare import TareConfig


class Mode(IntEnum):
    """Controller modes; the numbers are gripper_msgs/GripperState's constants."""

    IDLE = 0
    POSITIONING = 1
    APPROACHING = 2
    FORCE_CONTROL = 3
    HOLDING = 4
    STOPPED_ON_CONTACT = 5
    FAULT = 6


# SetForce.srv level constants, and the names accepted in Python.
LEVEL_CUSTOM, LEVEL_LOW, LEVEL_MEDIUM, LEVEL_HIGH = 0, 1, 2, 3
LEVEL_NAMES = {'custom': LEVEL_CUSTOM, 'low': LEVEL_LOW, 'medium': LEVEL_MEDIUM, 'high': LEVEL_HIGH}


@dataclass(frozen=True)
class ControllerConfig:
    """Settings of the hybrid controller, with their defaults.

    Forces (N):
      max_force_n = 40: largest holding force an intent may ask for.
      low_force_n, medium_force_n, high_force_n = 5, 12, 25: the report's operator levels.
      contact_force_threshold_n = 3: an unexpected contact during positioning (largest finger
        force, one raw sample) stops the move; above the 1 N a loose object needs to slide
        and 6.8 sigma of the 0.44 N per-sample noise of eq. 4.45.
      approach_contact_threshold_n = 2: contact detection while approaching (raw sample), at
        most half the target force.
    Approach (m, m/s):
      approach_gap_m = 3.1e-3: with an expected width, travel time-optimally to width + gap.
        The gap is what the fingers can cover when the controller stalls at full speed and
        only a watchdog stops them: 8.86 mm/s x 0.25 s (the board's watchdog, the later of it
        and the driver's 0.2 s command timeout) + the 0.81 mm coast at 0 V (v / c2, eq. 2.16:
        a watchdog gives 0 V, not the braking -U) = 3.02 mm. A 1 kHz soak on a
        loaded 2-core machine saw controller stalls of 190 ms; with a 1 mm gap one such stall
        during the travel met the object at 4.3 mm/s (over 100 N on the closed-loop model).
      approach_gain_per_s = 2: approach speed k (opening - expected width - margin) above
        the contact speed, so the fingers slow down exponentially towards the expected face.
        k T <= 0.5 for the 0.25 s a watchdog may take to stop a stalled controller: in such a
        stall the fingers cover at most half the remaining distance. With k = 4 (k T = 1) the
        closed loop with 0-20 ms latency and stalls met a 1e6 N/m object at 2.4 mm/s (56 N
        for a 12 N target); a 1 kHz soak on a loaded 2-core machine saw up to 300 N.
      approach_margin_m = 0.06e-3: the slow-down aims this far short of the expected face, so
        the fingers are at contact speed before they can touch despite the potentiometer's
        +/-0.035 mm quantisation.
      contact_speed_m_per_s = 0.05e-3, contact_speed_per_n_m_per_s = 0.004e-3: the speed
        at which the fingers meet an object of known width, min(0.05 mm/s, 0.004 mm/s per N
        of target): the impact adds about v sqrt(k M) (3 N at 0.02 mm/s on 5e6 N/m), so a
        small target force needs a slower contact.
      search_speed_m_per_s = 0.5e-3: the safe closing speed without an expected width.
      contact_hold_off_s = 0.05: 0 V for this long after contact, then the force loop
        resumes from the approach's drive.
      free_travel_m = 1e-3: in the force loop, fingers that close this far past the opening
        where contact was detected with less than half the target force did not touch (a
        noise peak, a drifted zero) or lost the object: back to the approach, which meets it
        at contact speed. Without it the loop's rising drive met the object at speed (a
        2 ms force peak of 6 N at 44 mm held 115 N on a 30 mm object). An object of 1e6 N/m
        reaches 12 N within 12 um, one of 1e4 N/m (the softest the simulator takes) 6 N
        within 0.6 mm.
      regrasp_voltage_v = 2, regrasp_max_gap_m = 2e-3, regrasp_timeout_s = 2: a re-grasp
        (ForceRegulator) opens at this constant voltage (0.74 mm/s steady, never braking
        towards the object) until the contact force reads below half the contact threshold,
        then closes at contact speed; fingers still loaded after opening max_gap or after
        the timeout stop there (stalled).
    Supervision (s, m):
      stall_window_s = 0.5, stall_progress_m = 0.1e-3: a move that makes less progress
        than this over the window while driving is stalled (position, not noisy velocity).
      move_timeout_factor = 2, move_timeout_margin_s = 1: a move times out after
        factor * T* + margin.
      grasp_timeout_s = 30: from set_force to holding.
      stale_timeout_s = 0.5: no new sample for this long -> FAULT (250 samples at 500 Hz;
        Python processes on a loaded 2-core machine see gaps of a few hundred ms; the driver
        zeroes the motor on its own after 0.2 s without commands or sensor data).
      fault_recovery_s = 0.5: healthy fresh data for this long leaves FAULT for IDLE.
    Force zero (N):
      force_zero: time constant 5 s, at most 0.1 N/s, after 0.5 s free: the fingers' force
        zeros follow the gauges' drift (report §4.2) while no finger touches and no grasp is
        under way, as the estimator's gauge zeros do (gripper_estimation.tare). The gauges
        drift ~0.03 N/sqrt(s) per finger (0.76 N RMS after 10 min): untracked, the held force
        is off by that much, and a zero 1-2 N high lets a noise peak pass for a contact far
        from the object (a 1 kHz soak: "contact at 0.0444 m" on a 30 mm object; the force
        loop then drove the fingers into it, 116 N).
    """

    max_force_n: float = 40.0
    low_force_n: float = 5.0
    medium_force_n: float = 12.0
    high_force_n: float = 25.0
    contact_force_threshold_n: float = 3.0
    approach_contact_threshold_n: float = 2.0
    approach_gap_m: float = 3.1e-3
    approach_gain_per_s: float = 2.0
    approach_margin_m: float = 0.06e-3
    contact_speed_m_per_s: float = 0.05e-3
    contact_speed_per_n_m_per_s: float = 0.004e-3
    search_speed_m_per_s: float = 0.5e-3
    contact_hold_off_s: float = 0.05
    free_travel_m: float = 1e-3
    regrasp_voltage_v: float = 2.0
    regrasp_max_gap_m: float = 2e-3
    regrasp_timeout_s: float = 2.0
    stall_window_s: float = 0.5
    stall_progress_m: float = 0.1e-3
    move_timeout_factor: float = 2.0
    move_timeout_margin_s: float = 1.0
    grasp_timeout_s: float = 30.0
    stale_timeout_s: float = 0.5
    fault_recovery_s: float = 0.5
    positioning: PositioningConfig = field(default_factory=PositioningConfig)
    force: ForceControlConfig = field(default_factory=ForceControlConfig)
    force_zero: TareConfig = field(default_factory=lambda: TareConfig(
        drift_time_constant_s=5.0, drift_max_rate_per_s=0.1, holdoff_s=0.5))

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'ControllerConfig.{f.name} must be finite and >= 0, '
                                 f'got {value}')
        for name in ('low_force_n', 'medium_force_n', 'high_force_n'):
            if not 0.0 < getattr(self, name) <= self.max_force_n:
                raise ValueError(f'ControllerConfig.{name}={getattr(self, name)} must be in '
                                 f'(0, max_force_n={self.max_force_n}]')

    def contact_speed_for_m_per_s(self, target_n: float) -> float:
        """Contact speed for a target force (see contact_speed_per_n_m_per_s)."""
        return min(self.contact_speed_m_per_s, self.contact_speed_per_n_m_per_s * target_n)

    def level_force_n(self, level: int) -> float:
        return {LEVEL_LOW: self.low_force_n, LEVEL_MEDIUM: self.medium_force_n,
                LEVEL_HIGH: self.high_force_n}[level]


@dataclass(frozen=True)
class OpeningIntent:
    """Move to an opening; with ``max_force_n`` (a GripperCommand goal) a contact on the way
    is held at that force instead of stopping at zero voltage."""

    opening_m: float
    max_force_n: float | None = None


@dataclass(frozen=True)
class ForceIntent:
    """Close until contact, then regulate the holding force."""

    force_n: float
    expected_width_m: float | None = None


@dataclass(frozen=True)
class StopIntent:
    """Stop moving and hold with zero voltage."""


Intent = OpeningIntent | ForceIntent | StopIntent


@dataclass(frozen=True)
class Reply:
    """Answer to an intent: accepted or refused, with a reason (STYLE: replies carry one)."""

    success: bool
    message: str


def _finite(name: str, value: float) -> str | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f'{name} must be a number, got {value!r}'
    if not math.isfinite(value):
        return f'{name} must be finite, got {value}'
    return None


def check_opening(opening_m: float, stroke: StrokeParams) -> str | None:
    """Why ``opening_m`` is not a valid target, or None."""
    reason = _finite('opening', opening_m)
    if reason:
        return reason
    if not stroke.contains(opening_m):
        return (f'opening {opening_m:.4g} m is outside the stroke '
                f'{stroke.min_opening_m:.4g}-{stroke.max_opening_m:.4g} m')
    return None


def check_force(force_n: float, config: ControllerConfig) -> str | None:
    """Why ``force_n`` is not a valid holding-force target, or None (0 < F <= max_force_n)."""
    reason = _finite('force', force_n)
    if reason:
        return reason
    if not 0.0 < force_n <= config.max_force_n:
        return (f'force {force_n:.4g} N is outside (0, {config.max_force_n:.4g}] N '
                '(max_force_n)')
    return None


def resolve_level(level: int | str | None, force_n: float | None,
                  config: ControllerConfig) -> tuple[float | None, str | None]:
    """(force, None) for a level or a custom force, or (None, reason)."""
    if isinstance(level, str):
        if level.lower() not in LEVEL_NAMES:
            return None, (f'unknown level {level!r}; allowed: '
                          + ', '.join(LEVEL_NAMES))
        level = LEVEL_NAMES[level.lower()]
    if level is None or level == LEVEL_CUSTOM:
        if force_n is None:
            return None, 'a custom force needs a force value in N'
        reason = check_force(force_n, config)
        return (None, reason) if reason else (float(force_n), None)
    if isinstance(level, bool) or not isinstance(level, int) or level not in (
            LEVEL_LOW, LEVEL_MEDIUM, LEVEL_HIGH):
        return None, (f'unknown level {level!r}; allowed: 0 (custom), 1 (low, '
                      f'{config.low_force_n:g} N), 2 (medium, {config.medium_force_n:g} N), '
                      f'3 (high, {config.high_force_n:g} N)')
    return config.level_force_n(level), None


def validate_opening_intent(opening_m: float, max_force_n: float | None, stroke: StrokeParams,
                            config: ControllerConfig) -> tuple[OpeningIntent | None, str | None]:
    """Check a set_opening request or a GripperCommand goal (max_force 0 = max_force_n)."""
    reason = check_opening(opening_m, stroke)
    if reason:
        return None, reason
    if max_force_n is not None:
        reason = _finite('max_force', max_force_n)
        if reason:
            return None, reason
        if max_force_n == 0.0:
            max_force_n = config.max_force_n
        reason = check_force(max_force_n, config)
        if reason:
            return None, reason.replace('force', 'max_force', 1)
    max_force = None if max_force_n is None else float(max_force_n)
    return OpeningIntent(float(opening_m), max_force), None


def validate_force_intent(force_n: float | None, level: int | str | None,
                          expected_width_m: float | None, stroke: StrokeParams,
                          config: ControllerConfig) -> tuple[ForceIntent | None, str | None]:
    """Check a set_force request (expected width 0 or None = unknown)."""
    force, reason = resolve_level(level, force_n, config)
    if reason:
        return None, reason
    if expected_width_m is not None:
        reason = _finite('expected_width', expected_width_m)
        if reason:
            return None, reason
        if expected_width_m == 0.0:
            expected_width_m = None
        elif not stroke.contains(expected_width_m):
            return None, (f'expected_width {expected_width_m:.4g} m is outside the stroke '
                          f'{stroke.min_opening_m:.4g}-{stroke.max_opening_m:.4g} m '
                          '(0 = unknown)')
    return ForceIntent(force, expected_width_m), None
