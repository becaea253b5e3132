"""Fault injection changes the RawSample as intended, and can be cleared at run time."""
from __future__ import annotations

import numpy as np
import pytest

from gripper_description.description import GripperDescription
from gripper_sim.faults import Faults
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator


@pytest.fixture(scope='module')
def description() -> GripperDescription:
    return GripperDescription.default()


@pytest.fixture
def sim(description) -> Simulator:
    sim = Simulator(description, load_scenario('centred'), seed=5)
    sim.reset(0.034)
    return sim


def test_open_gauge_reads_full_scale(sim, description):
    sim.faults = Faults(strain_open=frozenset({2}))
    raw = sim.sample()
    assert raw.strain_codes[2] == description.bridge.code_limits()[1]
    assert abs(raw.strain_codes[0]) < 100


def test_stuck_gauge_freezes_while_strain_changes(sim):
    sim.faults = Faults(strain_stuck={0})
    frozen = sim.sample().strain_codes[0]
    sim.advance(-6.0, 3.0)      # grasp: the true strain rises
    raw = sim.sample()
    assert raw.strain_codes[0] == frozen
    assert raw.strain_codes[1] > frozen + 1000
    sim.faults = Faults()
    assert sim.sample().strain_codes[0] > frozen + 1000


def test_potentiometer_stuck(sim):
    sim.faults = Faults(potentiometer_stuck=True)
    frozen = sim.sample().potentiometer_counts
    sim.advance(24.0, 1.0)
    assert sim.sample().potentiometer_counts == frozen
    sim.faults = Faults()
    assert sim.sample().potentiometer_counts > frozen + 50


def test_potentiometer_jumps(sim):
    sim.faults = Faults(potentiometer_jump_probability=0.2, potentiometer_jump_counts=100)
    counts = np.array([sim.sample().potentiometer_counts for _ in range(500)])
    jumps = np.abs(counts - np.median(counts)) > 50
    assert 0.1 < jumps.mean() < 0.3


def test_noise_burst_raises_the_noise(sim):
    def spread() -> float:
        return float(np.std([sim.sample().strain_codes[0] for _ in range(300)]))

    quiet = spread()
    sim.faults = Faults(burst_strain_noise=2e-6, burst_potentiometer_noise_counts=5.0)
    assert spread() > 5.0 * quiet
    sim.faults = Faults()
    assert spread() < 2.0 * quiet


def test_bad_fault_is_refused():
    with pytest.raises(ValueError, match='outside 0..7'):
        Faults(strain_open={8})
