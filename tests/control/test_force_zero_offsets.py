"""The controller on gauges whose zero offsets read as newtons (issue 21, closed loop, no ROS).

A drawn unit of the truth model (gripper_sim.gauges) reads F_z offsets of +14.8 N and -7.7 N
on its two fingers with nothing between them (unit 0). Without a start-up zero the controller
took that for contact: no grasp could be held at its target. With the fingers free by the
opening it zeroes itself, as the estimator does; a gripper that starts in contact keeps the
nominal zero (it has no evidence of free fingers).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gripper_control.controller import GripperController
from gripper_control.modes import Mode
from gripper_sim.gauges import GaugeUnit
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from support.closed_loop import ClosedLoop

TARGET_N = 12.0     # MEDIUM
OPEN_M = 0.065      # the open quarter of the stroke begins at 56.7 mm


def _loop(description, unit: GaugeUnit, opening_m: float) -> ClosedLoop:
    scenario = dataclasses.replace(load_scenario('centred'), initial_opening_m=opening_m)
    sim = Simulator(description, scenario, seed=3, gauges=unit)
    return ClosedLoop(sim, GripperController(description), record=False)


@pytest.fixture(scope='module')
def unit(description):
    return GaugeUnit.numbered(description.beam, 0)


def test_the_unit_reads_its_offsets_as_newtons(description, unit):
    """The premise: with nothing touching, the raw eq. 4.45 forces are far from zero."""
    loop = _loop(description, unit, OPEN_M)
    forces = np.mean([loop.measure().finger_forces_n for _ in range(100)], axis=0)
    assert np.max(np.abs(forces)) > 5.0, forces


def test_started_open_it_zeroes_itself_and_holds_the_target(description, unit):
    loop = _loop(description, unit, OPEN_M)
    loop.run(1.5)   # idle with the fingers open: the start-up zero (1 s)
    assert loop.controller.supervisor.mode == Mode.IDLE
    assert loop.controller.set_force(level='MEDIUM', expected_width_m=0.03).success
    result = loop.run_until_mode((Mode.HOLDING,), 60.0, settle_s=1.0)
    assert result.state.mode == Mode.HOLDING, result.state.detail
    held_n = loop.sim.truth.holding_force_n
    assert held_n == pytest.approx(TARGET_N, abs=max(0.03 * TARGET_N, 0.3) + 0.3), \
        f'held {held_n:.2f} N for {TARGET_N} N'
    assert loop.controller.force_zero.startup_done


def test_started_in_contact_it_takes_no_zero(description, unit):
    """No evidence of free fingers (closed on the 30 mm object): no start-up zero."""
    loop = _loop(description, unit, 0.0299)
    loop.run(1.5)
    assert not loop.controller.force_zero.startup_done
    np.testing.assert_array_equal(loop.controller.force_zero.offsets, 0.0)
