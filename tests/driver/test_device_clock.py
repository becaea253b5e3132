"""DeviceClock: sample stamps from the device's clock, not from when a reader got to them."""
from __future__ import annotations

import pytest

from gripper_driver.device_clock import DeviceClock


def test_a_frame_read_late_keeps_the_time_it_was_taken():
    clock = DeviceClock()
    # device time 0, 1, 2 ms; the host reads them 0.5 ms after, then the third 80 ms late
    assert clock.host_time_s(0, 100.0005) == pytest.approx(100.0005)
    assert clock.host_time_s(1000, 100.0015) == pytest.approx(100.0015)
    assert clock.host_time_s(2000, 100.0820) == pytest.approx(100.0025)


def test_the_frame_that_waited_least_sets_the_offset():
    clock = DeviceClock()
    clock.host_time_s(0, 100.010)                   # waited 10 ms
    assert clock.host_time_s(1000, 100.002) == pytest.approx(100.002)   # waited 1 ms
    assert clock.host_time_s(2000, 100.050) == pytest.approx(100.003, abs=1e-6)


def test_a_stamp_is_never_later_than_its_reception_and_a_slow_device_is_followed():
    clock = DeviceClock(drift_ppm=100.0)
    clock.host_time_s(0, 0.0)
    # the device clock runs 50 ppm slow: over 100 s the offset must rise by 5 ms
    stamp = 0.0
    for k in range(1, 101):
        received = k * (1.0 + 50e-6)
        stamp = clock.host_time_s(k * 1_000_000, received)
        assert stamp <= received
    assert stamp == pytest.approx(100.0 * (1.0 + 50e-6), abs=1e-5)


def test_a_device_restart_restarts_the_mapping():
    clock = DeviceClock()
    clock.host_time_s(5_000_000, 105.0)
    assert clock.host_time_s(1000, 200.0011) == pytest.approx(200.0011)
