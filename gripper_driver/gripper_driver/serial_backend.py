"""Backend ``serial``: the gripper's controller board (or ``virtual_device``) over a serial port.

A reader thread decodes SAMPLE frames (gripper_driver.protocol) into a queue, stamped with the
device's clock mapped to the host's (gripper_driver.device_clock); ``apply_voltage`` writes a
COMMAND frame with its lease. When the port fails (unplugged, pty closed) the thread closes it and
reopens it every ``serial.reconnect_s`` until it is back; the link state says which.
"""
from __future__ import annotations

import os
import select
import threading
import time
from collections import deque

import serial

from gripper_description.description import ParameterSpec
from gripper_driver.backend import Backend, BackendError, LinkState
from gripper_driver.calibration import RawSample
from gripper_driver.device_clock import DeviceClock
from gripper_driver.protocol import DeviceSample, FrameParser, encode_command

# How long a close waits for its zero command to reach the device (a full output buffer).
FINAL_ZERO_TIMEOUT_S = 0.5
# The reader's wait for data, after which it looks at its stop flag and the write side.
READ_WAIT_S = 0.02
# The most one read takes: about 70 frames, far more than arrive between two reads.
READ_CHUNK_BYTES = 4096


class SerialBackend(Backend):
    PARAMETERS = [
        ParameterSpec('serial.port', '/dev/ttyUSB0', 'serial device of the gripper board'),
        ParameterSpec('serial.baud', 921600, 'baud rate (57 bytes per sample: 1 kHz needs '
                      '>= 570000)', 9600, 4000000),
        ParameterSpec('serial.reconnect_s', 0.5, 'seconds between attempts to reopen a lost '
                      'port', 0.05, 10.0),
    ]

    def __init__(self, description, rate_hz, parameters) -> None:
        super().__init__(description, rate_hz, parameters)
        self._port_name = parameters['serial.port']
        self._baud = parameters['serial.baud']
        self._reconnect_s = parameters['serial.reconnect_s']
        self._port: serial.Serial | None = None
        self._lock = threading.Lock()
        # Held while a COMMAND frame is written and while the port is closed: pyserial's
        # write on a port another thread has just closed fails with a TypeError (fd None).
        self._write_lock = threading.Lock()
        self._samples: deque[RawSample] = deque(maxlen=1000)
        self._parser = FrameParser()
        self._clock = DeviceClock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._detail = 'not opened'
        self._sequence = 0
        self._reconnects = 0
        self._dropped_commands = 0
        self._write_failed = False

    def open(self) -> None:
        try:
            self._connect()
        except serial.SerialException as error:
            raise BackendError(f'cannot open serial port {self._port_name}: {error}') from error
        self._stop.clear()
        self._thread = threading.Thread(target=self._read_loop, name='serial-reader',
                                        daemon=True)
        self._thread.start()

    def _connect(self) -> None:
        # write_timeout=0: never block the control loop; a command the device has no room
        # for is dropped (the next cycle sends a fresh one).
        port = serial.Serial(self._port_name, self._baud, timeout=0.02, write_timeout=0)
        port.reset_input_buffer()
        with self._lock:
            self._port = port
            self._clock.reset()
            self._parser = FrameParser(counters=self._parser.counters)
            self._detail = f'connected to {self._port_name}'

    def _disconnect(self, why: str) -> None:
        with self._lock:
            port, self._port = self._port, None
            self._detail = f'{self._port_name}: {why}'
        if port is not None:
            with self._write_lock:
                try:
                    port.close()
                except (OSError, serial.SerialException):
                    pass

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            port = self._port
            if port is None:
                if self._stop.wait(self._reconnect_s):
                    return
                try:
                    self._connect()
                    self._reconnects += 1
                except (OSError, serial.SerialException) as error:
                    self._detail = f'{self._port_name}: reconnecting ({error})'
                continue
            if self._write_failed:
                self._write_failed = False
                self._disconnect('write failed')
                continue
            try:
                data = read_available(port)
            except (OSError, ValueError, TypeError, serial.SerialException) as error:
                self._disconnect(f'read failed ({error})')
                continue
            if not data:
                continue
            # The device clock is followed on the host's monotonic clock, which neither steps
            # nor slews; the stamp goes onto the wall clock (what ROS stamps are) at the wall
            # clock's offset of now. Mapped onto time.time() directly, a wall clock running
            # 0.5 % fast (measured on a CI machine: 4950 ppm against CLOCK_MONOTONIC) left the
            # stamps behind it by ever more, until the controller refused them as stale.
            received_s = time.monotonic()
            wall_offset_s = time.time() - received_s
            frames = self._parser.feed(data)
            with self._lock:
                for frame in frames:
                    if isinstance(frame, DeviceSample):
                        stamp_s = self._clock.host_time_s(frame.device_time_us, received_s)
                        self._samples.append(frame.to_raw(stamp_s + wall_offset_s))

    def close(self) -> None:
        """Command 0 V, then stop the reader and close the port: the last frame the board
        has from this driver is a zero."""
        self._send_final_zero()
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)   # the reader owns the port: stop it, then close
        self._disconnect('closed')

    def _send_final_zero(self) -> None:
        """The zero of a close, not dropped as a loop's command may be (write_timeout=0):
        written with a bounded timeout and drained to the device before the port closes."""
        error = self._write_command(0.0, None, timeout_s=FINAL_ZERO_TIMEOUT_S, drain=True)
        if error is not None:
            self._detail = f'{self._port_name}: final zero failed ({error})'

    def _write_command(self, voltage_v: float, lease_s: float | None,
                       timeout_s: float | None = None, drain: bool = False) -> Exception | None:
        """Write one COMMAND frame (with ``timeout_s`` as the write timeout, ``drain``: wait
        until it has gone out); the port's error, or None (also without a port)."""
        with self._write_lock:
            port = self._port
            if port is None:
                return None
            self._sequence += 1
            try:
                if timeout_s is not None:
                    port.write_timeout = timeout_s
                port.write(encode_command(self._sequence, voltage_v, lease_s))
                if drain:
                    port.flush()
            except (OSError, serial.SerialException) as error:
                return error
        return None

    def poll(self, now_s: float) -> list[RawSample]:
        with self._lock:
            samples = list(self._samples)
            self._samples.clear()
        return samples

    def apply_voltage(self, voltage_v: float, lease_s: float | None = None) -> None:
        """Send a COMMAND frame; a full output buffer drops it (counted), a failed port is
        left to the reader thread to close and reopen."""
        error = self._write_command(voltage_v, lease_s)
        if isinstance(error, serial.SerialTimeoutException):
            self._dropped_commands += 1
        elif error is not None:
            self._detail = f'{self._port_name}: write failed ({error})'
            self._write_failed = True

    def link_state(self) -> LinkState:
        counters = self._parser.counters
        return LinkState(
            connected=self._port is not None, detail=self._detail,
            counters={'frames': counters.frames, 'garbage_bytes': counters.garbage_bytes,
                      'bad_checksum': counters.bad_checksum, 'bad_length': counters.bad_length,
                      'unknown_type': counters.unknown_type, 'reconnects': self._reconnects,
                      'dropped_commands': self._dropped_commands})


def read_available(port: serial.Serial) -> bytes:
    """What the port holds now, waiting at most ``READ_WAIT_S`` for the first byte: one wait
    and one read, however many frames arrived. (pyserial's ``read`` asked for the bytes
    waiting, one ioctl, and then read only those, so a frame caught mid-write took two rounds.
    The reader thread uses about 9 % of a core at 500 Hz by its own CPU counter, and this
    measured no change in the driver's CPU.) A port that says it is ready and gives nothing
    has hung up (pyserial says the same), and a port closed under the call fails with a
    ValueError or TypeError (no file descriptor)."""
    fd = port.fileno()
    ready, _, _ = select.select([fd], [], [], READ_WAIT_S)
    if not ready:
        return b''
    data = os.read(fd, READ_CHUNK_BYTES)
    if not data:
        raise serial.SerialException('device reports readiness to read but returned no data '
                                     '(disconnected?)')
    return data
