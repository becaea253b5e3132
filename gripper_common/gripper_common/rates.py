"""Event rates over the diagnostics period: what a node reports as ``*_rate_hz``.

ROS-free. A node counts named events (samples in, estimates out, ...) with :meth:`count`;
each diagnostics tick takes :meth:`rates_hz`, which returns every count divided by the time
since the previous tick and starts a new window.
"""
from __future__ import annotations

import math
import re
import time
from collections.abc import Callable


class RateWindow:
    """Counts of named events since the last :meth:`rates_hz`, on a monotonic clock."""

    def __init__(self, *names: str, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._counts = dict.fromkeys(names, 0)
        self._start_s = clock()

    def count(self, name: str, events: int = 1) -> None:
        self._counts[name] += events

    def rates_hz(self) -> dict[str, float]:
        """``{name: events per second}`` over the window now ending; a new window starts."""
        now_s = self._clock()
        elapsed_s = max(now_s - self._start_s, 1e-9)
        rates = {name: count / elapsed_s for name, count in self._counts.items()}
        self._counts = dict.fromkeys(self._counts, 0)
        self._start_s = now_s
        return rates


def percentile(values, fraction: float) -> float:
    """Nearest-rank percentile of a sequence (NaN when empty)."""
    if not len(values):
        return math.nan
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, math.ceil(fraction * len(ordered)) - 1))]


class DelayWindow:
    """Delays (seconds) recorded since the last :meth:`summary`: what a node reports as a
    latency on /diagnostics, e.g. the controller's sample stamp -> command stamp."""

    SUMMARY = re.compile(r'([\d.]+) / ([\d.]+) / ([\d.]+) ms over \d+')

    def __init__(self) -> None:
        self._delays_s: list[float] = []

    def record(self, delay_s: float) -> None:
        self._delays_s.append(delay_s)

    def summary(self) -> str:
        """``'p50 / p99 / max ms over n'`` of the window now ending; a new window starts."""
        delays, self._delays_s = self._delays_s, []
        if not delays:
            return 'none recorded'
        p50, p99, worst = (percentile(delays, q) * 1e3 for q in (0.5, 0.99, 1.0))
        return f'{p50:.2f} / {p99:.2f} / {worst:.2f} ms over {len(delays)}'

    @classmethod
    def parse(cls, text: str) -> tuple[float, float, float] | None:
        """(p50, p99, max) in ms of a :meth:`summary` (None: nothing recorded)."""
        found = cls.SUMMARY.fullmatch(text)
        return tuple(float(v) for v in found.groups()) if found else None
