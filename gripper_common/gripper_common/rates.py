"""Event rates over the diagnostics period: what a node reports as ``*_rate_hz``.

ROS-free. A node counts named events (samples in, estimates out, ...) with :meth:`count`;
each diagnostics tick takes :meth:`rates_hz`, which returns every count divided by the time
since the previous tick and starts a new window.
"""
from __future__ import annotations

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
