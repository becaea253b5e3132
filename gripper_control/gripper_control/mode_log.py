"""Which of the controller's mode changes are worth an INFO line (ROS-free).

A mode change that means something to the user - a move or a grasp began, the grasp is held,
it stopped, a fault - is logged at INFO, one line each. A held grasp's re-regulation
(HOLDING -> FORCE_CONTROL -> HOLDING, the force loop correcting a held force) is routine: it
once logged two INFO lines per cycle, ~90 lines a minute while nothing changed (issue 18). It
is logged at INFO at most once per ``summary_s``, with how many re-regulations there were
since the last such line, and otherwise at DEBUG.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

from gripper_control.modes import Mode


class LogLevel(enum.Enum):
    INFO = 'info'
    DEBUG = 'debug'


@dataclass(frozen=True)
class ModeLine:
    """One mode change as the node logs it."""

    level: LogLevel
    text: str


class ModeChangeLog:
    """Classifies mode changes (:meth:`line`); the node logs the line at its level."""

    def __init__(self, summary_s: float = 60.0) -> None:
        self.summary_s = summary_s
        self.reregulations = 0          # since the last INFO line about them
        self._held = False              # HOLDING was reached since the last other mode
        self._last_summary_s: float | None = None

    def line(self, previous: Mode | None, mode: Mode, detail: str, now_s: float) -> ModeLine:
        """The log line for the change ``previous`` -> ``mode`` (``detail``: the state's) at
        ``now_s`` (any monotonic clock, s)."""
        text = f'{mode.name}: {detail}'
        pressing = (Mode.FORCE_CONTROL, Mode.HOLDING)
        if not (self._held and previous in pressing and mode in pressing):
            # Anything but a held grasp's re-regulation: a change the user asked for or
            # must know about.
            self._held = mode == Mode.HOLDING
            self.reregulations = 0
            self._last_summary_s = None
            return ModeLine(LogLevel.INFO, text)
        if mode == Mode.HOLDING:     # back in the band after a re-regulation
            return ModeLine(LogLevel.DEBUG, text)
        self.reregulations += 1
        if self._last_summary_s is None or now_s - self._last_summary_s >= self.summary_s:
            count = self.reregulations
            self._last_summary_s = now_s
            self.reregulations = 0
            return ModeLine(LogLevel.INFO, f'{text} (re-regulating the held grasp; {count} '
                                           f'time{"s" if count != 1 else ""} since the last '
                                           f'such line, next at most in {self.summary_s:g} s, '
                                           'the rest at DEBUG)')
        return ModeLine(LogLevel.DEBUG, text)
