"""Bring the suite up as supervised processes (``gripper up``). ROS-free.

Each node runs as its own process (real DDS between them). A process that dies is reported
and restarted after a back-off; Ctrl-C (SIGINT) or SIGTERM stops the nodes together (SIGINT,
SIGKILL after a timeout), then what serves them (``stop_last``: the virtual device), so the
driver commands 0 V to a device that is still there to receive it.
"""
from __future__ import annotations

import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

from gripper_common.stop_signals import StopSignals

RESTART_BACKOFF_S = (0.5, 1.0, 2.0, 5.0)
STOP_TIMEOUT_S = 10.0


@dataclass
class ProcessSpec:
    """One supervised program: its name for messages and its command line."""

    name: str
    argv: list[str]
    ready_file: str | None = None   # wait for this path to exist before starting the next
    stop_last: bool = False          # serves the others: stopped once they have stopped


@dataclass
class SuiteOptions:
    backend: str = 'virtual'          # virtual (virtual_device + serial), sim, serial
    port: str | None = None
    namespace: str = '/gripper'
    params_file: str | None = None
    scenario: str = 'centred'
    rate_hz: float | None = None
    extra_driver_params: list[str] = field(default_factory=list)
    composed: bool = False            # driver, estimator, controller as one process
    plant_unit: int = -1              # virtual backend: a drawn unit (gripper_sim.units)


def _bin(name: str) -> str:
    local = pathlib.Path(sys.executable).with_name(name)
    return str(local) if local.exists() else (shutil.which(name) or name)


def suite_processes(options: SuiteOptions, workdir: str) -> list[ProcessSpec]:
    """The command lines of the suite for these options."""
    ros_args = ['--ros-args', '-r', f'__ns:={options.namespace}']
    if options.params_file:
        ros_args += ['--params-file', options.params_file]
    driver_params = list(options.extra_driver_params)
    if options.rate_hz:
        driver_params.append(f'rate_hz:={options.rate_hz}')
    specs: list[ProcessSpec] = []
    if options.backend == 'virtual':
        link = os.path.join(workdir, 'gripper_tty')
        device_args = ['--link', link, '--scenario', options.scenario,
                       '--control', os.path.join(workdir, 'gripper_control.sock')]
        if options.rate_hz:
            device_args += ['--rate-hz', str(options.rate_hz)]
        if options.plant_unit >= 0:
            device_args += ['--plant-unit', str(options.plant_unit)]
        specs.append(ProcessSpec('virtual_device', [_bin('virtual_device'), *device_args],
                                 ready_file=link, stop_last=True))
        driver_params += ['backend:=serial', f'serial.port:={link}']
    elif options.plant_unit >= 0:
        raise ValueError('--plant-unit needs the virtual backend')
    elif options.backend == 'serial':
        if not options.port:
            raise ValueError('--backend serial needs --port DEV')
        driver_params += ['backend:=serial', f'serial.port:={options.port}']
    elif options.backend == 'sim':
        driver_params += ['backend:=sim', f'sim.scenario:={options.scenario}']
    else:
        raise ValueError(f'unknown backend {options.backend!r}: use virtual, sim or serial')
    param_args = [arg for param in driver_params for arg in ('-p', param)]
    if options.composed:   # the driver's parameters reach the other two, which ignore them
        specs.append(ProcessSpec('composed', [_bin('composed'), *ros_args, *param_args]))
        return specs
    specs.append(ProcessSpec('driver', [_bin('driver'), *ros_args, *param_args]))
    specs.append(ProcessSpec('estimator', [_bin('estimator'), *ros_args]))
    specs.append(ProcessSpec('controller', [_bin('controller'), *ros_args]))
    return specs


class ProcessGroup:
    """Starts, watches and stops a list of processes."""

    def __init__(self, specs: list[ProcessSpec], log=print, log_dir: str | None = None) -> None:
        self.specs = specs
        self.log = log
        self.log_dir = log_dir
        self.processes: dict[str, subprocess.Popen] = {}
        self.restarts: dict[str, int] = {spec.name: 0 for spec in specs}
        self._next_start: dict[str, float] = {}

    def _start(self, spec: ProcessSpec) -> None:
        output = None
        if self.log_dir:
            output = open(os.path.join(self.log_dir, f'{spec.name}.log'), 'ab')
        self.processes[spec.name] = subprocess.Popen(
            spec.argv, stdout=output, stderr=subprocess.STDOUT if output else None,
            stdin=subprocess.DEVNULL, start_new_session=True)
        self.log(f'[gripper up] started {spec.name} (pid {self.processes[spec.name].pid})')

    def start_all(self, ready_timeout_s: float = 15.0) -> None:
        for spec in self.specs:
            self._start(spec)
            if spec.ready_file:
                deadline = time.monotonic() + ready_timeout_s
                while not os.path.exists(spec.ready_file):
                    if self.processes[spec.name].poll() is not None or \
                            time.monotonic() > deadline:
                        raise RuntimeError(f'{spec.name} did not come up')
                    time.sleep(0.05)

    def watch_once(self) -> None:
        """Report and restart processes that died (with back-off)."""
        now = time.monotonic()
        for spec in self.specs:
            process = self.processes.get(spec.name)
            if process is None or process.poll() is None:
                continue
            if spec.name not in self._next_start:
                count = self.restarts[spec.name]
                delay = RESTART_BACKOFF_S[min(count, len(RESTART_BACKOFF_S) - 1)]
                self.log(f'[gripper up] {spec.name} exited with code {process.returncode}; '
                         f'restarting in {delay:g} s')
                self._next_start[spec.name] = now + delay
            elif now >= self._next_start.pop(spec.name):
                self.restarts[spec.name] += 1
                self._start(spec)

    def stop_all(self) -> None:
        last = {spec.name for spec in self.specs if spec.stop_last}
        for wave in ([n for n in self.processes if n not in last],
                     [n for n in self.processes if n in last]):
            for name in wave:
                if self.processes[name].poll() is None:
                    self.processes[name].send_signal(signal.SIGINT)
            for name in wave:
                self._wait_stopped(name)
        self.log('[gripper up] all processes stopped')

    def _wait_stopped(self, name: str) -> None:
        process = self.processes[name]
        try:
            code = process.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.log(f'[gripper up] {name} did not stop on SIGINT; killing it')
            os.killpg(process.pid, signal.SIGKILL)
            code = process.wait(timeout=5.0)
        if code != 0:
            self.log(f'[gripper up] {name} stopped with exit code {code}')


def run_suite(options: SuiteOptions, log=print) -> int:
    """``gripper up``: start the suite and supervise it until SIGINT/SIGTERM."""
    workdir = tempfile.mkdtemp(prefix='gripper-suite-')
    processes = ProcessGroup(suite_processes(options, workdir), log=log)
    with StopSignals() as stop:
        try:
            processes.start_all()
            log(f'[gripper up] suite running in namespace {options.namespace} '
                f'(backend {options.backend}); Ctrl-C stops it')
            while not stop.event.wait(0.2):
                processes.watch_once()
        except RuntimeError as error:
            log(f'[gripper up] {error}')
            return 1
        finally:
            processes.stop_all()
            shutil.rmtree(workdir, ignore_errors=True)
    return 0
