"""A stalled controller process (GC, a loaded machine) must not crush the object it grasps.

Over real DDS on a loaded 2-core machine the controller sometimes does not step for tens to
hundreds of milliseconds (the 1 kHz soak saw 290 ms) and works on samples some
milliseconds old; the driver keeps applying the last command until its 0.2 s watchdog (the
board's 0.25 s if the driver stalls too). Here the closed loop (simulator, driver path,
controller; no ROS) runs grasps at 1 kHz with that: the controller steps on about half the
samples, each 0-20 ms old, and stalls for 50-300 ms about every 0.5 s; the driver holds its
last command for up to 0.2 s.
"""
from __future__ import annotations

import collections
import dataclasses
import random

import pytest

from gripper_control.controller import GripperController
from gripper_control.modes import ControllerConfig, Mode
from gripper_control.time_optimal import PlantModel
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from support.closed_loop import ClosedLoop

RATE_HZ = 1000.0
STALL_PROBABILITY = 0.002          # per sample: a stall about every 0.5 s
STALL_S = (0.05, 0.3)
LATENCY_S = (0.0, 0.02)            # age of the sample a step works on
STEP_FRACTION = 0.5                # the controller steps on about half the samples (soak)
DRIVER_TIMEOUT_S = 0.2             # the driver zeroes the voltage without commands
WATCHDOG_S = 0.25                  # the later of the driver's (0.2 s) and the board's


def _grasp_with_stalls(description, seed: int, stiffness_n_per_m: float = 1e6,
                       duration_s: float = 26.0) -> tuple[float, Mode]:
    """Largest true finger force of a MEDIUM grasp from 45 mm, and the final mode."""
    rng = random.Random(seed)
    scenario = load_scenario('centred')
    scenario = dataclasses.replace(scenario, initial_opening_m=0.045, object=dataclasses.replace(
        scenario.object, contact_stiffness_n_per_m=stiffness_n_per_m))
    sim = Simulator(description, scenario, seed=seed)
    loop = ClosedLoop(sim, GripperController(description), sample_rate_hz=RATE_HZ, record=False)
    controller = loop.controller
    for _ in range(20):
        result = loop.step()
    assert controller.set_force(level='MEDIUM', expected_width_m=0.03).success
    samples: collections.deque = collections.deque()
    voltage_v, stalled_until_s, peak_n = 0.0, -1.0, 0.0
    stepped_on_s = commanded_s = sim.time_s
    for _ in range(int(duration_s * RATE_HZ)):
        now_s = sim.time_s
        samples.append((now_s, loop.measure()))
        age_s = rng.uniform(*LATENCY_S)
        while len(samples) > 1 and samples[1][0] <= now_s - age_s:
            samples.popleft()
        if now_s >= stalled_until_s:
            if rng.random() < STALL_PROBABILITY:
                stalled_until_s = now_s + rng.uniform(*STALL_S)
            elif rng.random() < STEP_FRACTION and samples[0][0] > stepped_on_s:
                sampled_s, measurement = samples[0]
                result = controller.step(measurement, sampled_s - stepped_on_s)
                stepped_on_s, commanded_s = sampled_s, now_s
                voltage_v = max(-24.0, min(24.0, result.voltage_v))
        applied_v = voltage_v if now_s - commanded_s < DRIVER_TIMEOUT_S else 0.0
        sim.advance(applied_v, 1.0 / RATE_HZ)
        peak_n = max(peak_n, float(sim.truth.force_n[:, 2].max()))
    return peak_n, result.state.mode


@pytest.mark.parametrize('stiffness_n_per_m', [1e6, 5e6])
def test_stalls_and_latency_during_a_grasp_do_not_crush_the_object(description,
                                                                   stiffness_n_per_m):
    """Eight seeded grasps per stiffness. With the former gains (1 mm gap, k = 4/s) seeds met
    the object at up to 5 mm/s: 105 N and 56 N for a 12 N target."""
    for seed in range(8):
        peak_n, mode = _grasp_with_stalls(description, seed, stiffness_n_per_m)
        assert peak_n <= 1.2 * 12.0, f'seed {seed}: {peak_n:.1f} N on the object'
        assert mode in (Mode.HOLDING, Mode.FORCE_CONTROL), f'seed {seed}: {mode.name}'


def test_the_approach_gap_covers_a_stall_at_full_speed(description):
    """approach_gap_m >= the free speed for a watchdog period + the coast at 0 V (v / c2)."""
    model = PlantModel.from_description(description)
    speed = model.free_speed_m_per_s()
    needed_m = speed * WATCHDOG_S + speed / model.c2_per_s
    assert ControllerConfig().approach_gap_m >= needed_m, f'{needed_m * 1e3:.2f} mm needed'


def test_the_node_takes_the_samples_that_waited_through_its_own_stall():
    """After the controller process was held up, its executor runs the watchdog before the
    subscription: ControllerNode._held_up skips the calls that would judge the data stale
    until a sample is taken, for STALL_GRACE_S after the first hold-up since the latest
    sample; a call on time, or any call after the grace, judges as before."""
    from types import SimpleNamespace

    from gripper_control.controller_node import STALL_GRACE_S, ControllerNode
    limit_s = ControllerConfig().stale_timeout_s
    node = SimpleNamespace(_last_timer_s=None, _last_arrival_s=None, _grace_until_s=0.0,
                           _grace_for=-1.0, core=SimpleNamespace(config=ControllerConfig()))

    def skipped(now_s: float) -> bool:
        return ControllerNode._held_up(node, now_s, 0.02)

    node._last_arrival_s = 1.0
    assert not skipped(1.0) and not skipped(1.02)
    assert not skipped(1.1)                    # held up 80 ms, the data fresh: judged
    assert skipped(1.1 + limit_s + 0.3)        # held up past the stale limit: skipped ...
    assert skipped(1.1 + limit_s + 0.32)       # ... and on time within the grace
    node._last_arrival_s = 1.1 + limit_s + 0.33   # the sample that waited is taken
    assert not skipped(1.1 + limit_s + 0.34)
    # The driver dies: calls on time judge the data stale at the limit, as without a stall.
    start_s = node._last_arrival_s
    assert not any(skipped(start_s + 0.02 * k) for k in range(1, 40))
    # Stalls without a sample: one grace, then judged however late the calls come.
    node._last_timer_s, node._last_arrival_s = 10.0, 10.0
    assert skipped(11.0)
    assert not skipped(11.0 + STALL_GRACE_S) and not skipped(12.0)
