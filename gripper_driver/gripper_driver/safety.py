"""The safety between the armature command and the motor. ROS-free.

:class:`CommandGuard` is the only way a voltage reaches a backend. It

- refuses NaN and infinite commands (counted, never applied);
- clamps to +/- ``max_voltage_v`` (at most 24 V, report §2: |e_a| <= U);
- limits the slew rate, so the applied voltage is continuous (report §3.3: the control ramps
  through zero rather than jumping from +U to -U);
- zeroes the voltage at once when no command has arrived for ``command_timeout_s``;
- does not drive further into an end stop;
- outputs zero while a fault is active, and until a new command arrives after it clears.

Why the voltage is what it is, is a :class:`VoltageGate` code. The driver's reasons (this
guard's, and the sensor faults of :mod:`gripper_driver.fault_monitor`) are published as
``"<code>: <text>"``: clients and tests match the code
(:func:`gripper_common.reasons.parse_coded`), people read the text.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from gripper_common.reasons import coded

ABSOLUTE_MAX_VOLTAGE_V = 24.0


class VoltageGate(enum.StrEnum):
    """What decided the voltage of the last :meth:`CommandGuard.update`."""

    NO_COMMAND_YET = 'no_command_yet'
    FAULT = 'fault'
    COMMAND_TIMEOUT = 'command_timeout'
    END_STOP = 'end_stop'
    OK = 'ok'



@dataclass(frozen=True)
class GuardConfig:
    """Limits of the guard; the stroke comes from the gripper description."""

    min_opening_m: float
    max_opening_m: float
    max_voltage_v: float = 24.0
    slew_rate_v_per_s: float = 2400.0
    command_timeout_s: float = 0.2
    end_stop_margin_m: float = 2.0e-4

    def __post_init__(self) -> None:
        if not (0.0 <= self.max_voltage_v <= ABSOLUTE_MAX_VOLTAGE_V):
            raise ValueError(f'max_voltage_v={self.max_voltage_v} must be within 0 to '
                             f'{ABSOLUTE_MAX_VOLTAGE_V} V')
        if not (self.slew_rate_v_per_s > 0.0 and self.command_timeout_s > 0.0):
            raise ValueError('slew_rate_v_per_s and command_timeout_s must be positive')


@dataclass
class GuardCounters:
    accepted: int = 0
    refused_non_finite: int = 0
    clamped: int = 0
    timeouts: int = 0
    end_stop_blocks: int = 0


class CommandGuard:
    """Turns the latest accepted command into the voltage applied this cycle."""

    def __init__(self, config: GuardConfig) -> None:
        self.config = config
        self.counters = GuardCounters()
        self._target_v = 0.0
        self._applied_v = 0.0
        self._last_command_s: float | None = None
        self._last_update_s: float | None = None
        self._lease_end_s: float | None = None   # when the board stops the voltage sent last
        self.timed_out = True
        self.gate = VoltageGate.NO_COMMAND_YET
        self.reason = coded(self.gate, 'no command yet')

    @property
    def applied_voltage_v(self) -> float:
        return self._applied_v

    def command(self, voltage_v: float, now_s: float) -> str | None:
        """Record a commanded voltage; return why it was refused, or None if accepted."""
        if not isinstance(voltage_v, (int, float)) or not math.isfinite(voltage_v):
            self.counters.refused_non_finite += 1
            return f'refused non-finite armature voltage {voltage_v!r}'
        limit = self.config.max_voltage_v
        if abs(voltage_v) > limit:
            self.counters.clamped += 1
            voltage_v = math.copysign(limit, voltage_v)
        self.counters.accepted += 1
        self._target_v = float(voltage_v)
        self._last_command_s = now_s
        self.timed_out = False
        return None

    def lease_s(self, now_s: float) -> float:
        """How much longer the latest command may be applied: what is left of
        ``command_timeout_s`` (0 without a command). Sent with the voltage, so that the board
        stops on time even if this process stalls."""
        if self._last_command_s is None:
            return 0.0
        return max(0.0, self.config.command_timeout_s - (now_s - self._last_command_s))

    def zero(self) -> None:
        """Forget the command and apply zero now (fault, deactivation, shutdown)."""
        self._target_v = 0.0
        self._applied_v = 0.0
        self._last_command_s = None
        self._lease_end_s = None
        self.timed_out = True

    def update(self, now_s: float, opening_m: float | None, fault: bool) -> float:
        """The voltage to apply now, given the measured opening and the fault state."""
        previous_s = self._last_update_s if self._last_update_s is not None else \
            self._last_command_s
        if self._lease_end_s is not None and now_s > self._lease_end_s:
            # A late update: the board zeroed the motor when the lease sent with the last
            # voltage ran out, so the slew starts again from zero, from then.
            self._applied_v = 0.0
            previous_s = max(previous_s, self._lease_end_s)
        dt = 0.0 if previous_s is None else max(0.0, now_s - previous_s)
        self._last_update_s = now_s
        if fault:
            self.zero()
            self._gate(VoltageGate.FAULT, 'zero while a sensor fault is active')
            return 0.0
        if self._last_command_s is None or now_s - self._last_command_s > \
                self.config.command_timeout_s:
            if not self.timed_out:
                self.counters.timeouts += 1
            self.zero()
            self._gate(VoltageGate.COMMAND_TIMEOUT,
                       f'no command for more than {self.config.command_timeout_s} s')
            return 0.0
        target = self._target_v
        if opening_m is not None and self._into_end_stop(target, opening_m):
            self.counters.end_stop_blocks += 1
            target = 0.0
            self._applied_v = 0.0
            self._gate(VoltageGate.END_STOP, 'at an end stop')
            return 0.0
        step = self.config.slew_rate_v_per_s * dt
        self._applied_v += min(max(target - self._applied_v, -step), step)
        limit = self.config.max_voltage_v
        self._applied_v = min(max(self._applied_v, -limit), limit)
        self._gate(VoltageGate.OK, 'applying the latest command')
        self._lease_end_s = self._last_command_s + self.config.command_timeout_s
        return self._applied_v

    def _gate(self, gate: VoltageGate, text: str) -> None:
        self.gate = gate
        self.reason = coded(gate, text)

    def _into_end_stop(self, voltage_v: float, opening_m: float) -> bool:
        margin = self.config.end_stop_margin_m
        return (voltage_v > 0.0 and opening_m >= self.config.max_opening_m - margin) or \
            (voltage_v < 0.0 and opening_m <= self.config.min_opening_m + margin)
