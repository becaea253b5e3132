"""Executable ``virtual_device``: the simulated gripper behind a real pseudo-terminal.

It plays the gripper's controller board: every 1/rate_hz it advances the simulator in real
time with the last commanded voltage held, and writes a SAMPLE frame of the wire protocol
(gripper_driver.protocol, docs/serial_protocol.md) to the pty; COMMAND frames read from the pty
set the voltage. It prints the device path it serves (``--link PATH`` also makes a symlink to
it, so the driver's ``serial.port`` can stay fixed across restarts and link cuts).

Faults are injected at run time over a Unix datagram socket (``--control PATH``), one text
command per datagram, answered with ``ok ...`` or ``error ...`` (see :mod:`device_faults`).
"""
from __future__ import annotations

import argparse
import math
import os
import select
import signal
import socket
import sys
import threading
import time
import tty

from gripper_description.description import GripperDescription
from gripper_driver.protocol import Command, FrameParser, encode_sample
from gripper_sim.device_faults import LinkFaults, apply_command
from gripper_sim.gauges import GaugeUnit
from gripper_sim.scenario import load_scenario
from gripper_sim.sensors import SensorConfig
from gripper_sim.simulator import Simulator
from gripper_sim.units import PlantUnit


class PseudoTerminal:
    """The device side (master) of a pty, re-creatable after a simulated link cut."""

    def __init__(self, link_path: str | None) -> None:
        self.link_path = link_path
        self.master_fd: int | None = None
        self.slave_path = ''
        self._slave_fd: int | None = None
        self.open()

    def open(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        self.master_fd, self._slave_fd = master, slave
        self.slave_path = os.ttyname(slave)
        if self.link_path:
            temporary = f'{self.link_path}.tmp{os.getpid()}'
            os.symlink(self.slave_path, temporary)
            os.replace(temporary, self.link_path)

    def close(self) -> None:
        for fd in (self.master_fd, self._slave_fd):
            if fd is not None:
                os.close(fd)
        self.master_fd = self._slave_fd = None

    def remove_link(self) -> None:
        if self.link_path and os.path.islink(self.link_path):
            os.unlink(self.link_path)

    def write(self, data: bytes) -> bool:
        """Write without blocking; a full buffer (nobody reading) drops the frame."""
        if self.master_fd is None:
            return False
        try:
            os.write(self.master_fd, data)
            return True
        except (BlockingIOError, OSError):
            return False

    def read(self) -> bytes:
        if self.master_fd is None:
            return b''
        try:
            return os.read(self.master_fd, 4096)
        except (BlockingIOError, OSError):
            return b''


class VirtualDevice:
    """The simulator served over a pty, stepped in real time."""

    def __init__(self, simulator: Simulator, pty: PseudoTerminal, rate_hz: float,
                 watchdog_s: float) -> None:
        self.simulator = simulator
        self.pty = pty
        self.link = LinkFaults(rate_hz=rate_hz)
        self.watchdog_s = watchdog_s
        self.parser = FrameParser()
        self.voltage_v = 0.0
        self.last_command_v = math.nan   # the voltage of the last COMMAND frame (NaN: none yet)
        self.commands = 0
        self.refused_commands = 0
        self.last_command_s = time.monotonic()
        self._powered_until_s = self.last_command_s   # watchdog or lease, the earlier
        self.stop = threading.Event()
        self.lock = threading.Lock()

    def run(self) -> None:
        start_s = time.monotonic()
        last_s = start_s
        next_sample_s = start_s
        drained_s = start_s   # when the port was last found empty: later frames came after
        while not self.stop.is_set():
            timeout = max(0.0, next_sample_s - time.monotonic())
            fds = [self.pty.master_fd] if self.pty.master_fd is not None else []
            try:
                readable, _, _ = select.select(fds, [], [], timeout) if fds else ([], [], [])
            except (OSError, ValueError):
                # The control thread cut the link (closed the pty) while this one waited on
                # it: nothing to read; the link is restored on its schedule below.
                readable = []
            if not fds:
                time.sleep(timeout)
            if readable:
                self._read_commands(drained_s)
            now_s = drained_s = time.monotonic()
            if now_s < next_sample_s:
                continue
            with self.lock:
                self._restore_link_if_due(now_s)
                self.voltage_v = self.simulator.advance_powered(
                    self.voltage_v, now_s - last_s, self._powered_until_s - last_s)
                timed_out = now_s > self._powered_until_s
                last_s = now_s
                frame = encode_sample(self.simulator.sample(now_s),
                                      int((now_s - start_s) * 1e6), timed_out)
                for data in self.link.shape(frame):
                    self.pty.write(data)
                next_sample_s += 1.0 / self.link.rate_hz
                if now_s - next_sample_s > 0.1:   # fell far behind: do not burst to catch up
                    next_sample_s = now_s + 1.0 / self.link.rate_hz

    def _read_commands(self, arrived_after_s: float) -> None:
        """Apply the COMMAND frames waiting in the pty, each as if it had arrived at
        ``arrived_after_s`` (when the port was last found empty). A real board takes
        a frame within a millisecond of its sending; this process may have been kept off the
        CPU for longer (a loaded machine), and a lease counted from the late reading would
        power the motor past the driver's command timeout. Counted from the earliest possible
        arrival, a lease never outlasts the driver's, and the voltage read now is held (by
        run) from the previous step on, not from a later one."""
        for frame in self.parser.feed(self.pty.read()):
            if not isinstance(frame, Command):
                continue
            if not math.isfinite(frame.voltage_v):
                self.refused_commands += 1
                continue
            with self.lock:
                self.voltage_v = self.last_command_v = frame.voltage_v
                self.commands += 1
                self.last_command_s = arrived_after_s
                hold_s = frame.lease_s if self.watchdog_s <= 0.0 else \
                    min(frame.lease_s, self.watchdog_s)
                self._powered_until_s = arrived_after_s + hold_s

    def _restore_link_if_due(self, now_s: float) -> None:
        if self.pty.master_fd is None and now_s >= self.link.cut_until_s:
            self.pty.open()
            self.parser = FrameParser(counters=self.parser.counters)

    def cut_link(self, seconds: float) -> None:
        self.pty.close()
        self.link.cut_until_s = time.monotonic() + seconds


def serve_control(device: VirtualDevice, path: str) -> None:
    """Answer fault-injection datagrams on a Unix socket until the device stops."""
    if os.path.exists(path):
        os.unlink(path)
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(path)
    sock.settimeout(0.2)
    while not device.stop.is_set():
        try:
            data, sender = sock.recvfrom(4096)
        except TimeoutError:
            continue
        with device.lock:
            reply = apply_command(device, data.decode('utf-8', errors='replace'))
        if sender:
            sock.sendto(reply.encode(), sender)
    sock.close()
    os.unlink(path)


def main(argv: list[str] | None = None) -> None:
    # SIGINT and SIGTERM are a stop request from the start: one during the set-up (building
    # the plant's matrices takes seconds on a loaded machine) ends it with 0, not a traceback.
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    parser = argparse.ArgumentParser(
        description='The simulated gripper behind a pseudo-terminal, speaking the driver\'s '
                    'serial protocol.')
    parser.add_argument('--link', help='also make a symlink to the pty at this path')
    parser.add_argument('--scenario', default='centred',
                        help='scenario name of gripper_sim or a YAML file (default: centred)')
    parser.add_argument('--rate-hz', type=float, default=500.0, help='sample rate (500)')
    parser.add_argument('--seed', type=int, default=0, help='random seed of the sensor noise')
    parser.add_argument('--ideal', action='store_true', help='no friction, no backlash')
    parser.add_argument('--unit', type=int, default=-1,
                        help='simulated unit: its gauges\' imperfections are drawn from this '
                             'number (default -1: the exact gauge model of SPEC §6)')
    parser.add_argument('--plant-unit', type=int, default=-1,
                        help='simulated unit: its motor (c1, c2 within +/-20 %%), friction and '
                             'backlash are drawn from this number (gripper_sim.units; default '
                             '-1: the description and the default friction)')
    parser.add_argument('--initial-opening', type=float, help='opening at start, m')
    parser.add_argument('--watchdog-s', type=float, default=0.25,
                        help='zero the voltage if no command arrives for this long, as the '
                             'board\'s own watchdog would when the link is cut (default 0.25; '
                             '0: off)')
    parser.add_argument('--control', help='Unix datagram socket for fault injection')
    args = parser.parse_args(argv)
    if not (math.isfinite(args.rate_hz) and 1.0 <= args.rate_hz <= 5000.0):
        parser.error(f'--rate-hz {args.rate_hz} is outside 1-5000')
    try:
        scenario = load_scenario(args.scenario)
    except ValueError as error:
        parser.error(str(error))
    description, plant = GripperDescription.default(), None
    if args.plant_unit >= 0:
        if args.ideal:
            parser.error('give either --ideal or --plant-unit, not both')
        unit = PlantUnit.draw(description, args.plant_unit)
        description, plant = unit.description, unit.plant
    simulator = Simulator(description, scenario, seed=args.seed, ideal=args.ideal,
                          plant_config=plant,
                          gauges=GaugeUnit.numbered(description.beam, args.unit),
                          sensor_config=SensorConfig.report_era() if args.unit >= 0 else None)
    if args.initial_opening is not None:
        simulator.reset(args.initial_opening)
    pty = PseudoTerminal(args.link)
    device = VirtualDevice(simulator, pty, args.rate_hz, args.watchdog_s)
    device.stop = stop
    link_note = f' (linked at {args.link})' if args.link else ''
    print(f'virtual_device: serving {pty.slave_path}{link_note}, scenario {scenario.name}, '
          f'{args.rate_hz:g} Hz', flush=True)
    threads = [threading.Thread(target=device.run, name='device', daemon=True)]
    if args.control:
        threads.append(threading.Thread(target=serve_control, args=(device, args.control),
                                        name='control', daemon=True))
    for thread in threads:
        thread.start()
    while not device.stop.wait(0.2):
        if not threads[0].is_alive():
            print('virtual_device: the device loop stopped', file=sys.stderr)
            break
    for thread in threads:
        thread.join(timeout=2.0)
    pty.close()
    pty.remove_link()
    sys.exit(0)
