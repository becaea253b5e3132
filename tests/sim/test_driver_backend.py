"""The driver's sim backend on its own (no ROS): the simulated board's watchdog.

A driver process stalled by a loaded machine calls neither ``poll`` nor ``apply_voltage``;
the next ``poll`` integrates the whole gap. Like virtual_device (and a real board), the
simulated board keeps the last voltage only ``sim.watchdog_s`` after it was applied. Found
by the safety monitor: a driver stalled 0.43 s at 1 kHz reported 24 V 0.43 s after its last
command.
"""
from __future__ import annotations

import pytest

from gripper_description.description import GripperDescription
from gripper_sim.driver_backend import SimBackend

START_M = 0.05


def _backend(watchdog_s: float) -> SimBackend:
    backend = SimBackend(GripperDescription.default(), 500.0, {
        'sim.scenario': 'none', 'sim.seed': 0, 'sim.ideal': False, 'sim.unit': -1,
        'sim.initial_opening_m': START_M, 'sim.watchdog_s': watchdog_s})
    backend.open()
    return backend


def _travel_after_stall_m(backend: SimBackend, stall_s: float) -> tuple[float, float]:
    """Close at -24 V, stall ``stall_s``; (distance travelled, voltage of the next sample)."""
    backend.poll(100.0)
    backend.apply_voltage(-24.0)
    sample = backend.poll(100.0 + stall_s)[-1]
    return START_M - backend.simulator.truth.opening_m, sample.armature_voltage_v


def test_a_stalled_driver_powers_the_motor_only_until_the_watchdog():
    travelled_m, voltage_v = _travel_after_stall_m(_backend(0.25), 0.45)
    free_m, _ = _travel_after_stall_m(_backend(0.0), 0.45)
    limited_m, _ = _travel_after_stall_m(_backend(0.0), 0.25)
    assert voltage_v == 0.0
    assert travelled_m < free_m
    # powered for 0.25 s, then coasting: a little more than 0.25 s at -24 V, far less than 0.45
    assert limited_m <= travelled_m < limited_m + 0.5 * (free_m - limited_m)


def test_a_driver_that_keeps_applying_keeps_the_motor_powered():
    backend = _backend(0.25)
    backend.poll(100.0)
    for k in range(1, 51):   # 0.5 s of ticks at 100 Hz
        backend.apply_voltage(-24.0)
        sample = backend.poll(100.0 + 0.01 * k)[-1]
    assert sample.armature_voltage_v == pytest.approx(-24.0)


def test_the_lease_stops_the_motor_before_the_watchdog():
    """The driver leases each voltage for what is left of its command timeout."""
    leased = _backend(0.25)
    leased.poll(100.0)
    leased.apply_voltage(-24.0, lease_s=0.05)
    sample = leased.poll(100.3)[-1]
    watchdog_only = _backend(0.25)
    watchdog_only.poll(100.0)
    watchdog_only.apply_voltage(-24.0)
    watchdog_only.poll(100.3)
    assert sample.armature_voltage_v == 0.0
    assert START_M - leased.simulator.truth.opening_m < \
        START_M - watchdog_only.simulator.truth.opening_m
