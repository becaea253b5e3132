"""virtual_device on its own (no ROS, no driver): a command's lease under a starved board.

A real board takes a COMMAND frame within a millisecond of its sending. virtual_device is a
process that a loaded machine can keep off the CPU for a few hundred milliseconds, and the
frames sent meanwhile wait in the pty. Found by the safety monitor on a machine with one core
busy: -24 V applied 0.30 s after the last command for a lease of 0.2 s, because the lease was
counted from the late reading. Here the board is kept from the frame by holding its lock (what
the fault-injection thread does) for longer than the lease: the frame must not power the motor.
"""
from __future__ import annotations

import os
import threading
import time

from gripper_description.description import GripperDescription
from gripper_driver.protocol import DeviceSample, FrameParser, encode_command
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from gripper_sim.virtual_device import PseudoTerminal, VirtualDevice

START_M = 0.05
LEASE_S = 0.1
STARVED_S = 0.4
RATE_HZ = 200.0


def _read_samples(fd: int, parser: FrameParser, seconds: float) -> list[DeviceSample]:
    samples, end_s = [], time.monotonic() + seconds
    while time.monotonic() < end_s:
        try:
            data = os.read(fd, 4096)
        except BlockingIOError:
            time.sleep(0.005)
            continue
        samples += [f for f in parser.feed(data) if isinstance(f, DeviceSample)]
    return samples


def test_a_command_that_waited_out_its_lease_in_the_port_never_powers_the_motor():
    description = GripperDescription.default()
    simulator = Simulator(description, load_scenario('none'), seed=0)
    simulator.reset(START_M)
    pty = PseudoTerminal(None)
    device = VirtualDevice(simulator, pty, RATE_HZ, watchdog_s=0.25)
    board = threading.Thread(target=device.run, daemon=True)
    board.start()
    fd = os.open(pty.slave_path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    try:
        parser = FrameParser()
        assert _read_samples(fd, parser, 0.2), 'the board sends no samples'
        with device.lock:
            os.write(fd, encode_command(1, -24.0, LEASE_S))
            time.sleep(STARVED_S)
        after = _read_samples(fd, parser, 0.3)
    finally:
        device.stop.set()
        board.join(2.0)
        os.close(fd)
        pty.close()
    assert after, 'the board sent no samples after the stall'
    assert device.commands == 1
    assert [s.armature_voltage_v for s in after if s.armature_voltage_v != 0.0] == []
    assert all(s.command_timeout for s in after)
    # Powered for at most the lease, from before the stall: less than the lease at free speed
    # (-24 V from rest), not a lease after the stall on top.
    assert START_M - simulator.truth.opening_m < description.free_speed_m_per_s * LEASE_S
