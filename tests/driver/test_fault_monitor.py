"""SensorFaultMonitor: every cause is detected, reported, and clears when it is gone."""
from __future__ import annotations

import numpy as np
import pytest

from gripper_common.reasons import parse_coded
from gripper_driver.calibration import RawSample
from gripper_driver.fault_monitor import FaultConfig, SensorFault, SensorFaultMonitor

RNG = np.random.default_rng(0)


def raw(sequence: int, counts: int = 500, codes=None) -> RawSample:
    codes = RNG.integers(-50, 50, 8) if codes is None else np.asarray(codes)
    return RawSample(sequence=sequence, stamp_s=0.0, potentiometer_counts=counts,
                     strain_codes=codes)


@pytest.fixture
def monitor() -> SensorFaultMonitor:
    return SensorFaultMonitor(FaultConfig(stale_timeout_s=0.1, frozen_samples=10,
                                          recovery_s=0.2))


def feed(monitor, samples, start_s=0.0, dt=0.002):
    t = start_s
    for sample in samples:
        monitor.observe(sample, t)
        monitor.update(t, True)
        t += dt
    return t


def test_healthy_stream_has_no_fault(monitor):
    feed(monitor, [raw(i) for i in range(100)])
    assert not monitor.active and monitor.code is None and monitor.reason == ''


def test_stale_data(monitor):
    t = feed(monitor, [raw(i) for i in range(10)])
    assert monitor.update(t + 0.2, True)
    assert monitor.code == SensorFault.STALE


def test_link_lost_and_recovery(monitor):
    t = feed(monitor, [raw(i) for i in range(10)])
    assert monitor.update(t, False, 'port closed')
    assert monitor.code == SensorFault.LINK_LOST and 'port closed' in monitor.detail
    t = feed(monitor, [raw(i) for i in range(10, 200)], start_s=t)
    assert not monitor.active and monitor.fault_count == 1


def test_saturated_gauge(monitor):
    codes = [0, 0, 32767, 0, 0, 0, 0, 0]
    feed(monitor, [raw(1, codes=codes)])
    assert monitor.active and monitor.code == SensorFault.SATURATED
    assert 'gauge 3 ' in monitor.detail      # names the gauge


def test_potentiometer_out_of_range(monitor):
    feed(monitor, [raw(1, counts=2000)])
    assert monitor.active and monitor.code == SensorFault.POTENTIOMETER_OUT_OF_RANGE
    assert '2000' in monitor.detail


def test_frozen_sample(monitor):
    frozen = raw(1)
    feed(monitor, [RawSample(i, 0.0, 500, frozen.strain_codes) for i in range(20)])
    assert monitor.active and monitor.code == SensorFault.FROZEN


def test_stuck_gauge_while_others_vary(monitor):
    samples = []
    for i in range(20):
        codes = RNG.integers(-50, 50, 8)
        codes[4] = 17
        samples.append(raw(i, codes=codes))
    feed(monitor, samples)
    assert monitor.active and monitor.code == SensorFault.GAUGE_STUCK
    assert 'gauge 5 ' in monitor.detail


def test_constant_potentiometer_alone_is_not_a_fault(monitor):
    feed(monitor, [raw(i, counts=300) for i in range(100)])
    assert not monitor.active


def test_before_the_first_sample_motion_is_blocked_without_a_fault_count(monitor):
    assert monitor.update(0.0, True) and monitor.code == SensorFault.NO_SAMPLE
    monitor.observe(raw(1), 0.001)
    assert not monitor.update(0.001, True)
    assert monitor.fault_count == 0


def test_a_sample_without_eight_channels(monitor):
    feed(monitor, [raw(1, codes=[0, 1, 2])])
    assert monitor.active and monitor.code == SensorFault.MALFORMED_SAMPLE


def test_the_published_reason_starts_with_the_code_and_parses_back(monitor):
    feed(monitor, [raw(1, counts=2000)])
    assert monitor.reason.startswith('potentiometer_out_of_range: ')
    assert parse_coded(monitor.reason, SensorFault) == (monitor.code, monitor.detail)


@pytest.mark.parametrize('text', ['', 'gauge 3 open', 'sensor fault: saturated: gauge 3'])
def test_a_reason_without_a_leading_code_parses_to_none(text):
    assert parse_coded(text, SensorFault) == (None, text)
