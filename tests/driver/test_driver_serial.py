"""The driver and virtual_device over a real pseudo-terminal, with the link broken on purpose."""
from __future__ import annotations

import time

import pytest
import serial

from gripper_common.reasons import parse_coded
from gripper_driver.fault_monitor import SensorFault
from gripper_driver.protocol import DeviceSample, FrameParser, encode_command
from support.processes import wait_until
from support.suite import Commander, VirtualDevice, driver_diagnostics, sensors, start_driver

pytestmark = pytest.mark.system


@pytest.fixture
def device(launch):
    return VirtualDevice(launch, '--scenario', 'none')


@pytest.fixture
def serial_driver(ros, launch, device):
    start_driver(ros, launch, 'backend:=serial', f'serial.port:={device.link}',
                 'serial.reconnect_s:=0.1', 'fault_recovery_s:=0.3')
    return device


def test_plain_serial_client_reads_frames(device):
    """What an outside tester does: open the pty with pyserial, decode frames, send one command."""
    with serial.Serial(device.link, 921600, timeout=0.1) as port:
        parser = FrameParser()
        samples = []
        deadline = time.monotonic() + 3.0
        while len(samples) < 50 and time.monotonic() < deadline:
            samples += [f for f in parser.feed(port.read(512)) if isinstance(f, DeviceSample)]
        assert len(samples) >= 50
        assert [s.sequence for s in samples] == sorted(s.sequence for s in samples)
        assert 0 < samples[-1].potentiometer_counts <= 1023
        port.write(encode_command(1, -6.0))
        wait_until(lambda: device.status()['voltage_v'] == -6.0, 3.0, 'the command applied')
    assert parser.counters.bad_checksum == 0


def test_end_to_end_voltage_moves_the_device(ros, serial_driver):
    readings = sensors(ros)
    start = readings.wait_for(timeout_s=10.0)
    assert not start.fault
    Commander(ros).hold_until(
        -24.0, lambda: (readings.latest().opening < start.opening - 0.005 and
                        serial_driver.status()['voltage_v'] == pytest.approx(-24.0)),
        10.0, 'the device at -24 V with the fingers 5 mm closer')
    wait_until(lambda: serial_driver.status()['voltage_v'] == 0.0, 1.0,
               'the device voltage back to zero after commands stop')
    assert serial_driver.status()['peak_voltage_v'] <= 24.0


def test_link_cut_faults_zeroes_and_recovers(ros, serial_driver):
    readings = sensors(ros)
    readings.wait_for(timeout_s=10.0)
    commander = Commander(ros)
    commander.hold(-12.0, 0.3)
    serial_driver.control('link_cut 1.0')
    fault = readings.wait_for(lambda m: m.fault, 3.0, 'a fault after the link cut')
    code, _ = parse_coded(fault.fault_reason, SensorFault)
    assert code in (SensorFault.LINK_LOST, SensorFault.STALE), fault.fault_reason
    commander.hold(-12.0, 1.5)   # commands during the fault are not applied
    recovered = readings.wait_for(lambda m: not m.fault and m.sequence > fault.sequence, 15.0,
                                  'recovery after the link returns')
    assert recovered.opening > 0.0
    commander.hold(-12.0, 0.3)
    assert serial_driver.status()['voltage_v'] == pytest.approx(-12.0)


def test_voltage_is_zero_while_the_link_is_down(ros, serial_driver):
    readings = sensors(ros)
    readings.wait_for(timeout_s=10.0)
    commander = Commander(ros)
    serial_driver.control('pause 1.0')
    fault = readings.wait_for(lambda m: m.fault, 3.0, 'a stale-data fault')
    assert parse_coded(fault.fault_reason, SensorFault)[0] == SensorFault.STALE, \
        fault.fault_reason
    commander.hold(-20.0, 0.5)
    assert serial_driver.status()['voltage_v'] == 0.0


@pytest.mark.parametrize('injection,counter', [('garbage 200', 'link_garbage_bytes'),
                                               ('truncate 5', 'link_bad_checksum'),
                                               ('bad_checksum 5', 'link_bad_checksum')])
def test_garbled_frames_are_dropped_not_applied(ros, serial_driver, injection, counter):
    readings = sensors(ros)
    readings.wait_for(timeout_s=10.0)
    serial_driver.control(injection)
    time.sleep(0.5)
    messages = readings.snapshot()
    assert all(0.0 <= m.opening <= 0.08 for m in messages)
    assert all(abs(m.armature_voltage) <= 24.0 for m in messages)
    assert int(driver_diagnostics(ros)[counter]) > 0
    # A few bad frames are dropped, not a fault. A starved core can pause the stream past the
    # stale limit (a fault of its own, 'stale', which the driver leaves when samples return);
    # no other fault may appear, and the stream is fault-free again within 5 s.
    faults = {parse_coded(m.fault_reason, SensorFault)[0] for m in readings.snapshot()
              if m.fault}
    assert faults <= {SensorFault.STALE}, f'a few bad frames raised {faults}'
    if readings.latest().fault:
        readings.clear()
        readings.wait_for(lambda m: not m.fault, 5.0, 'fault-free samples after the pause')
