"""Soak/load benchmark: the whole suite at 1 kHz under a scripted load, printed, never asserted.

One suite (``--backend serial``: virtual_device on a pty + serial driver; ``--backend sim``: the
driver's in-process simulator) plus estimator and controller, as processes, at ``--rate-hz``
(1000) for ``--duration`` seconds (600) after a warm-up, while a scripted load cycles
set_opening (45 mm) / set_force (MEDIUM, width 3 cm) / stop on the centred 3 cm object. This process
observes and reports:

- messages lost per topic: ``sensors`` by sequence gaps as seen by this subscriber (and, from
  the nodes' /diagnostics counters, by the estimator); ``contact`` (one per sample) and
  ``cmd/armature_voltage`` (one per controller step, i.e. per sample) against the samples the
  driver published (sequence span); ``state`` against its 50 Hz rate;
- control-loop period: intervals of the cmd/armature_voltage header stamps (p50/p99/max), and
  of their arrival here, and the controller's own control_rate_hz_achieved;
- CPU per process (% of one core over the window, /proc/<pid>/stat utime+stime) and memory
  growth (RSS every ``--sample-period`` s, least-squares slope in kB/min);
- the safety invariants seen: max |armature_voltage| on sensors, samples beyond 24 V, samples
  flagged fault, the controller's FAULT mode, max |commanded voltage|.

``--baseline`` also runs, in /baseline at the same rate and under the same executor, a bare
rclpy publisher of SensorReadings (bench/_bare_publisher.py) and a bare relay that answers
each sample with a command (bench/_bare_relay.py), and prints per process the CPU per
sample, the samples the controller stepped on and its sample stamp -> command stamp delay
(the controller's and the relay's own /diagnostics ``sample_to_command_ms``), beside the
relay's. ``GRIPPER_EXECUTOR`` (gripper_common.node_runner) picks the executor of every node.

``--two-namespaces`` runs two suites side by side, /left (centred object, 34 mm) under the
load and /right (no object, 60 mm) idle, and checks for crosstalk: each topic has only its own
namespace's publishers, /right's sensors stay at its own opening and its controller never enters a
motion mode while /left moves, (sim) each ground truth names its own scenario.

    .venv/bin/python bench/bench_soak.py --duration 600 --backend serial
    .venv/bin/python bench/bench_soak.py --duration 60 --backend sim --two-namespaces
    .venv/bin/python bench/bench_soak.py --duration 60 --rate-hz 500 --baseline
"""
from __future__ import annotations

import argparse
import collections
import math
import os
import pathlib
import statistics
import threading
import time
from dataclasses import dataclass, field

from common import (
    Diagnostics,
    RecordingLauncher,
    ResourceSampler,
    SensorStats,
    load_note,
    p50_p99_max,
    sensor_qos,
    setup_environment,
    table,
)
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_srvs.srv import Trigger

from gripper_common.rates import DelayWindow
from gripper_common.stamps import stamp_s
from gripper_msgs.msg import (
    ArmatureCommand,
    ContactEstimate,
    GripperState,
    SensorReadings,
    SimGroundTruth,
)
from gripper_msgs.srv import SetForce, SetOpening
from support.processes import Launcher, wait_until
from support.ros_client import RosClient
from support.safety_monitor import SafetyMonitor
from support.suite import VirtualDevice, start_composed, start_suite

BENCH = pathlib.Path(__file__).resolve().parent
BASELINE_NS = '/baseline'
MAX_VOLTAGE_V = 24.0
STATE_RATE_HZ = 50.0
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
MODES = {v: k for k, v in vars(GripperState).items() if k.isupper() and isinstance(v, int)}
# (action, argument, seconds to let it act): ~15 s per cycle on the centred 3 cm object
# (the 15 mm opening move has T* = 1.8 s).
# The grasp names the object's width (3 cm) as a user who knows it would: fast travel to 1 mm
# short, the gentle approach (the impact on a stiff object is ~v sqrt(k M)), the hold: 6.9 s
# from 45 mm on the closed-loop model.
LOAD_CYCLE = (('set_opening', 0.045, 4.0), ('set_force', SetForce.Request.MEDIUM, 10.0),
              ('stop', None, 1.0))
OBJECT_WIDTH_M = 0.03
LOAD_CALL_TIMEOUT_S = 5.0
# Longest a load request can take: RosClient.call waits for the service, then for the reply,
# each up to LOAD_CALL_TIMEOUT_S; judging it takes a moment.
LOAD_CALL_BOUND_S = 2 * LOAD_CALL_TIMEOUT_S + 5.0


def _outcome(action: str, since_s: float, states: list) -> tuple[list[str], float | None]:
    """What became of one request of the load, from the controller states received while it
    had its time (``state_log`` rows): the outcome names and the seconds to the goal (at
    target / HOLDING), None if not reached."""
    goal = {'set_opening': lambda mode, at_target: mode == GripperState.POSITIONING and at_target,
            'set_force': lambda mode, at_target: mode == GripperState.HOLDING}.get(action)
    if goal is None:
        return [], None
    reached_s = next((arrival - since_s for arrival, mode, at_target, _ in states
                      if goal(mode, at_target)), None)
    names = {'set_opening': ('moves at target', 'moves not at target'),
             'set_force': ('grasps held', 'grasps not held')}[action]
    found = [names[0] if reached_s is not None else names[1]]
    return found + [words for words in ('timed out', 'stalled', 'unexpected contact')
                    if any(words in detail for _, _, _, detail in states)], reached_s


@dataclass
class SuiteSpec:
    namespace: str = ''            # '' = the root namespace
    backend: str = 'serial'        # serial (virtual_device) | sim
    rate_hz: float = 1000.0
    scenario: str = 'centred'
    initial_opening_m: float = 0.034
    loaded: bool = True            # the scripted load drives this suite
    composed: bool = False         # driver, estimator and controller as one process


@dataclass
class Observed:
    """What this process records of one suite while ``recording``."""

    sensors: SensorStats = field(default_factory=SensorStats)
    commands: list = field(default_factory=list)      # (arrival monotonic, stamp, voltage)
    states: list = field(default_factory=list)        # (arrival, mode, opening)
    truth_scenarios: set = field(default_factory=set)
    contact_count: int = 0
    state_log: list = field(default_factory=list)     # (arrival, mode, at_target, detail)
    outcomes: collections.Counter = field(default_factory=collections.Counter)
    times_to_goal_s: dict = field(default_factory=lambda: collections.defaultdict(list))
    latest_state: GripperState | None = None
    recording: bool = False


class Suite:
    """One suite's processes (through ``launch``, the tests' fixture or a Launcher) and this
    process's subscriptions to it."""

    def __init__(self, ros, launch, spec: SuiteSpec) -> None:
        self.ros = ros
        self.spec = spec
        self.prefix = spec.namespace.rstrip('/')
        self.launch = RecordingLauncher(launch, f'{self.prefix.strip("/")}-' if self.prefix
                                        else '')
        self.observed = Observed()
        # The tests' safety monitor judges the soak too (commands, state and, on the serial
        # backend, the device's truth; the sensors are judged by this observer itself).
        self.monitor = SafetyMonitor(ros)
        self.safety_violations: list[str] = []
        self.subscriptions = []
        self.load_counts = {'sent': 0, 'accepted': 0, 'refused': 0, 'failed': 0}

    def topic(self, name: str) -> str:
        return f'{self.prefix}/{name}'

    def _subscribe(self) -> None:
        node, o = self.ros.node, self.observed
        self.subscriptions = [
            node.create_subscription(SensorReadings, self.topic('sensors'), o.sensors,
                                     sensor_qos()),
            node.create_subscription(ArmatureCommand, self.topic('cmd/armature_voltage'),
                                     self._on_command, RELIABLE),
            node.create_subscription(ContactEstimate, self.topic('contact'), self._on_contact,
                                     RELIABLE, raw=True),
            node.create_subscription(GripperState, self.topic('state'), self._on_state,
                                     RELIABLE)]
        if self.spec.backend == 'sim':
            self.subscriptions.append(node.create_subscription(
                SimGroundTruth, self.topic('sim/ground_truth'), self._on_truth,
                qos_profile_sensor_data))

    def _on_command(self, message: ArmatureCommand) -> None:
        if self.observed.recording:
            self.observed.commands.append((time.monotonic(), stamp_s(message.header.stamp),
                                           message.voltage))

    def _on_contact(self, _raw: bytes) -> None:
        if self.observed.recording:
            self.observed.contact_count += 1

    def _on_state(self, message: GripperState) -> None:
        self.observed.latest_state = message
        if self.observed.recording:
            self.observed.states.append((time.monotonic(), message.mode, message.opening))
            self.observed.state_log.append((time.monotonic(), message.mode, message.at_target,
                                            message.detail))

    def _on_truth(self, message: SimGroundTruth) -> None:
        if self.observed.recording:
            self.observed.truth_scenarios.add(message.scenario)

    def start(self) -> None:
        self._subscribe()
        spec = self.spec
        self.monitor.watch(spec.namespace, sensors=False)
        rate = f'rate_hz:={float(spec.rate_hz)!r}'
        if spec.backend == 'serial':
            device = VirtualDevice(self.launch, '--rate-hz', f'{spec.rate_hz:g}', '--scenario',
                                   spec.scenario, '--initial-opening',
                                   f'{spec.initial_opening_m!r}')
            self.monitor.watch_device(device, spec.namespace)
            params = ['backend:=serial', f'serial.port:={device.link}', rate]
        else:
            params = ['backend:=sim', f'sim.scenario:={spec.scenario}',
                      f'sim.initial_opening_m:={spec.initial_opening_m!r}', rate]
        start = start_composed if spec.composed else start_suite
        start(self.ros, self.launch, *params, namespace=spec.namespace)
        wait_until(lambda: self.observed.latest_state is not None and
                   self.observed.latest_state.mode == GripperState.IDLE and
                   math.isfinite(self.observed.latest_state.opening), 30.0,
                   f'{self.prefix or "/"}: the controller idle with sensor data')

    def processes(self) -> dict:
        return dict(self.launch.processes)

    def alive(self) -> dict[str, bool]:
        return {name: p.alive() for name, p in self.launch.processes.items()}

    def set_recording(self, on: bool) -> None:
        o = self.observed
        if on:
            o.commands, o.states, o.truth_scenarios, o.contact_count = [], [], set(), 0
            o.sensors.start()
        else:
            o.sensors.stop()
            self.safety_violations = self.monitor.finish()
        o.recording = on

    def close(self) -> None:
        for subscription in self.subscriptions:
            self.ros.drop(subscription)
        self.subscriptions = []

    # load --------------------------------------------------------------------------------
    def command(self, action: str, argument) -> None:
        counts = self.load_counts
        counts['sent'] += 1
        try:
            if action == 'set_opening':
                reply = self.ros.call(SetOpening, self.topic('set_opening'),
                                      SetOpening.Request(opening=argument),
                                      timeout_s=LOAD_CALL_TIMEOUT_S)
            elif action == 'set_force':
                reply = self.ros.call(SetForce, self.topic('set_force'),
                                      SetForce.Request(level=argument,
                                                       expected_width=OBJECT_WIDTH_M),
                                      timeout_s=LOAD_CALL_TIMEOUT_S)
            else:
                reply = self.ros.call(Trigger, self.topic('stop'), Trigger.Request(),
                                      timeout_s=LOAD_CALL_TIMEOUT_S)
        except (TimeoutError, RuntimeError):
            counts['failed'] += 1
            return
        counts['accepted' if reply.success else 'refused'] += 1

    def judge(self, action: str, since_s: float) -> None:
        """Count what became of the request ``action`` sent at ``since_s`` (monotonic)."""
        log = self.observed.state_log
        first = len(log)
        while first > 0 and log[first - 1][0] >= since_s:
            first -= 1
        names, reached_s = _outcome(action, since_s, log[first:])
        self.observed.outcomes.update(names)
        if reached_s is not None:
            self.observed.times_to_goal_s[action].append(reached_s)


class Load:
    """Cycles LOAD_CYCLE on the loaded suites in a thread until stopped."""

    def __init__(self, suites: list[Suite]) -> None:
        self.suites = [s for s in suites if s.spec.loaded]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='load', daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            for action, argument, hold_s in LOAD_CYCLE:
                sent_s = time.monotonic()
                for suite in self.suites:
                    suite.command(action, argument)
                if self._stop.wait(hold_s):
                    return
                for suite in self.suites:
                    suite.judge(action, sent_s)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        """Stop cycling and wait for the thread: it may be in a service call (at most
        LOAD_CALL_BOUND_S per suite); one still running when the process exits would use the
        ROS client after its close."""
        self._stop.set()
        self._thread.join(timeout=LOAD_CALL_BOUND_S * max(1, len(self.suites)))
        if self._thread.is_alive():
            raise RuntimeError('the load thread did not stop (a service call that never '
                               'returned)')


# figures -----------------------------------------------------------------------------------
def _counter_rate(diagnostics: Diagnostics, name: str, key: str) -> float:
    """Rate of a cumulative /diagnostics counter over the recorded window, per second."""
    rows = [(t, float(v[key])) for t, v in diagnostics.history.get(name, []) if key in v]
    if len(rows) < 2 or rows[-1][0] <= rows[0][0]:
        return math.nan
    return (rows[-1][1] - rows[0][1]) / (rows[-1][0] - rows[0][0])


def suite_figures(suite: Suite, diagnostics: Diagnostics, resources: dict, duration_s: float,
                  alive: dict[str, bool]) -> dict:
    o = suite.observed
    sensors = o.sensors.summary(duration_s)
    span = sensors['span']
    commands = sorted(o.commands)
    stamp_intervals = [b[1] - a[1] for a, b in zip(commands, commands[1:], strict=False)]
    arrival_intervals = [b[0] - a[0] for a, b in zip(commands, commands[1:], strict=False)]
    p = suite.prefix
    driver_rate = _counter_rate(diagnostics, f'{p}/gripper_driver: driver', 'samples_published')
    estimator_rate = _counter_rate(diagnostics, f'{p}/contact_estimator: estimator',
                                   'samples_received')
    control_rates = diagnostics.floats(f'{p}/gripper_controller: controller',
                                       'control_rate_hz_achieved')
    modes = [m for _, m, _ in o.states]
    state_openings = [x for _, _, x in o.states if math.isfinite(x)]
    return {
        'namespace': p or '/', 'spec': suite.spec, 'duration_s': duration_s,
        'sensors': sensors,
        'topics': {
            'sensors': (sensors['received'], span, 'sequence span seen here'),
            'contact': (o.contact_count, span, 'one per sample published'),
            'cmd/armature_voltage': (len(commands), span, 'one per sample published'),
            'state': (len(o.states), round(STATE_RATE_HZ * duration_s), '50 Hz x duration'),
        },
        'estimator_sensors_fraction': estimator_rate / driver_rate
        if driver_rate and not math.isnan(driver_rate) else math.nan,
        'driver_rate_hz': driver_rate,
        'control_period_stamps_s': p50_p99_max(stamp_intervals),
        'control_period_arrival_s': p50_p99_max(arrival_intervals),
        'control_rate_hz_diag': statistics.median(control_rates) if control_rates else math.nan,
        'resources': resources, 'alive': alive,
        'max_abs_voltage_v': sensors['max_abs_voltage_v'],
        'over_voltage_samples': 0 if math.isnan(sensors['max_abs_voltage_v']) else sum(
            1 for r in o.sensors.rows if abs(r[3]) > MAX_VOLTAGE_V + 1e-9),
        'fault_samples': sensors['fault_samples'],
        'max_abs_command_v': max((abs(c[2]) for c in commands), default=math.nan),
        'modes_seen': sorted({MODES.get(m, str(m)) for m in modes}),
        'fault_mode_seen': GripperState.FAULT in modes,
        'state_opening_range_m': (min(state_openings), max(state_openings))
        if state_openings else (math.nan, math.nan),
        'truth_scenarios': sorted(o.truth_scenarios),
        'load': dict(suite.load_counts) if suite.spec.loaded else None,
        'outcomes': dict(o.outcomes),
        'safety_violations': suite.safety_violations,
        'peak_true_force_n': suite.monitor.peak_true_force_n(suite.spec.namespace),
        'times_to_goal_s': {action: p50_p99_max(times) for action, times in
                            o.times_to_goal_s.items()},
    }


def crosstalk_checks(ros, suites: list[Suite], figures: list[dict]) -> list[tuple[str, bool]]:
    """(description, passed) for each no-crosstalk check between the suites."""
    checks = []
    for suite, fig in zip(suites, figures, strict=True):
        ns = suite.prefix
        for topic in ('sensors', 'contact', 'state', 'cmd/armature_voltage'):
            namespaces = {info.node_namespace for info in
                          ros.node.get_publishers_info_by_topic(suite.topic(topic))}
            checks.append((f'{ns}/{topic}: publishers only from {ns} (seen {sorted(namespaces)})',
                           namespaces == {ns}))
        s = fig['sensors']
        checks.append((f'{ns}/sensors: one sequence stream (out of order {s["out_of_order"]}, '
                       f'lost {s["lost"]} of {s["span"]})', s['out_of_order'] == 0))
        low, high = s['opening_range_m']
        if suite.spec.loaded:
            checks.append((f'{ns}: moved under the load (opening {1e3 * low:.2f}-'
                           f'{1e3 * high:.2f} mm)', high - low > 0.001))
        else:
            initial = suite.spec.initial_opening_m
            checks.append((f'{ns}: not moved by the other suite\'s commands (opening '
                           f'{1e3 * low:.2f}-{1e3 * high:.2f} mm, initial {1e3 * initial:.1f} mm)',
                           high - low < 0.001 and abs(0.5 * (low + high) - initial) < 0.002))
            checks.append((f'{ns}/state: no motion mode (modes {fig["modes_seen"]})',
                           set(fig['modes_seen']) <= {'IDLE', 'FAULT'}))
        if suite.spec.backend == 'sim':
            checks.append((f'{ns}/sim/ground_truth: own scenario only '
                           f'({fig["truth_scenarios"]})',
                           fig['truth_scenarios'] == [suite.spec.scenario]))
    return checks


def start_baseline(launch, rate_hz: float) -> dict:
    """The bare publisher and relay in BASELINE_NS, by name; waits for the relay's first
    diagnostics elsewhere (run_soak)."""
    return {'bare publisher': launch(str(BENCH / '_bare_publisher.py'), '--rate-hz',
                                     f'{rate_hz:g}', '--namespace', BASELINE_NS,
                                     label='bare-publisher', script=True),
            'bare relay': launch(str(BENCH / '_bare_relay.py'), '--namespace', BASELINE_NS,
                                 label='bare-relay', script=True)}


def run_soak(ros, launch, specs: list[SuiteSpec], duration_s: float, warmup_s: float = 5.0,
             sample_period_s: float = 2.0, progress=print, baseline: bool = False) -> dict:
    """Bring up the suites (and the bare baseline), load them for ``duration_s``, return the
    figures (the processes stay with ``launch``: its owner stops them)."""
    diagnostics = Diagnostics()
    diag_sub = ros.node.create_subscription(DiagnosticArray, '/diagnostics', diagnostics, 100)
    suites = [Suite(ros, launch, spec) for spec in specs]
    bare = {}
    try:
        for suite in suites:
            progress(f'starting {suite.prefix or "/"} ({suite.spec.backend}, '
                     f'{suite.spec.rate_hz:g} Hz, {suite.spec.scenario})')
            suite.start()
        if baseline:
            progress(f'starting {BASELINE_NS} (bare publisher and relay, '
                     f'{specs[0].rate_hz:g} Hz)')
            bare = start_baseline(launch, specs[0].rate_hz)
            wait_until(lambda: f'{BASELINE_NS}/bare_relay: relay' in diagnostics.latest, 30.0,
                       'the bare relay\'s first diagnostics')
        load = Load(suites)
        load.start()
        time.sleep(warmup_s)
        pids = {(s.prefix or '/', name): p.pid for s in suites
                for name, p in s.processes().items()}
        pids.update({(BASELINE_NS, name): p.pid for name, p in bare.items()})
        pids[('', 'observer (this process)')] = os.getpid()
        sampler = ResourceSampler(pids, sample_period_s)
        diagnostics.recording = True
        for suite in suites:
            suite.set_recording(True)
        sampler.start()
        progress(f'measuring for {duration_s:g} s ... ({load_note()})')
        start = time.monotonic()
        time.sleep(duration_s)
        for suite in suites:
            suite.set_recording(False)
        elapsed = time.monotonic() - start
        progress(f'measured ({load_note()})')
        sampler.stop()
        diagnostics.recording = False
        load.stop()
        resources = sampler.summary()
        figures = [suite_figures(
            s, diagnostics, {name: r for (ns, name), r in resources.items()
                             if ns == (s.prefix or '/')}, elapsed, s.alive()) for s in suites]
        checks = crosstalk_checks(ros, suites, figures) if len(suites) > 1 else []
    finally:
        for suite in suites:
            suite.close()
        ros.drop(diag_sub)
    observer = resources[('', 'observer (this process)')]
    per_sample = per_sample_rows(figures, diagnostics, resources) if bare else []
    return {'suites': figures, 'crosstalk': checks, 'observer': observer,
            'duration_s': elapsed, 'per_sample': per_sample}


def _delays_ms(diagnostics: Diagnostics, name: str) -> tuple[float, float, float]:
    """(median p50, worst p99, max) over the per-second ``sample_to_command_ms`` windows."""
    windows = [w for w in map(DelayWindow.parse, diagnostics.values(name, 'sample_to_command_ms'))
               if w is not None]
    if not windows:
        return math.nan, math.nan, math.nan
    return (statistics.median(w[0] for w in windows), max(w[1] for w in windows),
            max(w[2] for w in windows))


def per_sample_rows(figures: list[dict], diagnostics: Diagnostics, resources: dict) -> list:
    """Rows of the per-sample table: each process's CPU per sample of its suite (the suites'
    ``suite_figures``), and for the controller and the relay the share of samples stepped on
    and the delays."""
    relay = f'{BASELINE_NS}/bare_relay: relay'
    relay_hz = diagnostics.floats(relay, 'control_rate_hz_achieved')
    published_hz = diagnostics.floats(f'{BASELINE_NS}/bare_publisher: bare', 'rate_hz_achieved')
    published = statistics.median(published_hz) if published_hz else math.nan
    baseline = {name: r for (ns, name), r in resources.items() if ns == BASELINE_NS}
    cases = [(BASELINE_NS, published, baseline, 'bare relay',
              (statistics.median(relay_hz) if relay_hz else math.nan) / published,
              _delays_ms(diagnostics, relay))]
    for f in figures:
        samples_hz = f['driver_rate_hz']
        stepper = 'composed' if f['spec'].composed else 'controller'
        cases.append((f['namespace'], samples_hz, f['resources'], stepper,
                      f['control_rate_hz_diag'] / samples_hz,
                      _delays_ms(diagnostics, f'{f["namespace"].rstrip("/")}/gripper_controller: '
                                              'controller')))
    relay_us = baseline['bare relay']['cpu_percent'] * 1e4 / published
    rows = []
    for ns, samples_hz, processes, stepper, stepped, delays in cases:
        for name, r in processes.items():
            cpu_us = r['cpu_percent'] * 1e4 / samples_hz
            mine = name == stepper
            rows.append([ns, name, f'{samples_hz:.1f}', f'{cpu_us:.0f}',
                         f'{cpu_us / relay_us:.2f}', f'{100.0 * stepped:.2f}' if mine else '',
                         *([f'{v:.2f}' for v in delays] if mine else ['', '', ''])])
        if ns != BASELINE_NS:
            total = sum(r['cpu_percent'] for r in processes.values())
            rows.append([ns, f'whole suite: {total / 100:.2f} cores', f'{samples_hz:.1f}',
                         f'{total * 1e4 / samples_hz:.0f}', '', '', '', '', ''])
    return rows


def report(result: dict) -> str:
    figures = result['suites']
    out = []
    rows = []
    for f in figures:
        for topic, (received, expected, basis) in f['topics'].items():
            lost = expected - received
            rows.append([f['namespace'], topic, received, expected, lost,
                         f'{100.0 * lost / expected:.2f}' if expected else 'n/a', basis])
        rows.append([f['namespace'], 'sensors -> estimator', '', '', '',
                     f'{100.0 * (1.0 - f["estimator_sensors_fraction"]):.2f}',
                     'estimator samples_received / driver samples_published (diagnostics)'])
    out.append(table(['ns', 'topic', 'received', 'expected', 'lost', 'lost %', 'expected ='],
                     rows, title=f'messages over {result["duration_s"]:.0f} s (as received '
                     'by this process, sensors with a reader depth of 1000, unless noted; '
                     'negative = more than expected)'))
    rows = []
    for f in figures:
        stamps, arrival = f['control_period_stamps_s'], f['control_period_arrival_s']
        rows.append([f['namespace'], *(f'{1e3 * v:.3f}' for v in stamps),
                     *(f'{1e3 * v:.3f}' for v in arrival[1:]),
                     f'{f["control_rate_hz_diag"]:.1f}', f'{f["driver_rate_hz"]:.1f}'])
    out.append(table(['ns', 'p50 ms', 'p99 ms', 'max ms', 'arrival p99 ms', 'arrival max ms',
                      'controller diag Hz', 'driver published Hz'], rows,
                     title='control-loop period (intervals of cmd/armature_voltage header '
                           'stamps; arrival = intervals of their reception here)'))
    rows = []
    for f in figures:
        for name, r in f['resources'].items():
            rows.append([f['namespace'], name, f'{r["cpu_percent"]:.1f}',
                         f'{r["rss_start_kb"] / 1024:.1f}', f'{r["rss_end_kb"] / 1024:.1f}',
                         f'{r["rss_slope_kb_per_min"]:.1f}', r['rss_samples'],
                         'yes' if f['alive'].get(name) else 'NO'])
    obs = result['observer']
    rows.append(['', 'observer (this process)', f'{obs["cpu_percent"]:.1f}',
                 f'{obs["rss_start_kb"] / 1024:.1f}', f'{obs["rss_end_kb"] / 1024:.1f}',
                 f'{obs["rss_slope_kb_per_min"]:.1f}', obs['rss_samples'], 'yes'])
    out.append(table(['ns', 'process', 'CPU % of a core', 'RSS start MB', 'RSS end MB',
                      'RSS slope kB/min', 'samples', 'alive'], rows,
                     title='CPU and memory (/proc; RSS slope by least squares)'))
    rows = []
    for f in figures:
        rows.append([f['namespace'], f'{f["max_abs_voltage_v"]:.3f}', f['over_voltage_samples'],
                     f['fault_samples'], f'{f["max_abs_command_v"]:.3f}',
                     'yes' if f['fault_mode_seen'] else 'no',
                     f'{f["peak_true_force_n"]:.2f}', len(f['safety_violations']),
                     ' '.join(f['modes_seen'])])
    out.append(table(['ns', 'max |V| sensors', f'samples > {MAX_VOLTAGE_V:g} V',
                      'fault samples', 'max |V| commanded', 'FAULT mode', 'peak true force N',
                      'monitor violations', 'modes seen'], rows,
                     title='safety invariants seen (monitor: tests/support/safety_monitor.py, '
                     'device truth on the serial backend)'))
    for f in figures:
        for line in f['safety_violations'][:10]:
            out.append(f'  violation: {line}')
    outcome_names = ('moves at target', 'moves not at target', 'grasps held',
                     'grasps not held', 'timed out', 'stalled', 'unexpected contact')
    rows = [[f['namespace'], *f['load'].values(),
             *(f['outcomes'].get(name, 0) for name in outcome_names)]
            for f in figures if f['load']]
    if rows:
        out.append(table(['ns', 'commands sent', 'accepted', 'refused', 'failed',
                          *outcome_names], rows,
                         title='scripted load (set_opening / set_force MEDIUM / stop) and '
                         'what became of each request in its time (controller states)'))
    rows = [[f['namespace'], action, f'{p50:.2f}', f'{worst:.2f}']
            for f in figures for action, (p50, _, worst) in f['times_to_goal_s'].items()]
    if rows:
        out.append(table(['ns', 'request', 'p50 s', 'max s'], rows,
                         title='time from the request to its goal (set_opening: at target; '
                         'set_force: HOLDING), requests that reached it'))
    if result['per_sample']:
        out.append(table(['ns', 'process', 'samples/s', 'CPU us/sample', 'x bare relay',
                          'samples stepped %', 'sample->command p50 ms', 'p99 ms', 'max ms'],
                         result['per_sample'],
                         title='per sample, beside the bare relay of the same run and executor '
                         f'({os.environ.get("GRIPPER_EXECUTOR", "default")}; delays: the '
                         "nodes' per-second windows, median p50, worst p99, max)"))
    if result['crosstalk']:
        out.append('crosstalk checks:\n' + '\n'.join(
            f'  [{"ok" if passed else "FAIL"}] {text}' for text, passed in result['crosstalk']))
    return '\n\n'.join(out)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=600.0,
                        help='measured seconds (600; after --warmup)')
    parser.add_argument('--warmup', type=float, default=5.0)
    parser.add_argument('--backend', choices=['serial', 'sim'], default='serial',
                        help='serial: virtual_device + serial driver (default); sim: in-process')
    parser.add_argument('--rate-hz', type=float, default=1000.0)
    parser.add_argument('--namespace', default='/gripper', help='single-suite namespace')
    parser.add_argument('--two-namespaces', action='store_true',
                        help='/left (loaded) and /right (idle) side by side, crosstalk checks')
    parser.add_argument('--sample-period', type=float, default=2.0, help='RSS sampling, s')
    parser.add_argument('--domain-id', type=int, default=95)
    parser.add_argument('--composed', action='store_true',
                        help='driver, estimator and controller as nodes of one process '
                             '(ros2 run gripper_bringup composed)')
    parser.add_argument('--baseline', action='store_true',
                        help='also run the bare publisher and relay, print the per-sample table')
    args = parser.parse_args(argv)
    setup_environment(args.domain_id)
    if args.two_namespaces:
        specs = [SuiteSpec('/left', args.backend, args.rate_hz, 'centred', 0.034, True,
                           args.composed),
                 SuiteSpec('/right', args.backend, args.rate_hz, 'none', 0.06, False,
                           args.composed)]
    else:
        specs = [SuiteSpec(args.namespace, args.backend, args.rate_hz,
                           composed=args.composed)]
    ros = RosClient('bench_soak')
    launch = Launcher()
    result = None
    try:
        result = run_soak(ros, launch, specs, args.duration, args.warmup, args.sample_period,
                          progress=lambda text: print(text, flush=True),
                          baseline=args.baseline)
    except KeyboardInterrupt:
        pass    # SIGINT or SIGTERM: stop everything below, report nothing
    finally:
        launch.stop_all()
        ros.close()
    print(f'\nlogs: {launch.log_dir}\n')
    if result is None:
        print('interrupted: no figures; every process it started is stopped', flush=True)
        return
    print(report(result))


if __name__ == '__main__':
    main()
