"""Claim a ROS_DOMAIN_ID for this test session, so parallel runs never see each other.

Domains 1-100 are tried in turn; a domain is held by an exclusive ``flock`` on a file in the
temp directory for as long as the session's process lives (released automatically on exit).
"""
from __future__ import annotations

import fcntl
import os
import tempfile

from gripper_common.transport import use_loopback_udp

_held = []


def claim_domain_id(first: int = 1, last: int = 100) -> int:
    for domain in range(first, last + 1):
        path = os.path.join(tempfile.gettempdir(), f'gripper-tests-domain-{domain}.lock')
        handle = open(path, 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _held.append(handle)
        return domain
    raise RuntimeError(f'no free ROS_DOMAIN_ID between {first} and {last}')


def isolate_session() -> int:
    """Set the environment every process of this session inherits; return the domain id."""
    domain = int(os.environ.get('GRIPPER_TEST_DOMAIN_ID') or claim_domain_id())
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    os.environ['PYTHONUNBUFFERED'] = '1'
    use_loopback_udp()   # on this host, UDP only: for the nodes and the test process
    return domain
