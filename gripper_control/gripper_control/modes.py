"""Modes, configuration, intents and their validation for the hybrid controller (SPEC §4-5).

ROS-free. An intent (set_opening, set_force, stop, a GripperCommand goal) is checked here and
either accepted as an immutable record or refused with a :class:`Refusal` code and a reason a
person can act on, sent as ``"<code>: <text>"`` (:func:`refusal_code` reads the code back); the
control loop (:mod:`gripper_control.supervisor`) reads the latest accepted intent. FAULT details
start with a :class:`Fault` code the same way.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, fields, replace
from enum import IntEnum

from gripper_common.reasons import coded, parse_coded
from gripper_control.config_fields import param, parameter_specs
from gripper_control.force_control import ForceControlConfig
from gripper_control.slip_reflex import (
    REFLEX_OFF,
    REFLEX_ON,
    REFLEX_PARAMETER,
    SlipReflexConfig,
)
from gripper_control.time_optimal import PositioningConfig
from gripper_description.description import ParameterSpec, StrokeParams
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
    IDENTIFYING = 7


# SetForce.srv level constants, and the names accepted in Python.
LEVEL_CUSTOM, LEVEL_LOW, LEVEL_MEDIUM, LEVEL_HIGH = 0, 1, 2, 3
LEVEL_NAMES = {'custom': LEVEL_CUSTOM, 'low': LEVEL_LOW, 'medium': LEVEL_MEDIUM, 'high': LEVEL_HIGH}


@dataclass(frozen=True)
class ControllerConfig:
    """Settings of the hybrid controller: each field's default, range and one-line description
    (the controller node's ROS parameters, :mod:`gripper_control.config_fields`). The measured
    incidents and derivations behind the numbers: docs/controller-parameters.md."""

    # Forces (docs/controller-parameters.md#forces).
    max_force_n: float = param(40.0, 0.1, 400.0, 'largest holding force an intent may ask for, '
                               'N')
    low_force_n: float = param(5.0, 0.1, 400.0, 'force of SetForce level LOW, N')
    medium_force_n: float = param(12.0, 0.1, 400.0, 'force of SetForce level MEDIUM, N')
    high_force_n: float = param(25.0, 0.1, 400.0, 'force of SetForce level HIGH, N')
    contact_force_threshold_n: float = param(
        3.0, 0.1, 400.0, 'a contact force above this (largest finger, one sample) stops a '
        'closing move (STOPPED_ON_CONTACT), N')
    approach_contact_threshold_n: float = param(
        2.0, 0.1, 400.0, 'contact detection while approaching (largest finger, one sample), at '
        'most half the target force, N')
    # Approach (docs/controller-parameters.md#approach).
    approach_gap_m: float = param(3.1e-3, 0.0, 0.07, 'with an expected width (or a closing '
                                  "goal's position), travel time-optimally to that width plus "
                                  'this gap, then close slowly, m')
    approach_gain_per_s: float = param(
        2.0, 0.0, 50.0, 'approach speed k (opening - expected width - margin) above the '
        'contact speed: the exponential slow-down, 1/s')
    approach_margin_m: float = param(0.06e-3, 0.0, 5.0e-3, 'the slow-down aims this far short '
                                     'of the expected face, m')
    contact_speed_m_per_s: float = param(
        0.05e-3, 1.0e-6, 0.01, 'largest speed at which the fingers meet an object of known '
        'width, m/s')
    contact_speed_per_n_m_per_s: float = param(
        0.004e-3, 1.0e-7, 1.0e-3, 'contact speed per newton of target force (the smaller of '
        'this and contact_speed_m_per_s applies), m/s per N')
    search_speed_m_per_s: float = param(0.5e-3, 1.0e-5, 0.01, 'cap on the closing speed of '
                                        'set_force without an expected width, m/s')
    search_stiffness_n_per_m: float = param(
        5.0e6, 1.0e3, 1.0e9, 'the stiffest object a set_force without an expected width must '
        'meet within search_overshoot_fraction: sets the search speed, N/m')
    search_overshoot_fraction: float = param(
        0.1, 0.01, 1.0, 'the impact a search may add above the target force, as a share of it')
    search_speed_margin: float = param(
        1.0, 0.05, 1.0, 'share of the impact-limited speed the search uses (1: the speed at '
        'which the undamped impact alone would reach the limit)')
    contact_hold_off_s: float = param(0.05, 0.0, 1.0, '0 V for this long after a contact, then '
                                      'the force loop resumes from the approach\'s drive, s')
    free_travel_m: float = param(
        1e-3, 0.0, 0.07, 'fingers that close this far past the detected contact with under '
        'half the target force go back to the approach, m')
    # Re-grasp (docs/controller-parameters.md#re-grasp).
    regrasp_voltage_v: float = param(2.0, 0.1, 24.0, 'constant opening voltage of a re-grasp '
                                     'until the fingers are free, V')
    regrasp_max_gap_m: float = param(2e-3, 0.0, 0.07, 'a re-grasp still loaded after opening '
                                     'this far stops there (stalled), m')
    regrasp_timeout_s: float = param(2.0, 0.01, 60.0, 'a re-grasp still loaded after this long '
                                     'stops there (stalled), s')
    # Supervision (docs/controller-parameters.md#supervision).
    stall_window_s: float = param(0.5, 0.01, 10.0, 'a driven move with less than '
                                  'stall_progress_m progress over this window is stalled, s')
    stall_progress_m: float = param(0.1e-3, 0.0, 0.01, 'least progress over stall_window_s of '
                                    'a move that is not stalled, m')
    move_timeout_factor: float = param(2.0, 1.0, 100.0, 'a move times out after '
                                       'move_timeout_factor T* + move_timeout_margin_s')
    move_timeout_margin_s: float = param(1.0, 0.0, 60.0, 'margin added to the move timeout, s')
    grasp_timeout_s: float = param(30.0, 0.1, 3600.0, 'longest time from set_force to '
                                   'HOLDING, s')
    stale_timeout_s: float = param(0.5, 0.01, 10.0, 'no new sample for this long -> FAULT '
                                   '(stale_data), s')
    fault_recovery_s: float = param(0.5, 0.0, 60.0, 'fresh, fault-free data for this long '
                                    'leaves FAULT for IDLE, s')
    # Sections: ROS parameters positioning.*, force.* and slip_reflex.*; the force zero is not
    # a parameter (docs/controller-parameters.md#force-zero).
    positioning: PositioningConfig = field(default_factory=PositioningConfig)
    force: ForceControlConfig = field(default_factory=ForceControlConfig)
    slip_reflex: SlipReflexConfig = field(default_factory=SlipReflexConfig)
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

    def search_speed_for_m_per_s(self, target_n: float, reflected_mass_kg: float) -> float:
        """Closing speed of a set_force without an expected width, from the plant model.

        The fingers meet the unknown object with the motor's reflected mass M behind them
        (SPEC §3: the rotor through the screw, 4473 kg); stopped at the contact threshold F_c,
        a spring of stiffness k then takes the rest of the mass's energy, so the force peaks
        at F = sqrt(F_c^2 + k M v^2). Held to (1 + theta) F* at the stiffest object k_max:
        ``v = margin sqrt(((1 + theta) F*)^2 - F_c^2) / sqrt(k_max M)``, at most
        ``search_speed_m_per_s``. At the defaults (k_max 5e6 N/m, theta 0.1, margin 1) that
        is 34 um/s for 5 N, 87 um/s for 12 N and 183 um/s for 25 N. The bound counts neither
        the motor's electrical damping nor the screw's friction, which take part of the
        energy: measured on bench_force's cases with the margin patched to 2 (a diagnostic,
        beyond this parameter's range), twice these speeds met the goals at 5 and 12 N but
        crossed the 25 N band five times on the stiffest object."""
        peak_n = (1.0 + self.search_overshoot_fraction) * target_n
        contact_n = min(self.approach_contact_threshold_n, 0.5 * target_n)
        impact_n = math.sqrt(max(peak_n ** 2 - contact_n ** 2, 0.0))
        speed = self.search_speed_margin * impact_n / math.sqrt(
            self.search_stiffness_n_per_m * reflected_mass_kg)
        return min(speed, self.search_speed_m_per_s)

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
    """Close until contact, then regulate the holding force; with ``slip_reflex``, grip
    harder while slip is reported on the held object (:mod:`gripper_control.slip_reflex`)."""

    force_n: float
    expected_width_m: float | None = None
    slip_reflex: bool = False


@dataclass(frozen=True)
class StopIntent:
    """Stop moving and hold with zero voltage."""


Intent = OpeningIntent | ForceIntent | StopIntent


class Refusal(enum.StrEnum):
    """Why an intent is refused: the code a refusal's message starts with (STYLE: reasons as
    codes; the service responses carry it as ``"<code>: <text>"``, :func:`refusal_code`)."""

    NOT_A_NUMBER = 'not_a_number'           # a value that is no number at all ('3 cm')
    NOT_FINITE = 'not_finite'               # NaN or infinite
    OUT_OF_STROKE = 'out_of_stroke'         # an opening or expected width outside the stroke
    FORCE_OUT_OF_RANGE = 'force_out_of_range'   # a force or max_force outside (0, max_force_n]
    BAD_LEVEL = 'bad_level'                 # a SetForce level that is none of 0-3
    BAD_SLIP_REFLEX = 'bad_slip_reflex'     # a SetForce slip_reflex that is none of 0-2
    MISSING_FORCE = 'missing_force'         # a custom level without a force value
    IN_FAULT = 'in_fault'                   # the controller is in FAULT
    NO_SENSOR_DATA = 'no_sensor_data'       # the node has not received a sample yet
    WRONG_JOINT = 'wrong_joint'             # a joint command naming another joint than ours
    BAD_COMMAND_SIZE = 'bad_command_size'   # a joint command's arrays of the wrong lengths
    BUSY = 'busy'                           # identify while a move or a grasp runs
    IN_CONTACT = 'in_contact'               # identify with a force on the fingers
    NOT_IN_CONTACT = 'not_in_contact'       # identify_blocked without a held object
    IMPLAUSIBLE_MODEL = 'implausible_model'  # an identified model far from the description
    TOO_LITTLE_STROKE = 'too_little_stroke'  # identify without the stroke the plan needs


class Fault(enum.StrEnum):
    """Why the controller is in FAULT: the code its detail (GripperState.detail) starts with."""

    STALE_DATA = 'stale_data'               # no new sample for stale_timeout_s
    SENSOR_FAULT = 'sensor_fault'           # the sample is flagged faulty (driver, stamps)
    INVALID_MEASUREMENT = 'invalid_measurement'     # a NaN or infinite value in the sample


def refusal_code(message: str) -> str:
    """The code a reply's message or a FAULT detail starts with (a :class:`Refusal` or
    :class:`Fault` value), or '' when it starts with none (an accepted reply's message).

    >>> refusal_code('out_of_stroke: opening 0.2 m is outside the stroke 0.0038-0.0744 m')
    'out_of_stroke'
    """
    code, _ = parse_coded(message, Refusal, Fault)
    return '' if code is None else code.value


@dataclass(frozen=True)
class Reply:
    """Answer to an intent: accepted, or refused with a code and a reason (STYLE: replies carry
    one). A refusal's ``message`` is ``"<code>: <text>"``, what the service responses send."""

    success: bool
    message: str
    code: Refusal | None = None

    def __post_init__(self) -> None:
        if self.success != (self.code is None):
            raise ValueError('a refusal needs a code, an accepted reply has none')

    @classmethod
    def accepted(cls, message: str) -> Reply:
        return cls(success=True, message=message)

    @classmethod
    def refused(cls, code: Refusal, text: str) -> Reply:
        return cls(success=False, message=coded(code, text), code=code)


def _finite(name: str, value: float) -> Reply | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return Reply.refused(Refusal.NOT_A_NUMBER, f'{name} must be a number, got {value!r}')
    if not math.isfinite(value):
        return Reply.refused(Refusal.NOT_FINITE, f'{name} must be finite, got {value}')
    return None


def check_opening(opening_m: float, stroke: StrokeParams) -> Reply | None:
    """The refusal of ``opening_m`` as a target, or None."""
    refusal = _finite('opening', opening_m)
    if refusal:
        return refusal
    if not stroke.contains(opening_m):
        return Reply.refused(Refusal.OUT_OF_STROKE,
                             f'opening {opening_m:.4g} m is outside the stroke '
                             f'{stroke.min_opening_m:.4g}-{stroke.max_opening_m:.4g} m')
    return None


def check_force(force_n: float, config: ControllerConfig, name: str = 'force') -> Reply | None:
    """The refusal of ``force_n`` as a holding-force target (0 < F <= max_force_n), or None."""
    refusal = _finite(name, force_n)
    if refusal:
        return refusal
    if not 0.0 < force_n <= config.max_force_n:
        return Reply.refused(Refusal.FORCE_OUT_OF_RANGE,
                             f'{name} {force_n:.4g} N is outside (0, {config.max_force_n:.4g}] N '
                             '(max_force_n)')
    return None


def resolve_level(level: int | str | None, force_n: float | None,
                  config: ControllerConfig) -> tuple[float | None, Reply | None]:
    """(force, None) for a level or a custom force, or (None, refusal)."""
    if isinstance(level, str):
        if level.lower() not in LEVEL_NAMES:
            return None, Reply.refused(Refusal.BAD_LEVEL, f'unknown level {level!r}; allowed: '
                                       + ', '.join(LEVEL_NAMES))
        level = LEVEL_NAMES[level.lower()]
    if level is None or level == LEVEL_CUSTOM:
        if force_n is None:
            return None, Reply.refused(Refusal.MISSING_FORCE,
                                       'a custom force needs a force value in N')
        refusal = check_force(force_n, config)
        return (None, refusal) if refusal else (float(force_n), None)
    if isinstance(level, bool) or not isinstance(level, int) or level not in (
            LEVEL_LOW, LEVEL_MEDIUM, LEVEL_HIGH):
        return None, Reply.refused(
            Refusal.BAD_LEVEL, f'unknown level {level!r}; allowed: 0 (custom), 1 (low, '
            f'{config.low_force_n:g} N), 2 (medium, {config.medium_force_n:g} N), '
            f'3 (high, {config.high_force_n:g} N)')
    return config.level_force_n(level), None


def validate_opening_intent(opening_m: float, max_force_n: float | None, stroke: StrokeParams,
                            config: ControllerConfig
                            ) -> tuple[OpeningIntent | None, Reply | None]:
    """Check a set_opening request or a GripperCommand goal (max_force 0 = max_force_n):
    (intent, None) or (None, refusal)."""
    refusal = check_opening(opening_m, stroke)
    if refusal:
        return None, refusal
    if max_force_n is not None:
        refusal = _finite('max_force', max_force_n)
        if refusal:
            return None, refusal
        if max_force_n == 0.0:
            max_force_n = config.max_force_n
        refusal = check_force(max_force_n, config, 'max_force')
        if refusal:
            return None, refusal
    max_force = None if max_force_n is None else float(max_force_n)
    return OpeningIntent(float(opening_m), max_force), None


@dataclass(frozen=True)
class JointCommand:
    """A control_msgs/ParallelGripperCommand goal read as the gripper's command: the opening
    (m) and the force limit (N, 0 = max_force_n)."""

    opening_m: float
    max_force_n: float


def read_joint_command(names: list[str], positions: list[float], velocities: list[float],
                       efforts: list[float], joint_name: str
                       ) -> tuple[JointCommand | None, Reply | None]:
    """Read a ParallelGripperCommand goal (a sensor_msgs/JointState) for the one joint
    ``joint_name`` (the name joint_states publishes): exactly that name, one position (the
    opening, m), velocity empty or one value (not used: the move is time-optimal), effort empty
    (max_force_n) or one value (the force limit, N). (command, None) or (None, refusal); the
    values themselves are checked by :func:`validate_opening_intent`."""
    names = list(names)
    if names != [joint_name]:
        if len(names) == 1:
            return None, Reply.refused(
                Refusal.WRONG_JOINT, f'the command is for joint {names[0]!r}; this gripper\'s '
                f'one joint is {joint_name!r} (as on joint_states)')
        return None, Reply.refused(
            Refusal.BAD_COMMAND_SIZE, f'the command names {len(names)} joints {names}; this '
            f'gripper has one, {joint_name!r} (as on joint_states)')
    sizes = {'position': (len(positions), (1,)), 'velocity': (len(velocities), (0, 1)),
             'effort': (len(efforts), (0, 1))}
    for field_name, (size, allowed) in sizes.items():
        if size not in allowed:
            expected = ' or '.join(str(n) for n in allowed)
            return None, Reply.refused(
                Refusal.BAD_COMMAND_SIZE, f'{field_name} has {size} values; one joint takes '
                f'{expected}')
    max_force_n = float(efforts[0]) if len(efforts) else 0.0
    return JointCommand(float(positions[0]), max_force_n), None


def validate_force_intent(force_n: float | None, level: int | str | None,
                          expected_width_m: float | None, stroke: StrokeParams,
                          config: ControllerConfig, slip_reflex: int | None = None
                          ) -> tuple[ForceIntent | None, Reply | None]:
    """Check a set_force request (expected width 0 or None = unknown; slip_reflex one of
    SetForce's REFLEX_* constants, None or REFLEX_PARAMETER = the parameter
    ``slip_reflex.enabled``): (intent, None) or (None, refusal)."""
    force, refusal = resolve_level(level, force_n, config)
    if refusal:
        return None, refusal
    choice = REFLEX_PARAMETER if slip_reflex is None else slip_reflex
    if isinstance(choice, bool) or not isinstance(choice, int) or \
            choice not in (REFLEX_PARAMETER, REFLEX_ON, REFLEX_OFF):
        return None, Reply.refused(
            Refusal.BAD_SLIP_REFLEX, f'slip_reflex {choice!r} is none of {REFLEX_PARAMETER} '
            f'(the parameter slip_reflex.enabled), {REFLEX_ON} (on), {REFLEX_OFF} (off)')
    reflex = config.slip_reflex.enabled if choice == REFLEX_PARAMETER else choice == REFLEX_ON
    if expected_width_m is not None:
        refusal = _finite('expected_width', expected_width_m)
        if refusal:
            return None, refusal
        if expected_width_m == 0.0:
            expected_width_m = None
        elif not stroke.contains(expected_width_m):
            return None, Reply.refused(
                Refusal.OUT_OF_STROKE, f'expected_width {expected_width_m:.4g} m is outside the '
                f'stroke {stroke.min_opening_m:.4g}-{stroke.max_opening_m:.4g} m (0 = unknown)')
    return ForceIntent(force, expected_width_m, reflex), None


def controller_parameter_specs() -> list[ParameterSpec]:
    """The ROS parameters of the controller's configuration: ControllerConfig's fields, then
    ``positioning.*``, ``force.*`` and ``slip_reflex.*`` (every one read-only, with its range
    and description)."""
    return (parameter_specs(ControllerConfig)
            + parameter_specs(PositioningConfig, 'positioning.')
            + parameter_specs(ForceControlConfig, 'force.')
            + parameter_specs(SlipReflexConfig, 'slip_reflex.'))


def controller_config(values: dict) -> ControllerConfig:
    """The controller's configuration from declared parameter values (names as in
    :func:`controller_parameter_specs`; a name left out keeps its default)."""
    def section(config_class, prefix: str):
        return config_class(**{f.name: values[f'{prefix}{f.name}']
                               for f in fields(config_class)
                               if f'{prefix}{f.name}' in values})
    return replace(section(ControllerConfig, ''),
                   positioning=section(PositioningConfig, 'positioning.'),
                   force=section(ForceControlConfig, 'force.'),
                   slip_reflex=section(SlipReflexConfig, 'slip_reflex.'))
