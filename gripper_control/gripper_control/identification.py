"""Identify the plant from its own motion: c1, c2, the Coulomb friction and the backlash.

ROS-free. The time-optimal law, the braking point and the force feed-forward rest on c1 and c2
of eq. 2.16 (SPEC §3), which the report took from its Table 1 and checked offline (Fig. 1).
A real unit differs. With the fingers free, :class:`ExcitationPlan` applies voltage steps of
both signs and four sizes around where the fingers stand, then a square-wave sweep (Fig. 1),
and :func:`fit_plant` fits the
model that the positioner uses to the potentiometer's record of that motion:

    motor side:  v' = -c2 v + c1 (u - U_c sgn v)      (eq. 2.16 with Coulomb friction)
    fingers:     the motor side through a dead zone of width B (the gear backlash)

U_c is the Coulomb friction as a voltage, F_c divided by the blocked force per volt: the
dead zone friction puts in the voltage. The viscous friction adds b / M to c2. A motion alone
cannot tell it from the back EMF's damping, and the driver has no current sensor, so the fitted
c2 is the effective one, which is the one the positioner needs.

The fit is an output-error one. The model is run through the applied voltages of the record
(held from each sample to the next), event by event in closed form (:func:`simulate_openings`),
sticking when friction stops it, with the play of the backlash. It is compared with the
measured openings, and the parameters are found by least squares
(scipy.optimize.least_squares), polished without derivatives. The unknowns are c1, c2,
U_c, B, the opening at the start, and where the motor started in the gap. Differentiating the
record instead would not work: one potentiometer count is 0.069 mm, about four samples of
travel at full speed. Standard deviations come from the Jacobian at the solution, scaled by the
residual.
"""
from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from scipy.optimize import least_squares, minimize

from gripper_control.end_stops import EndStopSearch, PotentiometerCheck
from gripper_control.time_optimal import PlantModel
from gripper_description.description import PotentiometerParams


@dataclass(frozen=True)
class ExcitationPlan:
    """Voltage steps (V, each for ``step_s``), then a square-wave sweep like the report's
    Fig. 1: ``sweep_cycles`` periods of +/-``sweep_voltage_v`` at each of
    ``sweep_frequencies_hz``; the response at each is read after ``sweep_settle_s`` (two
    mechanical time constants, 1 / c2 = 91 ms) of it, when the last frequency's transient has
    died out. The default steps alternate the sign at 2, 4, 8 and 24 V, so that the fingers
    swing out and back by at most ``travel_m()`` from the start. The small steps weigh the
    friction (their speed is the most affected by it), the large ones and the sweep the time
    constant and the gain; the sweep also shows where the model stops holding (Fig. 1: the gear
    backlash spoils the response above about 3 Hz)."""

    step_voltages_v: tuple[float, ...] = (2.0, -2.0, 4.0, -4.0, 8.0, -8.0, 24.0, -24.0)
    step_s: float = 0.6
    sweep_frequencies_hz: tuple[float, ...] = (1.0, 2.0, 4.0, 8.0)
    sweep_voltage_v: float = 24.0
    sweep_cycles: tuple[int, ...] = (2, 2, 3, 4)
    sweep_settle_s: float = 0.2

    def segments(self) -> tuple[tuple[float, float], ...]:
        """(voltage V, duration s) of each piece of the plan, in order."""
        return self._pieces

    @cached_property
    def _pieces(self) -> tuple[tuple[float, float], ...]:
        pieces = [(voltage, self.step_s) for voltage in self.step_voltages_v]
        for frequency, cycles in zip(self.sweep_frequencies_hz, self.sweep_cycles, strict=True):
            half = 0.5 / frequency
            pieces += [(self.sweep_voltage_v, half), (-self.sweep_voltage_v, half)] * cycles
        return tuple(pieces)

    @cached_property
    def _piece_ends_s(self) -> tuple[float, ...]:
        """When each piece ends, from the plan's start (the voltage is looked up per sample)."""
        return tuple(itertools.accumulate(duration for _, duration in self._pieces))

    def sweep_windows(self) -> list[tuple[float, float, float]]:
        """(frequency Hz, start s, end s) of each frequency of the sweep, from the plan's
        start: where its response is read (after ``sweep_settle_s``)."""
        start = self.step_s * len(self.step_voltages_v)
        windows = []
        for frequency, cycles in zip(self.sweep_frequencies_hz, self.sweep_cycles, strict=True):
            end = start + cycles / frequency
            windows.append((frequency, start + self.sweep_settle_s, end))
            start = end
        return windows

    def voltage_at(self, time_s: float) -> float | None:
        """The voltage at ``time_s`` from the start; None once the plan is over."""
        index = self.piece_at(time_s)
        return self._pieces[index][0] if index < len(self._pieces) else None

    def piece_at(self, time_s: float) -> int:
        """Which piece (0-based) of :meth:`segments` ``time_s`` falls in; their number once
        the plan is over."""
        return bisect.bisect_right(self._piece_ends_s, time_s)

    @property
    def duration_s(self) -> float:
        return math.fsum(duration for _, duration in self._pieces)

    def travel_m(self, model: PlantModel) -> tuple[float, float]:
        """How far (closing, opening) the fingers may go from the start under the plan, on
        ``model`` at steady speed (an upper bound: steps start from the previous speed's
        opposite sign)."""
        position, low, high = 0.0, 0.0, 0.0
        for voltage, duration in self._pieces:
            position += model.free_speed_m_per_s(voltage) * duration
            low, high = min(low, position), max(high, position)
        return max(0.0, -low), high


@dataclass(frozen=True)
class Estimate:
    value: float
    stddev: float


@dataclass(frozen=True)
class SweepPoint:
    """The frequency response at one frequency of the sweep, opening per volt of the
    fundamental: measured, of the identified model on the same voltages (friction and
    backlash included), and of the description's linear model c1 / (s (s + c2))."""

    frequency_hz: float
    gain_m_per_v: float
    phase_deg: float
    model_gain_m_per_v: float
    model_phase_deg: float
    nominal_gain_m_per_v: float
    nominal_phase_deg: float


@dataclass(frozen=True)
class IdentifiedPlant:
    """The fitted constants with their standard deviations, and the fit's quality."""

    c1_m_per_v_s2: Estimate
    c2_per_s: Estimate
    friction_voltage_v: Estimate
    backlash_m: Estimate
    residual_rms_m: float
    samples: int
    sweep: tuple[SweepPoint, ...] = ()
    potentiometer: PotentiometerCheck | None = None

    def model(self, nominal: PlantModel, line: PotentiometerParams | None = None
              ) -> PlantModel:
        """The controller's model with the identified c1 and c2 (the rest as ``nominal``).

        c1 is in true metres once the end stops were read; a controller that reads the
        opening through ``line`` (not yet the stops' line) gets it in that line's metres."""
        c1 = self.c1_m_per_v_s2.value
        check = self.potentiometer
        if line is not None and check is not None and check.complete:
            c1 *= line.metres_per_count / check.line()[0]
        return replace(nominal, c1_m_per_v_s2=c1, c2_per_s=self.c2_per_s.value)

    def through(self, check: PotentiometerCheck | None) -> IdentifiedPlant:
        """This fit, made on openings read through ``check.nominal`` (the description's
        line), in the metres of the line the end stops gave. Eq. 5.47 is affine in the counts
        and the model of :func:`simulate_openings` shift-invariant, so c1, the backlash, the
        residual and the sweep's gains scale by the ratio of the slopes; c2 and the friction
        voltage do not change."""
        if check is None or not check.complete:
            return replace(self, potentiometer=check)
        scale = check.line()[0] / check.nominal.metres_per_count

        def scaled(estimate: Estimate) -> Estimate:
            return Estimate(estimate.value * scale, estimate.stddev * scale)
        sweep = tuple(replace(point, gain_m_per_v=point.gain_m_per_v * scale,
                              model_gain_m_per_v=point.model_gain_m_per_v * scale)
                      for point in self.sweep)
        return replace(self, c1_m_per_v_s2=scaled(self.c1_m_per_v_s2),
                       backlash_m=scaled(self.backlash_m),
                       residual_rms_m=self.residual_rms_m * scale, sweep=sweep,
                       potentiometer=check)


def simulate_openings(times_s, voltages_v, c1: float, c2: float, friction_v: float,
                      backlash_m: float, start_m: float, gap_start: float) -> np.ndarray:
    """The model's finger openings at ``times_s`` under ``voltages_v`` held from each sample
    to the next (module docstring). ``gap_start`` in [-1, 1]: where in the gap the motor side
    starts (-1: bearing on the closing side).

    Event by event, in closed form: within a run of equal voltages the motor side moves as
    eq. 3.22-3.23 with the friction of its direction, until friction stops it (then it rests,
    or starts the other way if the voltage beats friction). Within each such piece the motor
    moves one way, so the fingers are the play of it, max(f0, x_m - B/2) going up (min(f0,
    x_m + B/2) going down), evaluated at all the piece's samples at once."""
    times = np.asarray(times_s, dtype=float)
    voltages = np.asarray(voltages_v, dtype=float)
    out = np.empty(times.size)
    half_gap = 0.5 * backlash_m
    fingers, motor, speed = start_m, start_m + gap_start * half_gap, 0.0
    out[0] = fingers
    edges = np.flatnonzero(np.diff(voltages[:-1]) != 0.0) + 1     # where the voltage changes
    bounds = np.concatenate(([0], edges, [times.size - 1]))
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        u = float(voltages[a])
        t0, t_end = float(times[a]), float(times[b])
        samples = times[a + 1:b + 1]          # the samples this run of voltage reaches
        done = 0                              # of them, already written
        now = t0
        while done < samples.size:
            if speed == 0.0:
                if abs(u) <= friction_v:      # stuck: everything to the run's end stays
                    out[a + 1 + done:b + 1] = fingers
                    break
                direction = 1.0 if u > 0.0 else -1.0
            else:
                direction = 1.0 if speed > 0.0 else -1.0
            steady = c1 * (u - friction_v * direction) / c2
            piece_end = t_end
            if steady * direction < 0.0:      # decelerating: friction and voltage stop it
                stop_s = math.log((speed - steady) / -steady) / c2
                piece_end = min(now + stop_s, t_end)
            count = int(np.searchsorted(samples, piece_end, side='right')) - done
            tau = samples[done:done + count] - now
            moved = motor + steady * tau + (speed - steady) * (1.0 - np.exp(-c2 * tau)) / c2
            if direction > 0.0:
                follow = np.maximum(fingers, moved - half_gap)
            else:
                follow = np.minimum(fingers, moved + half_gap)
            out[a + 1 + done:a + 1 + done + count] = follow
            # the state at the piece's end
            span = piece_end - now
            decay = math.exp(-c2 * span)
            motor += steady * span + (speed - steady) * (1.0 - decay) / c2
            speed = 0.0 if piece_end < t_end else steady + (speed - steady) * decay
            if direction > 0.0:
                fingers = max(fingers, motor - half_gap)
            else:
                fingers = min(fingers, motor + half_gap)
            done += count
            now = piece_end
            if piece_end >= t_end:
                break
    return out


def fundamental(times_s, values, frequency_hz: float) -> complex:
    """The complex amplitude at ``frequency_hz`` of ``values`` over a window of whole
    periods, by least squares on (sin, cos, 1, t): the trend soaks up the drift a square wave
    leaves from the window's start."""
    t = np.asarray(times_s, dtype=float)
    t = t - t[0]
    w = 2.0 * math.pi * frequency_hz
    basis = np.column_stack((np.sin(w * t), np.cos(w * t), np.ones_like(t), t))
    (a, b, _, _), *_ = np.linalg.lstsq(basis, np.asarray(values, dtype=float), rcond=None)
    return complex(b, -a)     # a sin + b cos = Re((b - i a) e^{i w t})


def _gain_phase(response: complex) -> tuple[float, float]:
    phase = math.degrees(math.atan2(response.imag, response.real))
    return abs(response), phase - 360.0 if phase > 0.0 else phase


def sweep_response(times_s, voltages_v, openings_m, model_openings_m, windows,
                   nominal: PlantModel) -> tuple[SweepPoint, ...]:
    """Fig. 1 at the sweep's frequencies: ``windows`` are (Hz, start s, end s) on the
    record's clock; the response is opening over voltage at the fundamental, measured and of
    the model run on the same record; the nominal one is the linear c1 / (s (s + c2))."""
    times = np.asarray(times_s, dtype=float)
    points = []
    for frequency, start, end in windows:
        inside = (times >= start) & (times < end)
        if np.count_nonzero(inside) < 8:
            continue
        t = times[inside]
        drive = fundamental(t, np.asarray(voltages_v)[inside], frequency)
        if abs(drive) == 0.0:
            continue
        gain, phase = _gain_phase(fundamental(t, np.asarray(openings_m)[inside], frequency)
                                  / drive)
        model_gain, model_phase = _gain_phase(
            fundamental(t, np.asarray(model_openings_m)[inside], frequency) / drive)
        s = 2j * math.pi * frequency
        nominal_gain, nominal_phase = _gain_phase(
            nominal.c1_m_per_v_s2 / (s * (s + nominal.c2_per_s)))
        points.append(SweepPoint(frequency, gain, phase, model_gain, model_phase,
                                 nominal_gain, nominal_phase))
    return tuple(points)


def fit_plant(times_s, voltages_v, openings_m, nominal: PlantModel,
              resolution_m: float = 6.9e-5, sweep_windows=()) -> IdentifiedPlant:
    """Fit c1, c2, U_c and B to a record (stamps, applied voltages, measured openings) of the
    fingers moving free; ``nominal`` starts the search. ``resolution_m`` (one potentiometer
    count) scales the residual. ``sweep_windows`` ((Hz, start s, end s) from the record's
    first stamp, :meth:`ExcitationPlan.sweep_windows`) add the frequency response there."""
    times = np.asarray(times_s, dtype=float) - float(times_s[0])
    voltages = np.asarray(voltages_v, dtype=float)
    openings = np.asarray(openings_m, dtype=float)
    if not (times.shape == voltages.shape == openings.shape) or times.size < 50:
        raise ValueError('need matching stamps, voltages and openings, at least 50 samples')
    if not (np.all(np.isfinite(voltages)) and np.all(np.isfinite(openings))
            and np.all(np.diff(times) > 0.0)):
        raise ValueError('the record has non-finite values or stamps out of order')
    scale = np.array([nominal.c1_m_per_v_s2, nominal.c2_per_s, 1.0, 1e-4, 1e-3, 1.0])
    start = np.array([1.0, 1.0, 0.5, 0.5, float(np.mean(openings[:10])) / 1e-3, 0.0])

    def residual(p):
        c1, c2, friction, gap, start_m, gap_start = p * scale
        model = simulate_openings(times, voltages, c1, c2, friction, gap, start_m, gap_start)
        return (model - openings) / resolution_m

    lower = [0.3, 0.3, 0.0, 0.0, -np.inf, -1.0]
    upper = [3.0, 3.0, 5.0, 20.0, np.inf, 1.0]
    solution = least_squares(residual, start, bounds=(lower, upper), diff_step=1e-4)
    # A derivative-free polish from the gradient search's answer: the sticking and the play
    # bend the cost abruptly; with a per-sample model the gradient search alone stopped after
    # 20 evaluations with the friction 9 % low on one unit. The README's figures include it.
    def cost(p):
        r = residual(p)
        return float(r @ r)

    polish = minimize(cost, solution.x,
                      method='Nelder-Mead', bounds=list(zip(lower, upper, strict=True)),
                      options={'xatol': 1e-6, 'fatol': 1e-2, 'maxfev': 1200})
    if polish.fun < 2.0 * solution.cost:
        solution = least_squares(residual, polish.x, bounds=(lower, upper), diff_step=1e-3,
                                 max_nfev=1)
    values = solution.x * scale
    dof = max(times.size - len(values), 1)
    sigma2 = float(solution.fun @ solution.fun) / dof
    # Parameters held at a bound (the gap's start side, typically) are fixed for the
    # covariance: their columns would make it singular.
    free = solution.active_mask == 0
    stddevs = np.zeros(len(values))
    jac = solution.jac[:, free]
    try:
        covariance = np.linalg.inv(jac.T @ jac) * sigma2
        stddevs[free] = np.sqrt(np.clip(np.diag(covariance), 0.0, None)) * scale[free]
    except np.linalg.LinAlgError:
        stddevs[:] = math.inf
    return IdentifiedPlant(
        c1_m_per_v_s2=Estimate(float(values[0]), float(stddevs[0])),
        c2_per_s=Estimate(float(values[1]), float(stddevs[1])),
        friction_voltage_v=Estimate(float(values[2]), float(stddevs[2])),
        backlash_m=Estimate(float(values[3]), float(stddevs[3])),
        residual_rms_m=math.sqrt(sigma2) * resolution_m,
        samples=int(times.size),
        sweep=sweep_response(times, voltages, openings,
                             simulate_openings(times, voltages, *values), sweep_windows,
                             nominal))


class IdentificationRun:
    """One identification on the running controller: the plan's voltage at each sample, then
    (if given) the end-stop search of :mod:`gripper_control.end_stops`; the record (stamp,
    opening, voltage applied until the next sample) of the plan's part for :func:`fit_plant`.

    The voltage a sample reports (SensorReadings.armature_voltage) is what was applied up to
    that sample, so the voltage held from sample k to k + 1 is the one sample k + 1 reports.
    ``end_stops`` makes the search from the opening where the plan ended."""

    def __init__(self, plan: ExcitationPlan, start_s: float,
                 end_stops: Callable[[float], EndStopSearch] | None = None) -> None:
        self.plan = plan
        self.start_s = start_s
        self._end_stops_from = end_stops
        self.end_stops: EndStopSearch | None = None
        self._stamps: list[float] = []
        self._openings: list[float] = []
        self._applied: list[float] = []
        self._latest: tuple[float, float, int | None, float] | None = None
        self.done = False
        self.aborted: str | None = None     # why it ended before the plan did
        self.detail = 'identifying'

    def abort(self, why: str) -> None:
        if not self.done:
            self.done, self.aborted = True, why

    def voltage(self, time_s: float) -> float | None:
        """The voltage at sample time ``time_s``; None once the run is over."""
        if self.end_stops is None:
            plan = self.plan
            piece = plan.piece_at(time_s - self.start_s)
            pieces = len(plan.segments())
            if piece < pieces:
                voltage = plan.segments()[piece][0]
                self.detail = f'identifying: piece {piece + 1} of {pieces}, {voltage:+.0f} V'
                return voltage
            if self._end_stops_from is None or self._latest is None:
                return None
            self.end_stops = self._end_stops_from(self._latest[1])
        voltage = self.end_stops.voltage(*self._latest)
        self.detail = f'identifying: {self.end_stops.detail}'
        return voltage

    def record(self, stamp_s: float, opening_m: float, applied_v: float,
               counts: int | None = None) -> None:
        self._latest = (stamp_s, opening_m, counts, applied_v)
        if self.end_stops is not None:
            return
        self._stamps.append(stamp_s)
        self._openings.append(opening_m)
        self._applied.append(applied_v)

    @property
    def samples(self) -> int:
        return len(self._stamps)

    @property
    def plan_done(self) -> bool:
        """The plan's record is complete (the end stops may still be searched)."""
        return self.end_stops is not None or self.done

    @property
    def check(self) -> PotentiometerCheck | None:
        return self.end_stops.check if self.end_stops is not None else None

    def fit_plan(self, nominal: PlantModel, resolution_m: float = 6.9e-5) -> IdentifiedPlant:
        """Fit the plan's record as the driver read it (raises ValueError for a record too
        short or broken): it may run while the end stops are searched."""
        offset = self._stamps[0] - self.start_s if self._stamps else 0.0
        windows = [(f, a - offset, b - offset) for f, a, b in self.plan.sweep_windows()]
        return fit_plant(self._stamps[:-1], self._applied[1:], self._openings[:-1], nominal,
                         resolution_m, windows)

    def fit(self, nominal: PlantModel, resolution_m: float = 6.9e-5) -> IdentifiedPlant:
        """:meth:`fit_plan`, then with both end stops read in true metres (c1 and the
        backlash), not in the description's line's (:meth:`IdentifiedPlant.through`)."""
        return self.fit_plan(nominal, resolution_m).through(self.check)
