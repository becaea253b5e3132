"""The suite's DDS transport: UDP, never shared memory, unless the user chose otherwise.

Fast DDS's default shared-memory transport does not survive a peer that dies without
cleaning up (SIGKILL, a crash): the other processes' readers of its segments block for a
second or more (measured here: the controller stopped stepping for 3.5-4 s after the driver
was SIGKILLed, so its stale-data FAULT came 4 s late; eProsima/Fast-DDS#1144, #5469), and a
process restarted after such a death may not be heard at all (eProsima/Fast-DDS#5053). A
gripper must notice a dead driver within its stale timeout, so every process of the suite
uses the UDPv4 transport, which a dead peer cannot block. ``FASTDDS_BUILTIN_TRANSPORTS`` set
in the environment (``DEFAULT``, ``SHM``, ...) wins: the choice stays the user's.

``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` brings shared memory back: rmw_fastrtps (Jazzy)
then replaces the built-in transports with its own shared-memory and UDP pair, and
``FASTDDS_BUILTIN_TRANSPORTS`` no longer applies. :func:`use_loopback_udp` keeps a run on
this host without it: discovery range ``SYSTEM_DEFAULT`` and the Fast DDS default profile
``config/fastdds_loopback_udp.xml`` (UDPv4 bound to 127.0.0.1, unicast discovery of the
domain's participant ids 0-63, no multicast). The tests and the benchmarks run that way.
"""
from __future__ import annotations

import os
import pathlib

TRANSPORT_ENV = 'FASTDDS_BUILTIN_TRANSPORTS'
SUITE_TRANSPORT = 'UDPv4'
PROFILES_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
DISCOVERY_RANGE_ENV = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
LOOPBACK_UDP_PROFILE = pathlib.Path(__file__).with_name('config') / 'fastdds_loopback_udp.xml'


def use_suite_transport(environ=os.environ) -> str:
    """Select the suite's transport for this process and its children (before rclpy.init);
    return the transport in effect."""
    return environ.setdefault(TRANSPORT_ENV, SUITE_TRANSPORT)


def use_loopback_udp(environ=os.environ) -> pathlib.Path:
    """Keep this process and its children on this host over UDP on the loopback interface
    (before rclpy.init; module docstring); return the Fast DDS profile selected."""
    environ[DISCOVERY_RANGE_ENV] = 'SYSTEM_DEFAULT'
    environ[PROFILES_ENV] = str(LOOPBACK_UDP_PROFILE)
    use_suite_transport(environ)
    return LOOPBACK_UDP_PROFILE
