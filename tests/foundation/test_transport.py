"""The tests' DDS runs as gripper_common/transport.py says: UDPv4 on loopback, no shared memory.

A shared-memory peer that dies without cleaning up (the fault-injection tests SIGKILL nodes)
can stall or deafen the processes after it, so the claim is checked on a live node, not
assumed from the environment."""
from __future__ import annotations

import os
import pathlib
import socket
import struct
import xml.etree.ElementTree as ElementTree

import pytest

from gripper_common.transport import (
    DISCOVERY_RANGE_ENV,
    LOOPBACK_UDP_PROFILE,
    PROFILES_ENV,
    TRANSPORT_ENV,
    use_loopback_udp,
)
from support.suite import start_driver

NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_loopback_udp_selects_the_installed_profile():
    environ = {TRANSPORT_ENV: 'SHM'}
    profile = use_loopback_udp(environ)
    assert environ[DISCOVERY_RANGE_ENV] == 'SYSTEM_DEFAULT'
    assert environ[PROFILES_ENV] == str(profile) == str(LOOPBACK_UDP_PROFILE)
    assert environ[TRANSPORT_ENV] == 'SHM', 'a transport the user chose stays chosen'
    assert profile.is_file(), 'the profile is installed with gripper_common'


def test_the_profile_is_udp_on_loopback_without_builtin_transports():
    root = ElementTree.parse(LOOPBACK_UDP_PROFILE).getroot()
    descriptors = root.findall('.//f:transport_descriptor', NS)
    assert [d.findtext('f:type', namespaces=NS) for d in descriptors] == ['UDPv4']
    assert [a.text for a in descriptors[0].findall('f:interfaceWhiteList/f:address', NS)] \
        == ['127.0.0.1']
    participant = root.find('.//f:participant', NS)
    assert participant.get('is_default_profile') == 'true'
    assert participant.findtext('f:rtps/f:useBuiltinTransports', namespaces=NS) == 'false'
    peers = participant.findall('f:rtps/f:builtin/f:initialPeersList//f:address', NS)
    assert [p.text for p in peers] == ['127.0.0.1']


def _udp_sockets_of(pid: int) -> list[tuple[str, int]]:
    """(address, port) of each UDP socket the process holds, from /proc."""
    inodes = set()
    for fd in pathlib.Path(f'/proc/{pid}/fd').iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith('socket:['):
            inodes.add(target[8:-1])
    bound = []
    for line in pathlib.Path(f'/proc/{pid}/net/udp').read_text().splitlines()[1:]:
        fields = line.split()
        if fields[9] in inodes:
            address_hex, port_hex = fields[1].split(':')
            address = socket.inet_ntoa(struct.pack('<I', int(address_hex, 16)))
            bound.append((address, int(port_hex, 16)))
    return bound


def _shared_memory_maps(pid: int) -> list[str]:
    return [line for line in pathlib.Path(f'/proc/{pid}/maps').read_text().splitlines()
            if '/dev/shm/fastrtps' in line]


@pytest.mark.system
def test_a_node_and_the_test_process_use_loopback_udp_only(ros, launch):
    driver = start_driver(ros, launch, 'backend:=sim', 'sim.scenario:=none')
    for pid in (driver.pid, os.getpid()):
        assert _shared_memory_maps(pid) == [], f'process {pid} maps Fast DDS shared memory'
        sockets = _udp_sockets_of(pid)
        assert sockets, f'process {pid} holds no UDP socket'
        assert {address for address, _ in sockets} == {'127.0.0.1'}, sockets
