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


class DelayWindow:
    """Delays (seconds) recorded since the last :meth:`summary`: what a node reports as a
    latency on /diagnostics, e.g. the controller's sample stamp -> command stamp."""

    def __init__(self) -> None:
        self._delays_s: list[float] = []

    def record(self, delay_s: float) -> None:
        self._delays_s.append(delay_s)

    def summary(self) -> str:
        """``'p50 / p99 / max ms over n'`` of the window now ending; a new window starts."""
        delays, self._delays_s = sorted(self._delays_s), []
        if not delays:
            return 'none recorded'
        last = len(delays) - 1
        p50, p99 = (delays[min(last, round(q * last))] * 1e3 for q in (0.5, 0.99))
        return f'{p50:.2f} / {p99:.2f} / {delays[-1] * 1e3:.2f} ms over {len(delays)}'
