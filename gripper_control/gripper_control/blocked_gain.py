"""Identify the blocked force per volt (eq. 2.15 at s = 0) on a rigid object.

ROS-free. The force feed-forward's gain G_b = mu rho K k_i / R_a (18.07 N/V, SPEC §5) is what
a motion with the fingers free cannot give: it fixes only c1 = G_b / M (eq. 2.16). With the
fingers on a bolted object the screw is self-locking, so under a closing voltage u the held
force rises until the motor force balances it and the friction, and then stays:

    F = G_b (|u| - U_c)              (blocked: v = 0, i = u / R_a; U_c the Coulomb friction)

:class:`BlockedGainRun` creeps onto the object just above the friction voltage, waits for
the force to settle, then ramps the closing voltage slowly (:class:`BlockedGainPlan`) and
records the force against it; :meth:`BlockedGainRun.fit` regresses the one on the other: G_b
is the slope, U_c the intercept over the slope (a cross-check of the free fit's friction
voltage). Why a ramp, not steps: on a stiff object the blocked fingers are underdamped
(sqrt(k_e / M) = 15 rad/s on 1e6 N/m against c2 / 2 = 5.5 /s), and the self-locking screw
keeps each step's overshoot, so settled step forces lie above the line. A slow ramp excites
no oscillation; the fingers' creep under it costs a constant voltage (c2 v / c1 with
v = G_b r / k_e, 0.05 V at 1 V/s), which moves the intercept, not the slope. The contact's
impact is locked in too (about v sqrt(k_e M), 7 N at the creep's 0.1 mm/s): the ramp's
samples count once the force has risen ``fit_from_rise_n`` above the force held before it.
From a hold (:meth:`BlockedGainPlan.from_hold`, the controller's ``identify_blocked``) the
fingers already press: the "creep" is a voltage below any friction, the ramp starts from it,
the force stays put until the motor force passes the held force plus the friction, and the
ramp ends once the force has risen ``rise_span_n`` above the held one, so neither the friction
voltage nor G_b need be known beforehand.
An object that slips out or is pulled away ends the run (``max_force_drop_n`` below the held
force, or the fingers closing ``max_travel_m`` past where they touched): the ramp would
otherwise close them onto the end stop. A fit whose slope is not a positive, well-determined
line (an object that yields and sags under the ramp) is refused rather than handed to the
force regulator.
The force is the one the controller regulates (the gauges' holding force, averaged over
``mean_samples`` for the contact test), so G_b is in the regulator's own newtons.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

import numpy as np

from gripper_control.identification import Estimate


@dataclass(frozen=True)
class BlockedGainPlan:
    """The creep onto the object, the ramp, and the force that ends the run (V magnitudes,
    closing)."""

    approach_voltage_v: float = 0.9
    ramp_end_v: float = 2.2
    ramp_rate_v_per_s: float = 0.5
    contact_force_n: float = 1.0        # on the mean of ``mean_samples`` (gauge noise)
    mean_samples: int = 25
    max_approach_s: float = 10.0
    settle_s: float = 0.5               # at the creep voltage after contact
    fit_from_rise_n: float = 2.0
    min_samples: int = 50
    max_force_n: float = 40.0
    rise_span_n: float = math.inf       # the ramp also ends this far above the held force
    max_travel_m: float = 3e-3          # closing further after contact: the object is lost
    max_force_drop_n: float = 2.0       # the force this far below the held one: likewise
    max_gain_stddev_fraction: float = 0.05   # a looser fit is no line (a yielding object)

    @classmethod
    def above_friction(cls, friction_voltage_v: float, approach_margin_v: float = 0.3,
                       end_margin_v: float = 1.6) -> BlockedGainPlan:
        """The creep and the ramp's end that far above the friction voltage (from the free
        identification): on the description's 18.07 N/V, about 5 N and 29 N."""
        if not (math.isfinite(friction_voltage_v) and friction_voltage_v >= 0.0):
            raise ValueError(f'friction voltage must be finite and >= 0, got '
                             f'{friction_voltage_v}')
        return cls(approach_voltage_v=friction_voltage_v + approach_margin_v,
                   ramp_end_v=friction_voltage_v + end_margin_v)

    @classmethod
    def from_hold(cls, rise_span_n: float = 20.0, max_voltage_v: float = 6.0,
                  max_force_n: float = 40.0) -> BlockedGainPlan:
        """From a hold on the object: 0.1 V (below any friction) for the settling, then the
        ramp until the force has risen ``rise_span_n`` (about 5 s on the description's motor
        with 0.5 V of friction and 10 N held); a force that has not risen so far by
        ``max_voltage_v`` ends the ramp there."""
        return cls(approach_voltage_v=0.1, ramp_end_v=max_voltage_v, max_approach_s=1.0,
                   rise_span_n=rise_span_n, max_force_n=max_force_n)

    def __post_init__(self) -> None:
        values = (self.approach_voltage_v, self.ramp_end_v, self.ramp_rate_v_per_s)
        if not all(math.isfinite(v) and v > 0.0 for v in values) or \
                self.ramp_end_v <= self.approach_voltage_v:
            raise ValueError(f'creep {self.approach_voltage_v} V, ramp end {self.ramp_end_v} '
                             f'V, rate {self.ramp_rate_v_per_s} V/s: finite, > 0, the end '
                             'above the creep')
        if not self.rise_span_n > self.fit_from_rise_n:
            raise ValueError(f'rise span {self.rise_span_n} N must exceed fit_from_rise_n '
                             f'{self.fit_from_rise_n} N')


@dataclass(frozen=True)
class BlockedGain:
    """The fit of :meth:`BlockedGainRun.fit`. The standard deviations count the residuals'
    correlation from sample to sample (the force filter and the ramp's small ripples make
    neighbours alike): the least-squares ones, which take them as independent, grown by
    sqrt((1 + rho) / (1 - rho)) for the residuals' lag-one autocorrelation rho (an AR(1)
    model of them)."""

    gain_n_per_v: Estimate
    friction_voltage_v: Estimate      # with the ramp's creep voltage (module docstring)
    residual_rms_n: float
    samples: int


@dataclass
class BlockedGainRun:
    """Per sample, the closing voltage (negative); None once the ramp ended or the run did
    (:attr:`aborted` says why)."""

    plan: BlockedGainPlan
    aborted: str | None = None
    finished: bool = False
    voltages_v: list[float] = field(default_factory=list)
    forces_n: list[float] = field(default_factory=list)
    _start_s: float | None = None
    _touched_s: float | None = None
    _held_n: float | None = None        # the force when the ramp began
    _touched_m: float | None = None     # the opening at contact
    _recent_n: collections.deque = field(init=False)   # the last ``mean_samples`` forces
    _last_v: float = 0.0                # the voltage held up to this sample

    def __post_init__(self) -> None:
        self._recent_n = collections.deque(maxlen=self.plan.mean_samples)

    @property
    def done(self) -> bool:
        return self.aborted is not None or self.finished

    def abort(self, reason: str) -> None:
        """End the run (a command, a fault): no more voltages, no fit."""
        if not self.done:
            self.aborted = reason

    @property
    def detail(self) -> str:
        """What the run does now (GripperState.detail while it runs)."""
        if self.done:
            return f'blocked gain: {self.aborted or "ramp done"}'
        if self._touched_s is None:
            return 'blocked gain: waiting for the contact force'
        if self._held_n is None:
            return 'blocked gain: settling on the object'
        return (f'blocked gain: ramping {self._last_v:.2f} V, {len(self.forces_n)} samples '
                f'above the held {self._held_n:.1f} N')

    def voltage(self, stamp_s: float, force_n: float, opening_m: float | None = None
                ) -> float | None:
        """The voltage until the next sample, from this sample's holding force (and opening,
        for the lost-object check)."""
        if self.done:
            return None
        plan = self.plan
        if not math.isfinite(force_n) or force_n > plan.max_force_n:
            self.aborted = f'the holding force reads {force_n:.1f} N (limit {plan.max_force_n:g})'
            return None
        if self._start_s is None:
            self._start_s = stamp_s
        self._recent_n.append(force_n)
        mean_n = math.fsum(self._recent_n) / len(self._recent_n)
        lost = self._lost(mean_n, opening_m)
        if lost:
            self.aborted = lost
            return None
        if self._touched_s is None:
            if len(self._recent_n) == plan.mean_samples and mean_n >= plan.contact_force_n:
                self._touched_s, self._touched_m = stamp_s, opening_m
                self._last_v = plan.approach_voltage_v
            elif stamp_s - self._start_s > plan.max_approach_s:
                self.aborted = (f'no contact within {plan.max_approach_s:g} s at '
                                f'{plan.approach_voltage_v:.2f} V')
                return None
            return -plan.approach_voltage_v
        ramp_s = stamp_s - self._touched_s - plan.settle_s
        if ramp_s < 0.0:
            return -plan.approach_voltage_v
        if self._held_n is None:
            self._held_n = mean_n
        voltage = plan.approach_voltage_v + plan.ramp_rate_v_per_s * ramp_s
        if voltage > plan.ramp_end_v or mean_n > self._held_n + plan.rise_span_n:
            self.finished = True
            return None
        if force_n > self._held_n + plan.fit_from_rise_n:
            # the force of this sample answers the voltage held up to it
            self.voltages_v.append(self._last_v)
            self.forces_n.append(force_n)
        self._last_v = voltage
        return -voltage

    def _lost(self, mean_n: float, opening_m: float | None) -> str | None:
        """Why the object is gone (module docstring), or None; ``mean_n`` is the mean of the
        last ``mean_samples`` forces."""
        plan = self.plan
        if self._held_n is not None and mean_n < self._held_n - plan.max_force_drop_n:
            return (f'the force fell to {mean_n:.1f} N from the held {self._held_n:.1f} N: '
                    'the object slipped or gave way')
        if opening_m is not None and self._touched_m is not None and \
                self._touched_m - opening_m > plan.max_travel_m:
            return (f'the fingers closed {(self._touched_m - opening_m) * 1e3:.1f} mm past the '
                    f'contact (limit {plan.max_travel_m * 1e3:g} mm): the object is lost')
        return None

    def fit(self) -> BlockedGain:
        """F = G_b u - G_b U_c by least squares over the ramp's samples (module docstring);
        ValueError unless the ramp finished with ``min_samples`` of them."""
        if not self.finished:
            raise ValueError(f'the blocked run did not finish: {self.aborted or "running"}')
        if len(self.forces_n) < self.plan.min_samples:
            raise ValueError(f'{len(self.forces_n)} ramp samples above the held force '
                             f'(needs {self.plan.min_samples}): the ramp did not raise it')
        u, force = np.asarray(self.voltages_v), np.asarray(self.forces_n)
        design = np.column_stack([u, np.ones_like(u)])
        (slope, intercept), *_ = np.linalg.lstsq(design, force, rcond=None)
        residual = force - design @ np.array([slope, intercept])
        sigma2 = float(residual @ residual) / max(u.size - 2, 1)
        rho = min(max(float(residual[1:] @ residual[:-1]) / float(residual @ residual), 0.0),
                  0.99) if residual.any() else 0.0
        covariance = sigma2 * (1.0 + rho) / (1.0 - rho) * np.linalg.inv(design.T @ design)
        # U_c = -b / a: first-order propagation with the covariance of (a, b)
        slope_sd = math.sqrt(covariance[0, 0])
        if not (math.isfinite(slope) and slope > 0.0
                and slope_sd <= self.plan.max_gain_stddev_fraction * slope):
            raise ValueError(f'the force did not rise along a line with the voltage (slope '
                             f'{slope:.3g} +/- {slope_sd:.2g} N/V): a rigid object is needed')
        grad = np.array([intercept / slope ** 2, -1.0 / slope])
        return BlockedGain(Estimate(float(slope), slope_sd),
                           Estimate(float(-intercept / slope),
                                    math.sqrt(float(grad @ covariance @ grad))),
                           float(math.sqrt(np.mean(residual ** 2))), int(u.size))
