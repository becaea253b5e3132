"""Log discipline of a running suite, as a lab sees it: ``gripper up`` on the virtual device,
idle, then a MEDIUM grasp of the 3 cm object held, then SIGTERM.

Prints the lines each node wrote during the idle and during the hold (the goal: fewer than
20 per node in 10 minutes each), the modes the controller passed through while holding, and
how ``gripper up`` ended (exit code, tracebacks). The lines are counted from the suite's own
output, one logger name per node (``[INFO] [stamp] [name]: ...``); ``gripper up``'s own
lines and anything unattributed are counted apart.

    .venv/bin/python bench/bench_quiet_hold.py --idle-s 600 --hold-s 600
"""
from __future__ import annotations

import argparse
import collections
import re
import signal
import subprocess
import sys
import threading
import time

from common import REPO, load_note, setup_environment

GRIPPER = str(REPO / '.venv' / 'bin' / 'gripper')
NAMESPACE = '/quiet_hold'
LOGGER = re.compile(r'^\[(?:DEBUG|INFO|WARN|ERROR|FATAL)\] \[[0-9.]+\] \[([^\]]+)\]')


class StampedOutput:
    """Reads a process's output in a thread and keeps each line with its arrival time."""

    def __init__(self, stream) -> None:
        self.lines: list[tuple[float, str]] = []
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for raw in stream:
            with self._lock:
                self.lines.append((time.monotonic(), raw.rstrip('\n')))

    def between(self, start_s: float, end_s: float) -> list[str]:
        with self._lock:
            return [line for stamp, line in self.lines if start_s <= stamp < end_s]

    def join(self, timeout_s: float) -> None:
        self._thread.join(timeout_s)


def source_of(line: str) -> str:
    match = LOGGER.match(line)
    if match:
        return match.group(1)
    if line.startswith('[gripper up]'):
        return 'gripper up'
    return '(unattributed)'


def gripper(*args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([GRIPPER, '--namespace', NAMESPACE, '--timeout', '10', *args],
                          capture_output=True, text=True, timeout=timeout_s)


def wait_serving(process: subprocess.Popen, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while gripper('status').returncode != 0:
        if process.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError('gripper up did not come up')
        time.sleep(1.0)


def wait_holding(timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while 'mode: HOLDING' not in gripper('status').stdout:
        if time.monotonic() > deadline:
            raise RuntimeError('the grasp did not reach HOLDING')
        time.sleep(0.5)


def controller_modes(lines: list[str]) -> collections.Counter:
    """The controller's mode-change lines of a phase, by the mode entered."""
    modes = collections.Counter()
    for line in lines:
        if source_of(line).endswith('gripper_controller'):
            match = re.search(r'\b(IDLE|POSITIONING|APPROACHING|FORCE_CONTROL|HOLDING|'
                              r'STOPPED_ON_CONTACT|FAULT)\b', line)
            if match:
                modes[match.group(1)] += 1
    return modes


def print_phase_table(phases: dict[str, list[str]], all_lines: list[str]) -> None:
    """Lines per source and phase; every source that wrote anything in the run has a row."""
    sources = sorted({source_of(line) for line in all_lines})
    names = list(phases)
    print(f'| lines written by | {" | ".join(names)} |')
    print(f'|---|{"---|" * len(names)}')
    for source in sources:
        counts = [sum(1 for line in phases[name] if source_of(line) == source) for name in names]
        print(f'| {source} | {" | ".join(str(c) for c in counts)} |')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--idle-s', type=float, default=600.0)
    parser.add_argument('--hold-s', type=float, default=600.0)
    parser.add_argument('--domain', type=int, default=61)
    parser.add_argument('--show', type=int, default=10,
                        help='print the first N lines of the idle and of the hold')
    args = parser.parse_args()
    setup_environment(args.domain)
    print(f'# bench_quiet_hold: idle {args.idle_s:g} s, hold {args.hold_s:g} s; {load_note()}')
    process = subprocess.Popen([GRIPPER, '--namespace', NAMESPACE, 'up', '--backend', 'virtual',
                                '--scenario', 'centred'], stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, start_new_session=True)
    output = StampedOutput(process.stdout)
    try:
        wait_serving(process, 90.0)
        idle_start = time.monotonic()
        time.sleep(args.idle_s)
        idle_end = time.monotonic()
        reply = gripper('set-force', '--level', 'medium', '--width', '0.03')
        print(f'set-force: exit {reply.returncode}: {reply.stdout.strip()} {reply.stderr.strip()}')
        wait_holding(60.0)   # the close and the settling are the grasp, not the hold
        hold_start = time.monotonic()
        time.sleep(args.hold_s)
        hold_end = time.monotonic()
        status = gripper('status')
        print('status at the end of the hold:')
        print('\n'.join('  ' + line for line in status.stdout.splitlines()))
        process.send_signal(signal.SIGTERM)
        stopped_s = time.monotonic()
        code = process.wait(60.0)
        output.join(5.0)
    finally:
        if process.poll() is None:
            process.kill()
    stop_lines = output.between(stopped_s, float('inf'))
    phases = {f'idle {args.idle_s:g} s': output.between(idle_start, idle_end),
              f'hold {args.hold_s:g} s': output.between(hold_start, hold_end),
              'SIGTERM to exit': stop_lines}
    print_phase_table(phases, [line for _, line in output.lines])
    hold_lines = phases[f'hold {args.hold_s:g} s']
    modes = dict(controller_modes(hold_lines)) or 'none'
    print(f'controller mode changes during the hold: {modes}')
    for phase, lines in (('idle', phases[f'idle {args.idle_s:g} s']), ('hold', hold_lines)):
        for line in lines[:args.show]:
            print(f'  {phase}: {line}')
    tracebacks = sum('Traceback' in line for _, line in output.lines)
    stopped = any('all processes stopped' in line for line in stop_lines)
    print(f'gripper up on SIGTERM: exit code {code} after {time.monotonic() - stopped_s:.1f} s, '
          f'{tracebacks} tracebacks in its output, "all processes stopped" '
          f'{"seen" if stopped else "MISSING"}')
    return 0 if code == 0 and tracebacks == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
