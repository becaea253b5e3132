"""Executable ``virtual_device``: skeleton, filled in by the simulator issue."""
from __future__ import annotations

import argparse
import signal
import sys
import threading

from gripper_driver.description import GripperDescription


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description='The simulated gripper behind a pseudo-terminal.')
    parser.parse_args(argv)
    GripperDescription.default()
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    stop.wait()
    sys.exit(0)
