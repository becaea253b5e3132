"""Shared helpers of bench_driver.py and bench_soak.py (and tests/load): environment, processes,
statistics of the ``sensors`` stream, /proc sampling of CPU and memory, tables.

Processes and the test-side ROS client are the test suite's own (tests/support): a benchmark
starts the executables exactly as the system tests do.
"""
from __future__ import annotations

import math
import os
import pathlib
import sys
import threading
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
if str(REPO / 'tests') not in sys.path:
    sys.path.insert(0, str(REPO / 'tests'))

from gripper_common.rates import percentile  # noqa: E402
from gripper_common.stamps import stamp_s  # noqa: E402
from gripper_common.stop_signals import terminate_as_interrupt  # noqa: E402
from gripper_common.transport import use_loopback_udp  # noqa: E402
from support.processes import ManagedProcess  # noqa: E402

CLOCK_TICKS = os.sysconf('SC_CLK_TCK')
PAGE_KB = os.sysconf('SC_PAGE_SIZE') // 1024


def sensor_qos(depth: int = 1000):
    """Sensor-data QoS (best effort, volatile) with a deep reader queue: a late wake-up of this
    observer does not overwrite samples in its own queue, so the gaps it sees are the
    publisher's and the transport's (the nodes keep the default depth 5)."""
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    return QoSProfile(depth=depth, reliability=qos_profile_sensor_data.reliability,
                      durability=qos_profile_sensor_data.durability)


def load_note() -> str:
    """The machine's load averages and core count (others share it)."""
    one, five, fifteen = os.getloadavg()
    return (f'load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores '
            f'(shared)')


def setup_environment(domain_id: int) -> None:
    """A ROS domain of our own, discovery on localhost only; inherited by every child. SIGTERM
    interrupts a benchmark as Ctrl-C does (KeyboardInterrupt): its finally blocks stop the
    processes it started (in sessions of their own, so a signal to it does not reach them)
    and close its ROS client, instead of dying and leaving the suite running."""
    terminate_as_interrupt()
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    os.environ['PYTHONUNBUFFERED'] = '1'
    os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    use_loopback_udp()
    prefix = str(pathlib.Path(sys.executable).parents[1])
    paths = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if prefix not in paths:
        os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join([prefix, *paths])



class RecordingLauncher:
    """Wraps a ``launch`` callable: prefixes the labels (two suites in one log folder) and
    records the processes by the executable's name."""

    def __init__(self, launch, prefix: str) -> None:
        self.launch = launch
        self.prefix = prefix
        self.processes: dict[str, ManagedProcess] = {}

    def __call__(self, name: str, *args: str, label: str | None = None, **kwargs):
        process = self.launch(name, *args, label=f'{self.prefix}{label or name}', **kwargs)
        self.processes[name] = process
        return process


# statistics --------------------------------------------------------------------------------
def p50_p99_max(values) -> tuple[float, float, float]:
    if not values:
        return math.nan, math.nan, math.nan
    ordered = sorted(values)
    return percentile(ordered, 0.5), percentile(ordered, 0.99), ordered[-1]


def slope_per_minute(times_s, values) -> float:
    """Least-squares slope of ``values`` over ``times_s``, per minute (NaN below 3 points)."""
    n = len(times_s)
    if n < 3:
        return math.nan
    mean_t = sum(times_s) / n
    mean_v = sum(values) / n
    var = sum((t - mean_t) ** 2 for t in times_s)
    if var == 0.0:
        return math.nan
    cov = sum((t - mean_t) * (v - mean_v) for t, v in zip(times_s, values, strict=True))
    return 60.0 * cov / var


class SensorStats:
    """Subscriber callback for ``sensors``: keeps (arrival wall time, stamp, sequence, voltage,
    fault) of every message while ``recording``; ``summary()`` turns them into figures."""

    def __init__(self) -> None:
        self.recording = False
        self.first_seen = threading.Event()
        self.rows: list[tuple[float, float, int, float, bool]] = []
        self.opening_min = math.inf
        self.opening_max = -math.inf
        self.last_opening = math.nan

    def __call__(self, message) -> None:
        arrival = time.time()
        self.first_seen.set()
        self.last_opening = message.opening
        if self.recording:
            self.rows.append((arrival, stamp_s(message.header.stamp), message.sequence,
                              message.armature_voltage, message.fault))
            self.opening_min = min(self.opening_min, message.opening)
            self.opening_max = max(self.opening_max, message.opening)

    def start(self) -> None:
        self.rows = []
        self.opening_min, self.opening_max = math.inf, -math.inf
        self.recording = True

    def stop(self) -> None:
        self.recording = False

    def summary(self, duration_s: float) -> dict:
        rows = list(self.rows)
        received = len(rows)
        result = {'received': received, 'rate_hz': received / duration_s, 'span': 0,
                  'lost': 0, 'lost_fraction': math.nan, 'out_of_order': 0,
                  'interval_s': (math.nan,) * 3, 'latency_s': (math.nan,) * 3,
                  'max_abs_voltage_v': math.nan, 'fault_samples': 0,
                  'opening_range_m': (self.opening_min, self.opening_max)}
        if not rows:
            return result
        sequences = [r[2] for r in rows]
        span = max(sequences) - min(sequences) + 1
        distinct = len(set(sequences))
        intervals = [b[1] - a[1] for a, b in zip(rows, rows[1:], strict=False)
                     if b[2] == a[2] + 1]
        result.update(
            span=span, lost=span - distinct, lost_fraction=(span - distinct) / span,
            out_of_order=sum(1 for a, b in zip(sequences, sequences[1:], strict=False)
                             if b <= a),
            interval_s=p50_p99_max(intervals),
            latency_s=p50_p99_max([r[0] - r[1] for r in rows]),
            max_abs_voltage_v=max(abs(r[3]) for r in rows),
            fault_samples=sum(1 for r in rows if r[4]))
        return result


class Diagnostics:
    """Keeps every /diagnostics status (name -> list of (arrival, {key: value})) while
    recording, and the latest one always."""

    def __init__(self) -> None:
        self.recording = False
        self.latest: dict[str, dict[str, str]] = {}
        self.history: dict[str, list[tuple[float, dict[str, str]]]] = {}

    def __call__(self, message) -> None:
        now = time.monotonic()
        for status in message.status:
            values = {kv.key: kv.value for kv in status.values}
            values['_message'] = status.message
            self.latest[status.name] = values
            if self.recording:
                self.history.setdefault(status.name, []).append((now, values))

    def values(self, suffix: str, key: str) -> list[str]:
        return [v[key] for name, rows in self.history.items() if name.endswith(suffix)
                for _, v in rows if key in v]

    def floats(self, suffix: str, key: str) -> list[float]:
        out = []
        for text in self.values(suffix, key):
            try:
                out.append(float(text))
            except ValueError:
                pass
        return out


# /proc -------------------------------------------------------------------------------------
def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (all its threads), s; NaN once it is gone."""
    try:
        with open(f'/proc/{pid}/stat') as handle:
            fields = handle.read().rsplit(')', 1)[1].split()
    except OSError:
        return math.nan
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


def rss_kb(pid: int) -> float:
    try:
        with open(f'/proc/{pid}/statm') as handle:
            return int(handle.read().split()[1]) * PAGE_KB
    except OSError:
        return math.nan


class ResourceSampler:
    """CPU over a window and RSS samples every ``period_s`` for named pids (a thread)."""

    def __init__(self, pids: dict[str, int], period_s: float = 2.0) -> None:
        self.pids = pids
        self.period_s = period_s
        self.rss: dict[str, list[tuple[float, float]]] = {name: [] for name in pids}
        self._cpu_start: dict[str, float] = {}
        self._cpu: dict[str, float] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._t0 = 0.0
        self._elapsed = 0.0

    def start(self) -> None:
        self._t0 = time.monotonic()
        self._cpu_start = {name: cpu_seconds(pid) for name, pid in self.pids.items()}
        self._thread.start()

    def _sample(self) -> None:
        now = time.monotonic() - self._t0
        for name, pid in self.pids.items():
            value = rss_kb(pid)
            if not math.isnan(value):
                self.rss[name].append((now, value))

    def _run(self) -> None:
        self._sample()
        while not self._stop.wait(self.period_s):
            self._sample()

    def stop(self) -> None:
        self._elapsed = time.monotonic() - self._t0
        self._cpu = {name: cpu_seconds(pid) - self._cpu_start[name]
                     for name, pid in self.pids.items()}
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._sample()

    def summary(self) -> dict[str, dict[str, float]]:
        out = {}
        for name in self.pids:
            samples = self.rss[name]
            out[name] = {
                'cpu_percent': 100.0 * self._cpu[name] / self._elapsed,
                'rss_start_kb': samples[0][1] if samples else math.nan,
                'rss_end_kb': samples[-1][1] if samples else math.nan,
                'rss_slope_kb_per_min': slope_per_minute([t for t, _ in samples],
                                                         [v for _, v in samples]),
                'rss_samples': len(samples)}
        return out


# output ------------------------------------------------------------------------------------
def table(header: list[str], rows: list[list], title: str = '') -> str:
    cells = [[str(c) for c in header]] + [[_cell(c) for c in row] for row in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(header))]
    lines = [title] if title else []
    for index, row in enumerate(cells):
        lines.append('  '.join(c.rjust(w) if index else c.ljust(w)
                               for c, w in zip(row, widths, strict=True)))
        if index == 0:
            lines.append('  '.join('-' * w for w in widths))
    return '\n'.join(lines)


def _cell(value) -> str:
    if isinstance(value, float):
        if math.isnan(value):
            return 'n/a'
        return f'{value:.3g}' if abs(value) < 1000 else f'{value:.0f}'
    return str(value)


def ms(value: float) -> str:
    return 'n/a' if math.isnan(value) else f'{1e3 * value:.3f}'
