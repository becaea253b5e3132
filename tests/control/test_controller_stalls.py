"""A stalled controller process (GC, a loaded machine) must not crush the object it grasps.

Over real DDS on a loaded 2-core machine the controller sometimes does not step for tens to
hundreds of milliseconds (the 1 kHz soak saw 190 ms); the driver keeps applying the last
command until its 0.2 s watchdog (the board's 0.25 s if the driver stalls too). During the
fast travel of a grasp that is full speed. Here the closed loop (simulator, driver path,
controller; no ROS) runs a grasp at 1 kHz while the controller skips random windows of
50-190 ms, holding its last voltage as the driver does.
"""
from __future__ import annotations

import dataclasses
import random

import pytest

from gripper_control.closed_loop import ClosedLoop
from gripper_control.controller import GripperController
from gripper_control.modes import ControllerConfig, Mode
from gripper_control.time_optimal import PlantModel
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator

RATE_HZ = 1000.0
STALL_PROBABILITY = 0.002          # per sample: a stall about every 0.5 s
STALL_S = (0.05, 0.19)
WATCHDOG_S = 0.25                  # the later of the driver's (0.2 s) and the board's


def _grasp_with_stalls(description, seed: int, width_m: float = 0.03,
                       duration_s: float = 9.0) -> tuple[float, Mode]:
    """Largest true finger force of a MEDIUM grasp from 45 mm, and the final mode."""
    rng = random.Random(seed)
    scenario = dataclasses.replace(load_scenario('centred'), initial_opening_m=0.045)
    sim = Simulator(description, scenario, seed=seed)
    loop = ClosedLoop(sim, GripperController(description), sample_rate_hz=RATE_HZ, record=False)
    controller = loop.controller
    for _ in range(20):
        result = loop.step()
    assert controller.set_force(level='MEDIUM', expected_width_m=width_m).success
    voltage_v, stalled_until_s, last_step_s, peak_n = 0.0, -1.0, sim.time_s, 0.0
    for _ in range(int(duration_s * RATE_HZ)):
        measurement = loop.measure()
        now_s = sim.time_s
        if now_s >= stalled_until_s:
            if rng.random() < STALL_PROBABILITY:
                stalled_until_s = now_s + rng.uniform(*STALL_S)
            else:
                result = controller.step(measurement, now_s - last_step_s)
                last_step_s = now_s
                voltage_v = max(-24.0, min(24.0, result.voltage_v))
        sim.advance(voltage_v, 1.0 / RATE_HZ)
        peak_n = max(peak_n, float(sim.truth.force_n[:, 2].max()))
    return peak_n, result.state.mode


@pytest.mark.parametrize('seed', [2, 5, 8, 13])
def test_stalls_during_a_grasp_do_not_crush_the_object(description, seed):
    """Seed 2 puts a 178 ms stall 0.6 mm before the end of the travel: with the former 1 mm
    gap the fingers met the object at 4.3 mm/s and held 105 N (target 12 N)."""
    peak_n, mode = _grasp_with_stalls(description, seed)
    assert peak_n <= 1.1 * 12.0, f'{peak_n:.1f} N on the object'
    assert mode in (Mode.HOLDING, Mode.FORCE_CONTROL)


def test_the_approach_gap_covers_a_stall_at_full_speed(description):
    """approach_gap_m >= the free speed for a watchdog period + the coast at 0 V (v / c2)."""
    model = PlantModel.from_description(description)
    speed = model.free_speed_m_per_s()
    needed_m = speed * WATCHDOG_S + speed / model.c2_per_s
    assert ControllerConfig().approach_gap_m >= needed_m, f'{needed_m * 1e3:.2f} mm needed'
