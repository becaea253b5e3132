"""Check the potentiometer's line (eq. 5.47) against the two end stops.

ROS-free. The report calibrated the potentiometer "by direct measurement" (eq. 5.47:
opening [cm] = 6.9e-3 reading + 0.38) and calls it temperature-sensitive. The end stops are
the two openings a unit knows without a caliper: the description's stroke. With the fingers
free, :class:`EndStopSearch` drives to the nearer stop and then to the other: at full voltage
until the opening reads within ``creep_zone_m`` of the stop, then at ``creep_voltage_v`` until
the potentiometer stops changing (the fingers stall on the stop; a slow arrival keeps the
impact of the 4473 kg reflected mass small, SPEC §5), then at 0 V for ``measure_s``, averaging
the raw counts. The line through the two (counts, opening) points is the unit's
(:class:`PotentiometerCheck`), compared with the description's.

A stop is not read when the driver refuses to drive into it (its end-stop guard: the
description's line reads the stop beyond the stroke, the counts say how far), or when the
fingers do not stall within ``max_creep_s``.
"""
from __future__ import annotations

import collections
import enum
import math
from dataclasses import dataclass, replace

from gripper_description.description import PotentiometerParams, StrokeParams


@dataclass(frozen=True)
class EndStopConfig:
    travel_voltage_v: float = 24.0
    creep_voltage_v: float = 5.0
    creep_zone_m: float = 2.5e-3     # the nominal line's worst misreading is about 1.1 mm
    stall_window_s: float = 0.1      # stalled: two windows' mean counts within stall_counts
    stall_counts: float = 0.5
    measure_s: float = 0.2
    max_creep_s: float = 6.0
    max_travel_s: float = 15.0       # a full stroke takes 8.4 s at 24 V
    refused_s: float = 0.05          # commanded, not applied this long: the driver refuses


@dataclass(frozen=True)
class StopReading:
    """One end stop: where it is (the description's stroke) and what the potentiometer read
    there (mean counts and the standard deviation of that mean), or why it was not read."""

    opening_m: float
    counts: float = math.nan
    counts_stddev: float = math.nan
    note: str = ''

    @property
    def read(self) -> bool:
        return math.isfinite(self.counts)


@dataclass(frozen=True)
class PotentiometerCheck:
    closed: StopReading
    open: StopReading
    nominal: PotentiometerParams

    @property
    def complete(self) -> bool:
        return self.closed.read and self.open.read

    def line(self) -> tuple[float, float, float, float]:
        """(metres per count, its stddev, offset m, its stddev) of the line through the two
        stops; NaN unless both were read."""
        if not self.complete:
            return (math.nan,) * 4
        c0, c1 = self.closed.counts, self.open.counts
        s0, s1 = self.closed.counts_stddev, self.open.counts_stddev
        span_m = self.open.opening_m - self.closed.opening_m
        per_count = span_m / (c1 - c0)
        per_count_sd = per_count * math.hypot(s0, s1) / (c1 - c0)
        offset = self.closed.opening_m - per_count * c0
        # offset = x0 - x_span c0 / (c1 - c0): d/dc0 = -x_span c1 / (c1 - c0)^2,
        # d/dc1 = x_span c0 / (c1 - c0)^2
        offset_sd = span_m / (c1 - c0) ** 2 * math.hypot(c1 * s0, c0 * s1)
        return per_count, per_count_sd, offset, offset_sd

    def checked_line(self) -> PotentiometerParams:
        """The description's potentiometer with the line through the stops (eq. 5.47), as
        the params file of `gripper identify` gives it; ValueError unless both were read."""
        if not self.complete:
            raise ValueError(f'the potentiometer was not checked: {self.summary()}')
        per_count, _, offset, _ = self.line()
        return replace(self.nominal, metres_per_count=per_count, offset_m=offset)

    def nominal_error_m(self, stop: StopReading) -> float:
        """What the description's line reads at the stop, minus where the stop is."""
        return self.nominal.opening_m(stop.counts) - stop.opening_m if stop.read else math.nan

    def summary(self) -> str:
        parts = []
        for name, stop in (('closed', self.closed), ('open', self.open)):
            if stop.read:
                parts.append(f'{name} stop reads {stop.counts:.1f} counts (the description\'s '
                             f'line is {self.nominal_error_m(stop) * 1e3:+.2f} mm off there)')
            else:
                parts.append(f'{name} stop not read: {stop.note}')
        return '; '.join(parts)


class _Phase(enum.Enum):
    TRAVEL = 'travelling to'
    CREEP = 'creeping onto'
    MEASURE = 'reading'


class EndStopSearch:
    """Per sample, the voltage that takes the fingers to each stop in turn (module
    docstring); None once both are done. :attr:`check` holds the result."""

    def __init__(self, stroke: StrokeParams, line: PotentiometerParams, start_opening_m: float,
                 config: EndStopConfig | None = None) -> None:
        self.config = config or EndStopConfig()
        self.line = line
        closed_first = start_opening_m - stroke.min_opening_m <= \
            stroke.max_opening_m - start_opening_m
        stops = [(-1.0, stroke.min_opening_m), (1.0, stroke.max_opening_m)]
        self._todo = stops if closed_first else stops[::-1]
        self._readings: dict[float, StopReading] = {}
        self._start_phase()

    def _start_phase(self, phase: _Phase = _Phase.TRAVEL) -> None:
        self.phase = phase
        self._phase_start_s: float | None = None
        self._counts: collections.deque[tuple[float, float]] = collections.deque()
        self._refused_since_s: float | None = None

    @property
    def direction(self) -> float:
        return self._todo[0][0]

    @property
    def done(self) -> bool:
        return not self._todo

    @property
    def detail(self) -> str:
        if self.done:
            return 'end stops read'
        name = 'closed' if self.direction < 0.0 else 'open'
        return f'{self.phase.value} the {name} end stop'

    @property
    def check(self) -> PotentiometerCheck:
        missing = StopReading(math.nan, note='not reached (the identification ended first)')
        return PotentiometerCheck(closed=self._readings.get(-1.0, missing),
                                  open=self._readings.get(1.0, missing), nominal=self.line)

    def voltage(self, stamp_s: float, opening_m: float, counts: float | None,
                applied_v: float) -> float | None:
        """The voltage until the next sample, from this sample (its stamp, the opening the
        driver reports, its raw counts, the voltage it reports applied)."""
        if self.done:
            return None
        if counts is None:
            self._finish(StopReading(self._todo[0][1], note='the driver reports no raw counts'))
            return self.voltage(stamp_s, opening_m, counts, applied_v)
        cfg = self.config
        direction, stop_m = self._todo[0]
        if self._phase_start_s is None:
            self._phase_start_s = stamp_s
        elapsed_s = stamp_s - self._phase_start_s
        if self.phase == _Phase.TRAVEL:
            if direction * (stop_m - opening_m) > cfg.creep_zone_m:
                if elapsed_s > cfg.max_travel_s:
                    self._finish(StopReading(stop_m, note=(
                        f'not reached within {cfg.max_travel_s:g} s (last read '
                        f'{opening_m:.5f} m)')))
                    return 0.0
                return direction * cfg.travel_voltage_v
            self._start_phase(_Phase.CREEP)
            return self.voltage(stamp_s, opening_m, counts, applied_v)
        self._counts.append((stamp_s, float(counts)))
        if self.phase == _Phase.CREEP:
            return self._creep(stamp_s, elapsed_s, opening_m, applied_v, stop_m)
        if elapsed_s < cfg.measure_s:
            return 0.0
        values = [c for _, c in self._counts]
        mean = math.fsum(values) / len(values)
        spread = math.sqrt(math.fsum((c - mean) ** 2 for c in values) / max(len(values) - 1, 1))
        # the counts are whole numbers: a spread below a count's quantisation is not zero
        stddev = max(spread, 1.0 / math.sqrt(12.0)) / math.sqrt(len(values))
        self._finish(StopReading(stop_m, mean, stddev))
        return self.voltage(stamp_s, opening_m, counts, applied_v)

    def _creep(self, stamp_s: float, elapsed_s: float, opening_m: float, applied_v: float,
               stop_m: float) -> float:
        cfg = self.config
        direction = self.direction
        if applied_v * direction <= 0.0 and elapsed_s > cfg.refused_s:
            if self._refused_since_s is None:
                self._refused_since_s = stamp_s
            if stamp_s - self._refused_since_s >= cfg.refused_s:
                self._finish(StopReading(stop_m, note=(
                    f'the driver refuses to drive further at {opening_m:.5f} m (its end-stop '
                    'guard: the line reads the stop beyond the stroke)')))
                return 0.0
        else:
            self._refused_since_s = None
        window = cfg.stall_window_s
        while self._counts and stamp_s - self._counts[0][0] > 2.0 * window:
            self._counts.popleft()
        if elapsed_s >= 2.0 * window + cfg.refused_s:
            recent = [c for t, c in self._counts if stamp_s - t <= window]
            before = [c for t, c in self._counts if stamp_s - t > window]
            if recent and before and abs(sum(recent) / len(recent)
                                         - sum(before) / len(before)) < cfg.stall_counts:
                self._start_phase(_Phase.MEASURE)
                self._phase_start_s = stamp_s
                return 0.0
        if elapsed_s > cfg.max_creep_s:
            self._finish(StopReading(stop_m, note=f'no stall within {cfg.max_creep_s:g} s of '
                                                  f'creeping (last read {opening_m:.5f} m)'))
            return 0.0
        return direction * cfg.creep_voltage_v

    def _finish(self, reading: StopReading) -> None:
        direction, _ = self._todo.pop(0)
        self._readings[direction] = reading
        self._start_phase()
