"""The floor under issue 16's goals: the suite's own message traffic, with nothing computed.

Runs bench/_bare_suite.py (bare driver, estimator and controller: the suite's topics, types
and QoS per sample, no serial link, no device, no arithmetic) alone on the machine, as three
processes or ``--composed`` as one, at ``--rate-hz``, and prints what that traffic alone costs
and how often the bare controller answers: CPU per process and in all (cores, and microseconds
per sample), the share of samples the bare controller answered, and its sample-to-command
delay (p50 of the per-second medians, the worst per-second p99, the max), from its
/diagnostics as bench_soak.py reads the controller's. Compare with bench_soak.py's figures for
the real suite at the same rate.

    .venv/bin/python bench/bench_bare_suite.py --rate-hz 500 --duration 30 [--composed]
"""
from __future__ import annotations

import argparse
import pathlib
import time

from bench_soak import _delays_ms
from common import Diagnostics, ResourceSampler, load_note, setup_environment
from diagnostic_msgs.msg import DiagnosticArray

from support.processes import Launcher, wait_until
from support.ros_client import RosClient

BENCH = pathlib.Path(__file__).resolve().parent
NAMESPACE = '/bare'
CONTROLLER_STATUS = f'{NAMESPACE}/bare_controller: relay'


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rate-hz', type=float, default=500.0)
    parser.add_argument('--duration', type=float, default=30.0)
    parser.add_argument('--warmup', type=float, default=5.0)
    parser.add_argument('--composed', action='store_true')
    parser.add_argument('--joints-every', type=int, default=1,
                        help='the bare controller publishes joint_states every N samples (1: '
                             'every sample, as the controller does)')
    parser.add_argument('--domain-id', type=int, default=96)
    args = parser.parse_args()
    setup_environment(args.domain_id)
    ros = RosClient('bench_bare_suite')
    launch = Launcher()
    script = str(BENCH / '_bare_suite.py')
    common_args = ('--namespace', NAMESPACE, '--rate-hz', str(args.rate_hz),
                   '--joints-every', str(args.joints_every))
    diagnostics = Diagnostics()
    ros.node.create_subscription(DiagnosticArray, '/diagnostics', diagnostics, 100)
    try:
        if args.composed:
            processes = {'bare suite (composed)': launch(script, '--composed', *common_args,
                                                         label='bare-suite', script=True)}
        else:
            processes = {role: launch(script, '--role', role, *common_args,
                                      label=f'bare-{role}', script=True)
                         for role in ('controller', 'estimator', 'driver')}
        wait_until(lambda: CONTROLLER_STATUS in diagnostics.latest, 30.0,
                   "the bare controller's first diagnostics")
        time.sleep(args.warmup)
        sampler = ResourceSampler({name: p.pid for name, p in processes.items()})
        diagnostics.recording = True
        sampler.start()
        print(f'measuring {args.duration:g} s at {args.rate_hz:g} Hz '
              f'({"composed" if args.composed else "three processes"}; {load_note()})',
              flush=True)
        time.sleep(args.duration)
        sampler.stop()
        diagnostics.recording = False
        resources = sampler.summary()
    finally:
        launch.stop_all()
        ros.close()
    total = sum(r['cpu_percent'] for r in resources.values())
    print(f'load after: {load_note()}')
    for name, r in resources.items():
        print(f'  {name:24s} {r["cpu_percent"]:6.1f} % of a core, '
              f'{r["cpu_percent"] * 1e4 / args.rate_hz:6.0f} us per sample')
    print(f'  {"all":24s} {total / 100.0:6.2f} cores, '
          f'{total * 1e4 / args.rate_hz:6.0f} us per sample')
    steps = diagnostics.floats(CONTROLLER_STATUS, 'control_rate_hz_achieved')
    p50, p99, worst = _delays_ms(diagnostics, CONTROLLER_STATUS)
    mean_steps = sum(steps) / len(steps) if steps else float('nan')
    print(f'  bare controller answered {100.0 * mean_steps / args.rate_hz:.1f} % of samples; '
          f'sample -> command p50 {p50:.2f} / p99 {p99:.2f} / max {worst:.2f} ms')


if __name__ == '__main__':
    main()
