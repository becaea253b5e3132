"""ForceRegulator's HELD phase (gripper_control.force_control): what leaves it and what not.

Fed directly with averaged-force sequences in sample time: noise and slow drift below the
band are held and reported; a fast loss (a slip) or a reading far below the band is closed
again. The closed-loop 10 min hold is tests/control/test_quiet_hold.py.
"""
from __future__ import annotations

import numpy as np
import pytest

from gripper_control.force_control import ForceControlConfig, ForceRegulator, Phase

TARGET_N = 12.0
DT_S = 0.002
BAND_N = 0.36          # max(0.3 N, 3 % of 12 N)


def _held(config: ForceControlConfig | None = None) -> ForceRegulator:
    regulator = ForceRegulator(18.07, 24.0, config)
    regulator.start(TARGET_N, settle_first=True)
    for _ in range(int(1.0 / DT_S)):
        out = regulator.step(TARGET_N, DT_S)
    assert regulator.phase == Phase.HELD and out.in_band, out.detail
    return regulator


def _feed(regulator: ForceRegulator, forces) -> list:
    return [regulator.step(float(f), DT_S) for f in forces]


def test_the_hold_band_is_the_grasp_goal():
    assert ForceRegulator(18.07, 24.0).hold_band(TARGET_N) == pytest.approx(BAND_N)


def test_noise_around_the_band_edge_is_held():
    """A held force whose average sits just below the band (0.4 N low) with noise on it:
    no re-regulation (it is inside the exit threshold, 1.5 bands)."""
    regulator = _held()
    rng = np.random.default_rng(0)
    outputs = _feed(regulator, TARGET_N - 0.4 + rng.normal(0.0, 0.3, int(60.0 / DT_S)))
    assert all(out.in_band and out.voltage_v == 0.0 for out in outputs)
    assert 'gauge drift' in outputs[-1].detail


def test_slow_drift_beyond_the_exit_threshold_is_held_and_reported():
    """The average drifting 0.9 N low over 2 min (faster than the sim's gauges do): below
    the exit threshold, but never a band within the fall window: drift, not closed on."""
    regulator = _held()
    forces = TARGET_N - np.linspace(0.0, 0.9, int(120.0 / DT_S))
    outputs = _feed(regulator, forces)
    assert all(out.in_band for out in outputs), next(o.detail for o in outputs if not o.in_band)
    assert outputs[-1].detail.endswith('(reads below the band at 0 V: gauge drift, or a slow '
                                       'creep)')


def test_a_slip_is_closed_again_after_the_exit_time():
    regulator = _held()
    _feed(regulator, np.full(int(10.0 / DT_S), TARGET_N))
    outputs = _feed(regulator, np.full(int(2.0 / DT_S), TARGET_N - 0.7))
    left = next(i for i, out in enumerate(outputs) if not out.in_band)
    # The average takes ~0.2 s to pass 1.5 bands, then hold_exit_s (1 s) of confirmation.
    assert 1.0 <= left * DT_S <= 1.5
    assert regulator.phase == Phase.CLOSING and outputs[left].voltage_v < 0.0


def test_a_reading_far_below_the_band_is_closed_again_however_slowly_it_fell():
    regulator = _held()
    forces = TARGET_N - np.linspace(0.0, 1.5, int(300.0 / DT_S))
    outputs = _feed(regulator, forces)
    left = next(i for i, out in enumerate(outputs) if not out.in_band)
    assert TARGET_N - forces[left] >= 3.0 * BAND_N
