"""Fixtures of the reliability tests: a module-scoped launcher (one suite per test module)."""
from __future__ import annotations

import pathlib
import sys

import pytest

from support.processes import ManagedProcess, executable


@pytest.fixture(scope='module')
def module_launch(tmp_path_factory):
    """Like ``launch``, for processes that live as long as the test module."""
    processes: list[ManagedProcess] = []
    log_dir = tmp_path_factory.mktemp('module-processes')

    def start(name: str, *args: str, label: str | None = None, script: bool = False):
        label = label or f'{pathlib.Path(name).stem}-{len(processes)}'
        argv = [sys.executable, name, *args] if script else [executable(name), *args]
        process = ManagedProcess(label, argv, log_dir=log_dir)
        processes.append(process)
        return process

    start.processes = processes
    yield start
    for process in reversed(processes):
        process.stop()
