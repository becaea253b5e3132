"""Start the suite's executables as real subprocesses and stop them cleanly.

A :class:`ManagedProcess` writes its output to a log file, can be stopped with SIGINT then
SIGKILL after a timeout, and its log is attached to a failing test by the conftest hook.
"""
from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

VENV_BIN = pathlib.Path(sys.executable).parent


def executable(name: str) -> str:
    """Path of a console script of the venv the tests run in."""
    path = VENV_BIN / name
    if not path.exists():
        raise FileNotFoundError(f'{name} is not installed in {VENV_BIN}: run make setup')
    return str(path)


class ManagedProcess:
    """One subprocess with its log; ``stop()`` sends SIGINT, then SIGKILL after a timeout.

    Every instance is kept in ``started`` so that :func:`stop_leftovers` can stop those a
    fixture failed to stop (a leaked suite would load the machine and serve its topics to the
    tests after it)."""

    started: list[ManagedProcess] = []

    def __init__(self, name: str, argv: list[str], env: dict[str, str] | None = None,
                 log_dir: pathlib.Path | None = None) -> None:
        self.name = name
        self.argv = argv
        log_dir = log_dir or pathlib.Path(tempfile.mkdtemp(prefix='gripper-test-'))
        self.log_path = log_dir / f'{name}.log'
        self._log = open(self.log_path, 'wb')
        self.process = subprocess.Popen(
            argv, stdout=self._log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            env={**os.environ, **(env or {})}, start_new_session=True)
        self._interrupted = False
        ManagedProcess.started.append(self)

    @property
    def pid(self) -> int:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.poll() is None

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def send(self, sig: int) -> None:
        if self.alive():
            self.process.send_signal(sig)

    def wait(self, timeout_s: float) -> int | None:
        try:
            return self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def interrupt(self) -> None:
        """SIGINT, once: a second one could land in the node's teardown, after its stop
        handler is gone."""
        if self.alive() and not self._interrupted:
            self._interrupted = True
            self.process.send_signal(signal.SIGINT)

    def stop(self, timeout_s: float = 10.0) -> int:
        """SIGINT, wait, then SIGKILL the whole process group; return the exit code."""
        self.interrupt()
        if self.wait(timeout_s) is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(timeout=timeout_s)
        self._log.close()
        return self.process.returncode

    def kill(self) -> None:
        if self.alive():
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(timeout=10.0)


class Launcher:
    """``launch(name, *args, label=..., env=..., script=False)`` -> a started ManagedProcess:
    the tests' ``launch`` fixture and the benchmarks' process starter. ``script=True``: ``name``
    is a Python file run with the venv's interpreter. Log names are unique in ``log_dir``;
    :meth:`stop_all` stops everything started, all at once."""

    def __init__(self, log_dir: pathlib.Path | None = None) -> None:
        self.log_dir = log_dir or pathlib.Path(tempfile.mkdtemp(prefix='gripper-run-'))
        self.processes: list[ManagedProcess] = []

    def __call__(self, name: str, *args: str, label: str | None = None,
                 env: dict[str, str] | None = None, script: bool = False) -> ManagedProcess:
        label = label or f'{pathlib.Path(name).stem}-{len(self.processes)}'
        if any(process.name == label for process in self.processes):
            label = f'{label}-{len(self.processes)}'
        argv = [sys.executable, name, *args] if script else [executable(name), *args]
        process = ManagedProcess(label, argv, env=env, log_dir=self.log_dir)
        self.processes.append(process)
        return process

    def stop_all(self) -> None:
        """Interrupt every process at once (their teardowns overlap), then wait for each."""
        for process in reversed(self.processes):
            process.interrupt()
        for process in reversed(self.processes):
            process.stop()
        self.processes.clear()

def stop_leftovers() -> list[str]:
    """Stop every process of the session still alive; return their names."""
    alive = [process for process in ManagedProcess.started if process.alive()]
    for process in alive:
        process.stop(timeout_s=5.0)
    ManagedProcess.started.clear()
    return [process.name for process in alive]


def wait_until(predicate, timeout_s: float, what: str, period_s: float = 0.05, health=None):
    """Poll ``predicate`` until it returns a truthy value; fail with ``what`` after the timeout.

    ``health`` (optional) is called before each poll and raises if what the wait relies on is
    broken (the test client's :meth:`RosClient.check`), so a dead client fails the wait at once
    instead of at its timeout."""
    deadline = time.monotonic() + timeout_s
    while True:
        if health is not None:
            health()
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f'timed out after {timeout_s:.1f} s waiting for {what}')
        time.sleep(period_s)
