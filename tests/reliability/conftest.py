"""Fixtures of the reliability tests: a fresh serial suite per fault test (``rig``, ``suite``)."""
from __future__ import annotations

import time

import pytest

from support.reliability import GRASP_DEVICE_ARGS, DiagnosticsWatch, Rig, watched_serial_suite


@pytest.fixture
def rig(ros, launch, safety_monitor):
    """A fresh suite for each test: a fault (or a killed process) of one test cannot leak into
    the next. The safety monitor takes the truth (force on the object) from the device."""
    device, processes, gripper = watched_serial_suite(ros, launch, safety_monitor,
                                                      *GRASP_DEVICE_ARGS)
    return Rig(device, processes, gripper, DiagnosticsWatch(ros), launch)


@pytest.fixture
def suite(rig):
    """The rig at ``START_M``, IDLE, at 0 V, before and after the test."""
    for name, process in rig.processes.items():
        assert process.alive(), f'{name} died before the test'
    time.sleep(0.3)   # the safety monitor's subscriptions are matched before anything moves
    rig.recover()
    rig.gripper.state.clear()
    rig.gripper.sensors.clear()
    yield rig
    rig.recover()
