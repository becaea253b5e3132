"""StopSignals: SIGINT and SIGTERM become a request to stop, and the old handlers come back."""
from __future__ import annotations

import os
import signal

import pytest

from gripper_common.stop_signals import StopSignals


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_signal_sets_the_request_instead_of_raising(sig):
    before = signal.getsignal(sig)
    with StopSignals() as stop:
        assert not stop.requested
        os.kill(os.getpid(), sig)
        # Python runs the handler in the main thread at the next bytecode: the wait returns.
        assert stop.event.wait(5.0), f'{sig.name} did not set the stop request'
        assert stop.received == sig
    assert signal.getsignal(sig) is before
