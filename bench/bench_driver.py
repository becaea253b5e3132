"""Driver benchmark: publish rate, stamp jitter and latency of ``sensors``, against a bare rclpy
publisher measured the same way in the same run. Printed, never asserted.

For each rate (500 and 1000 Hz by default) three cases, one after the other, each its own
processes under its own namespace:

- ``bare``: bench/_bare_publisher.py, a node that only publishes SensorReadings on a timer
  (the rclpy/DDS cost alone: the baseline);
- ``sim``: the driver with the in-process simulator (``backend:=sim``);
- ``serial``: the driver (``backend:=serial``) reading ``virtual_device`` over a pty.

This process subscribes (sensor-data QoS) and measures, over ``--duration`` seconds after a
warm-up: the received rate; sequence gaps; the interval between consecutive samples' stamps
(p50/p99/max, consecutive sequence numbers only); the latency from the sample's stamp
(header.stamp, wall clock at sampling) to reception here (p50/p99/max), with the
sensor-data QoS of the nodes (best effort, depth 5; ``--reader-depth``); the publisher's own
``/diagnostics`` (rate_hz_achieved: median of the 1 s windows; max_loop_period_s: largest);
and the CPU of the publishing processes (% of one core, /proc/<pid>/stat).

    .venv/bin/python bench/bench_driver.py --duration 10
"""
from __future__ import annotations

import argparse
import statistics
import time

from common import (
    REPO,
    Diagnostics,
    SensorStats,
    cpu_seconds,
    load_note,
    ms,
    sensor_qos,
    setup_environment,
    table,
)
from diagnostic_msgs.msg import DiagnosticArray

from gripper_msgs.msg import SensorReadings
from support.processes import Launcher
from support.ros_client import RosClient
from support.suite import VirtualDevice

BARE_PUBLISHER = str(REPO / 'bench' / '_bare_publisher.py')
KINDS = ('bare', 'sim', 'serial')


def start_case(launch, kind: str, rate_hz: float, namespace: str) -> dict:
    """Start one case's processes; return them by role (``publisher`` publishes sensors)."""
    if kind == 'bare':
        return {'publisher': launch(BARE_PUBLISHER, '--rate-hz', f'{rate_hz:g}',
                                    '--namespace', namespace, label='bare', script=True)}
    processes = {}
    params = ['backend:=sim'] if kind == 'sim' else []
    if kind == 'serial':
        device = VirtualDevice(launch, '--rate-hz', f'{rate_hz:g}')
        params = ['backend:=serial', f'serial.port:={device.link}']
    args = ['--ros-args', '-r', f'__ns:={namespace}']
    for param in [*params, f'rate_hz:={float(rate_hz)!r}']:
        args += ['-p', param]
    processes['publisher'] = launch('driver', *args, label=f'driver-{kind}')
    if kind == 'serial':
        processes['virtual_device'] = device.process
    return processes


def run_case(ros, diagnostics: Diagnostics, kind: str, rate_hz: float, duration_s: float,
             warmup_s: float, reader_depth: int) -> dict:
    namespace = f'/bench_{kind}_{int(rate_hz)}'
    stats = SensorStats()
    subscription = ros.node.create_subscription(SensorReadings, f'{namespace}/sensors', stats,
                                                sensor_qos(reader_depth))
    launch = Launcher()
    try:
        processes = start_case(launch, kind, rate_hz, namespace)
        deadline = time.monotonic() + 60.0
        while not stats.first_seen.wait(0.2):
            for process in processes.values():
                if not process.alive():
                    raise RuntimeError(f'{process.name} exited:\n{process.log()[-3000:]}')
            if time.monotonic() > deadline:
                raise TimeoutError(f'no {namespace}/sensors after 60 s')
        time.sleep(warmup_s)
        pids = {role: p.pid for role, p in processes.items()}
        cpu_start = {role: cpu_seconds(pid) for role, pid in pids.items()}
        diagnostics.history.clear()
        diagnostics.recording = True
        stats.start()
        start = time.monotonic()
        time.sleep(duration_s)
        stats.stop()
        elapsed = time.monotonic() - start
        diagnostics.recording = False
        cpu = {role: 100.0 * (cpu_seconds(pid) - cpu_start[role]) / elapsed
               for role, pid in pids.items()}
        alive = all(p.alive() for p in processes.values())
    finally:
        launch.stop_all()
        ros.drop(subscription)
    prefix = f'{namespace}/'
    rates = [float(v['rate_hz_achieved']) for name, rows in diagnostics.history.items()
             if name.startswith(prefix) for _, v in rows if 'rate_hz_achieved' in v]
    periods = [float(v['max_loop_period_s']) for name, rows in diagnostics.history.items()
               if name.startswith(prefix) for _, v in rows if 'max_loop_period_s' in v]
    return {'kind': kind, 'rate_hz': rate_hz, 'sensors': stats.summary(elapsed),
            'diag_rate_hz': statistics.median(rates) if rates else float('nan'),
            'diag_max_period_s': max(periods) if periods else float('nan'),
            'cpu': cpu, 'alive': alive, 'duration_s': elapsed}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=10.0, help='seconds per case (10)')
    parser.add_argument('--warmup', type=float, default=2.0,
                        help='seconds after the first sample before measuring (2)')
    parser.add_argument('--rates', type=float, nargs='+', default=[500.0, 1000.0])
    parser.add_argument('--cases', nargs='+', choices=KINDS, default=list(KINDS))
    parser.add_argument('--reader-depth', type=int, default=5,
                        help='history depth of this subscriber (5: the sensor-data QoS the '
                             'controller and estimator use; deeper queues trade loss for '
                             'latency)')
    parser.add_argument('--domain-id', type=int, default=94)
    args = parser.parse_args(argv)
    setup_environment(args.domain_id)
    ros = RosClient('bench_driver')
    diagnostics = Diagnostics()
    ros.node.create_subscription(DiagnosticArray, '/diagnostics', diagnostics, 100)
    results = []
    print(f'start: {load_note()}', flush=True)
    try:
        for rate_hz in args.rates:
            for kind in args.cases:
                print(f'running {kind} at {rate_hz:g} Hz for {args.duration:g} s ...',
                      flush=True)
                results.append(run_case(ros, diagnostics, kind, rate_hz, args.duration,
                                        args.warmup, args.reader_depth))
    except KeyboardInterrupt:
        # SIGINT or SIGTERM: the case's processes are stopped; report the finished cases.
        print('interrupted', flush=True)
    finally:
        ros.close()
    print(f'end: {load_note()}')
    rows = []
    for r in results:
        s = r['sensors']
        rows.append([
            r['kind'], f"{r['rate_hz']:g}", f"{s['rate_hz']:.1f}",
            f"{100.0 * s['lost_fraction']:.2f}", *(ms(v) for v in s['interval_s']),
            *(ms(v) for v in s['latency_s']), f"{r['diag_rate_hz']:.1f}",
            ms(r['diag_max_period_s']),
            ' + '.join(f"{v:.0f}" for v in r['cpu'].values()),
            'yes' if r['alive'] else 'NO'])
    print()
    print(table(['case', 'target Hz', 'rx Hz', 'lost %', 'ivl p50 ms', 'ivl p99 ms',
                 'ivl max ms', 'lat p50 ms', 'lat p99 ms', 'lat max ms', 'diag Hz',
                 'diag max period ms', 'CPU %', 'alive'], rows,
                title=f'sensors as received by a subscriber in this process (best effort, '
                      f'reader depth {args.reader_depth}), {args.duration:g} s per case '
                      '(ivl: interval '
                      'between consecutive samples\' stamps; lat: stamp -> reception; '
                      'diag: the publisher\'s own /diagnostics; '
                      'CPU: % of one core, publisher [+ virtual_device])'))
    by_rate = {}
    for r in results:
        by_rate.setdefault(r['rate_hz'], {})[r['kind']] = r
    lines = []
    for rate_hz, cases in by_rate.items():
        bare = cases.get('bare')
        if bare is None:
            continue
        for kind in ('sim', 'serial'):
            case = cases.get(kind)
            if case is None:
                continue
            lines.append(
                f"  {rate_hz:g} Hz {kind}: latency p50 "
                f"{ms(case['sensors']['latency_s'][0] - bare['sensors']['latency_s'][0])} ms, "
                f"p99 {ms(case['sensors']['latency_s'][1] - bare['sensors']['latency_s'][1])} "
                f"ms, interval p99 "
                f"{ms(case['sensors']['interval_s'][1] - bare['sensors']['interval_s'][1])} ms, "
                f"CPU {case['cpu']['publisher'] - bare['cpu']['publisher']:+.0f} % "
                'of a core (driver process only)')
    if lines:
        print('\nthe driver\'s cost over the bare publisher (difference of the figures above):')
        print('\n'.join(lines))


if __name__ == '__main__':
    main()
