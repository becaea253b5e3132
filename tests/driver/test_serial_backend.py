"""SerialBackend on its own (no ROS): a COMMAND write racing the reader thread's close.

The reader thread closes the port when a read fails (garbage, a cut link) while the control
loop writes COMMAND frames from its own thread. pyserial's ``write`` on a port closed under it
raises ``TypeError`` (its fd is None), which killed the driver: found by random bytes into the
pty (tests/reliability/test_bad_input.py).
"""
from __future__ import annotations

import os
import sys
import threading
import time

from gripper_driver.serial_backend import SerialBackend

RACE_S = 2.0   # open-and-close cycles for this long (the code without the lock failed 5 of 5 runs)


def test_a_command_write_never_meets_a_port_being_closed():
    master_fd, slave_fd = os.openpty()
    backend = SerialBackend(None, 500.0, {'serial.port': os.ttyname(slave_fd),
                                          'serial.baud': 921600, 'serial.reconnect_s': 0.05})
    done = threading.Event()
    errors: list[BaseException] = []

    def write_commands() -> None:
        try:
            while not done.is_set():
                backend.apply_voltage(1.0)
        except BaseException as error:   # noqa: BLE001 - any escape is the failure
            errors.append(error)

    def drain() -> None:
        os.set_blocking(master_fd, False)
        while not done.is_set():
            try:
                os.read(master_fd, 4096)
            except BlockingIOError:
                done.wait(0.001)

    threads = [threading.Thread(target=write_commands), threading.Thread(target=drain)]
    switch_interval_s = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)   # switch threads often: the race window is a few bytecodes
    for thread in threads:
        thread.start()
    try:
        deadline = time.monotonic() + RACE_S
        while time.monotonic() < deadline and not errors:
            backend._connect()
            time.sleep(0.0002)   # a few writes on the open port
            backend._disconnect('closed by the test')
    finally:
        sys.setswitchinterval(switch_interval_s)
        done.set()
        for thread in threads:
            thread.join(timeout=5.0)
        os.close(master_fd)
        os.close(slave_fd)
    assert not errors, f'apply_voltage raised {errors[0]!r} while the port was being closed'
