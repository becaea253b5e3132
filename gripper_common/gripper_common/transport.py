"""The suite's DDS transport: UDP on loopback unless the user chose otherwise.

Fast DDS's default shared-memory transport does not survive a peer that dies without
cleaning up (SIGKILL, a crash): the other processes' readers of its segments block for a
second or more (measured here: the controller stopped stepping for 3.5-4 s after the driver
was SIGKILLed, so its stale-data FAULT came 4 s late; eProsima/Fast-DDS#1144, #5469). A
gripper must notice a dead driver within its stale timeout, so every process of the suite
uses the UDPv4 transport, which a dead peer cannot block. ``FASTDDS_BUILTIN_TRANSPORTS`` set
in the environment (``DEFAULT``, ``SHM``, ...) wins: the choice stays the user's.
"""
from __future__ import annotations

import os

TRANSPORT_ENV = 'FASTDDS_BUILTIN_TRANSPORTS'
SUITE_TRANSPORT = 'UDPv4'


def use_suite_transport(environ=os.environ) -> str:
    """Select the suite's transport for this process and its children (before rclpy.init);
    return the transport in effect."""
    return environ.setdefault(TRANSPORT_ENV, SUITE_TRANSPORT)
