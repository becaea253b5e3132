"""CommandGuard: the motor never sees more than the limit, a NaN, or a stale command."""
from __future__ import annotations

import math

import pytest

from gripper_common.reasons import parse_coded
from gripper_driver.safety import CommandGuard, GuardConfig, VoltageGate

STROKE = dict(min_opening_m=0.0038, max_opening_m=0.0744)


def guard(**overrides) -> CommandGuard:
    return CommandGuard(GuardConfig(**{**STROKE, 'slew_rate_v_per_s': 1e9, **overrides}))


def test_config_refuses_more_than_24_v():
    with pytest.raises(ValueError, match='24'):
        GuardConfig(**STROKE, max_voltage_v=30.0)


@pytest.mark.parametrize('commanded,applied', [(30.0, 24.0), (-1e9, -24.0), (5.0, 5.0)])
def test_clamp(commanded, applied):
    g = guard()
    assert g.command(commanded, 0.0) is None
    assert g.update(0.001, 0.04, fault=False) == applied


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_command_refused_and_counted_previous_kept(bad):
    g = guard()
    g.command(3.0, 0.0)
    assert 'non-finite' in g.command(bad, 0.001)
    assert g.counters.refused_non_finite == 1
    assert g.update(0.002, 0.04, fault=False) == 3.0


def test_slew_rate_limits_the_change():
    g = guard(slew_rate_v_per_s=1000.0)
    g.update(0.0, 0.04, False)
    g.command(24.0, 0.0)
    assert g.update(0.002, 0.04, False) == pytest.approx(2.0)
    assert g.update(0.004, 0.04, False) == pytest.approx(4.0)


def test_the_slew_restarts_from_zero_where_the_board_let_the_lease_run_out():
    """An update later than the lease it sent (a stalled driver): the board held 0 V from
    the lease's end, so a fresh command ramps up from 0 V from then, not from the old
    voltage (which would be a step on the motor)."""
    g = guard(slew_rate_v_per_s=100.0, command_timeout_s=0.2)
    g.update(0.0, 0.04, False)
    g.command(-20.0, 0.0)
    assert g.update(0.1, 0.04, False) == pytest.approx(-10.0)    # lease until 0.2 s
    g.command(-20.0, 0.25)                                        # the board is at 0 V
    assert g.update(0.3, 0.04, False) == pytest.approx(-10.0)    # 0.1 s of slew from 0.2 s
    assert g.update(0.35, 0.04, False) == pytest.approx(-15.0)   # in time: slew goes on


def test_watchdog_zeroes_at_once_after_the_timeout():
    g = guard(command_timeout_s=0.1)
    g.command(10.0, 0.0)
    assert g.update(0.09, 0.04, False) == 10.0
    assert g.update(0.11, 0.04, False) == 0.0
    assert g.counters.timeouts == 1 and g.timed_out
    assert g.gate == VoltageGate.COMMAND_TIMEOUT


def test_the_lease_is_what_is_left_of_the_timeout():
    g = guard(command_timeout_s=0.2)
    assert g.lease_s(5.0) == 0.0            # no command yet
    g.command(10.0, 1.0)
    assert g.lease_s(1.05) == pytest.approx(0.15)
    assert g.lease_s(1.5) == 0.0


def test_no_command_yet_means_zero():
    g = guard()
    assert g.gate == VoltageGate.NO_COMMAND_YET
    assert g.update(1.0, 0.04, False) == 0.0


def test_fault_zeroes_and_a_new_command_is_needed_after_it():
    g = guard()
    g.command(10.0, 0.0)
    assert g.update(0.01, 0.04, fault=True) == 0.0 and g.gate == VoltageGate.FAULT
    assert g.update(0.02, 0.04, fault=False) == 0.0
    g.command(10.0, 0.03)
    assert g.update(0.031, 0.04, fault=False) == 10.0 and g.gate == VoltageGate.OK


@pytest.mark.parametrize('opening,voltage,expected', [
    (0.0743, 5.0, 0.0), (0.0743, -5.0, -5.0), (0.0039, -5.0, 0.0), (0.0039, 5.0, 5.0)])
def test_end_stops(opening, voltage, expected):
    g = guard()
    g.command(voltage, 0.0)
    assert g.update(0.001, opening, False) == expected
    assert g.gate == (VoltageGate.END_STOP if expected == 0.0 else VoltageGate.OK)


def test_the_published_reason_starts_with_the_gate_and_parses_back():
    g = guard(command_timeout_s=0.1)
    g.update(1.0, 0.04, False)
    assert g.reason.startswith('command_timeout: ') and '0.1 s' in g.reason
    assert parse_coded(g.reason, VoltageGate) == (VoltageGate.COMMAND_TIMEOUT,
                                                   'no command for more than 0.1 s')
