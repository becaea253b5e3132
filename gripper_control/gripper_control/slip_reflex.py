"""The slip reflex: grip harder, in steps, while the estimator reports slip on a held object.

ROS-free. The estimator (gripper_estimation.face_load) reports slip when the load along the
faces uses more than a warning share of the friction the grip gives, early enough to act
before the object moves, and when it slides (a slide reads as more load). While the
controller HOLDS a grasp whose reflex is armed, each slip report raises the target force by
``force_step_n``, at most every ``step_interval_s`` and never above ``max_force_n``. The
force loop then takes the grip to the new target (FORCE_CONTROL) and the next step waits
for HOLDING again. Raising N raises the friction limit mu (N_1 + N_2) in proportion; the
object's mu is not needed. The steps stop when the reports do: the grip stays where the
reflex left it, since lowering it would invite the slip back. A new set_force starts over.

It does nothing in any other mode, with a report older than ``report_max_age_s`` (sample
time), or while the reflex is not armed (the set_force request's choice, or the parameter
``slip_reflex.enabled`` when the request leaves it to the parameter).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from gripper_control.config_fields import flag, param

# SetForce.srv slip_reflex constants.
REFLEX_PARAMETER, REFLEX_ON, REFLEX_OFF = 0, 1, 2


@dataclass(frozen=True)
class SlipReflexConfig:
    """Settings of the reflex (ROS parameters ``slip_reflex.*``)."""

    enabled: bool = flag(False, 'arm the slip reflex on set_force requests that leave it to '
                                'this parameter (slip_reflex = 0)')
    force_step_n: float = param(2.0, 0.1, 50.0, 'each slip report on a held object raises the '
                                'target force by this much, N')
    step_interval_s: float = param(0.3, 0.01, 10.0, 'least time between two steps (the force '
                                   "loop's settling), s")
    report_max_age_s: float = param(0.2, 0.01, 5.0, 'a slip report older than this (sample '
                                    'time) is not acted on, s')


@dataclass(frozen=True)
class SlipObservation:
    """The slip fields of a gripper_msgs/ContactEstimate, as :meth:`SlipReflex.observe`
    reads them."""

    slipping: bool
    face_load_n: float
    friction_use: float


@dataclass(frozen=True)
class Step:
    """One raise of the target force, and why (for the state's detail)."""

    from_n: float
    to_n: float
    detail: str


class SlipReflex:
    """Arm with each grasp (:meth:`arm`), feed the estimator's reports (:meth:`observe`), ask
    :meth:`step` each control cycle."""

    def __init__(self, config: SlipReflexConfig) -> None:
        self.config = config
        self.armed = False
        self.steps = 0
        self.slipping = False           # the newest report's verdict
        self._report_s = -math.inf
        self._face_load_n = math.nan
        self._friction_use = math.nan
        self._last_step_s = -math.inf
        self.at_max = False
        self.last_step: Step | None = None

    def arm(self, armed: bool) -> None:
        """A new grasp: armed or not, no steps yet."""
        self.armed = armed
        self.steps = 0
        self.at_max = False
        self._last_step_s = -math.inf
        self.last_step = None

    def observe(self, stamp_s: float, report) -> None:
        """A slip report stamped with its sample's time: any object with ``slipping``,
        ``face_load_n`` and ``friction_use`` (gripper_estimation.face_load.SlipReport, or
        one built from a gripper_msgs/ContactEstimate)."""
        self._report_s = float(stamp_s)
        self.slipping = bool(report.slipping)
        self._face_load_n = float(report.face_load_n)
        self._friction_use = float(report.friction_use)

    def step(self, holding: bool, time_s: float, target_n: float,
             max_force_n: float) -> Step | None:
        """The raise to make now (sample time ``time_s``), or None."""
        if not (self.armed and holding and self.slipping):
            return None
        if time_s - self._report_s > self.config.report_max_age_s:
            return None
        if time_s - self._last_step_s < self.config.step_interval_s:
            return None
        if target_n >= max_force_n:
            self.at_max = True
            return None
        new_n = min(target_n + self.config.force_step_n, max_force_n)
        self.steps += 1
        self._last_step_s = time_s
        self.at_max = new_n >= max_force_n
        limit = ' (max_force_n)' if self.at_max else ''
        self.last_step = Step(target_n, new_n,
                              f'slip reflex step {self.steps}: {target_n:.2f} -> {new_n:.2f} N'
                              f'{limit} (face load {self._face_load_n:.2f} N, friction use '
                              f'{self._friction_use:.2f})')
        return self.last_step
