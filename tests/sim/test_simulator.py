"""The Simulator's contract: determinism, timekeeping, RawSample fields, reset."""
from __future__ import annotations

import numpy as np
import pytest

from gripper_description.description import GripperDescription
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import DEFAULT_STEP_S, Simulator


@pytest.fixture(scope='module')
def description() -> GripperDescription:
    return GripperDescription.default()


def record(description, seed: int) -> list:
    sim = Simulator(description, load_scenario('centred'), seed=seed)
    sim.reset(0.034)
    samples = []
    for k in range(600):
        sim.advance(-6.0 if k < 400 else 0.0, 0.002)
        raw = sim.sample()
        samples.append((raw.potentiometer_counts, *raw.strain_codes.tolist()))
    return samples


def test_deterministic_for_a_seed(description):
    first, again, other = record(description, 1), record(description, 1), record(description, 2)
    assert first == again
    assert first != other


def test_reset_replays_the_same_run(description):
    sim = Simulator(description, seed=4)
    runs = []
    for _ in range(2):
        sim.reset(0.033)
        sim.advance(-6.0, 1.0)
        runs.append((sim.truth.opening_m, sim.sample().strain_codes.tolist()))
    assert runs[0] == runs[1]


def test_time_accumulates_uneven_durations(description):
    sim = Simulator(description, load_scenario('none'))
    for _ in range(1000):
        sim.advance(1.0, 0.0013)
    assert sim.time_s == pytest.approx(1.3, abs=DEFAULT_STEP_S)


def test_sample_fields(description):
    sim = Simulator(description, load_scenario('none'))
    sim.advance(-5.0, 0.01)
    first, second = sim.sample(), sim.sample(stamp_s=123.0)
    assert second.sequence == first.sequence + 1
    assert first.stamp_s == pytest.approx(0.01)
    assert second.stamp_s == 123.0
    assert first.armature_voltage_v == -5.0
    assert first.strain_codes.shape == (8,) and first.strain_codes.dtype == np.int64
    assert isinstance(first.potentiometer_counts, int)


def test_truth_shapes(description):
    truth = Simulator(description).truth
    assert truth.force_n.shape == (2, 3)
    assert truth.location_m.shape == (2, 2)
    assert truth.strain.shape == (8,)
    assert truth.location_m[0, 1] == description.beam.face_centre_y_m


@pytest.mark.parametrize('voltage_v', [float('nan'), float('inf')])
def test_non_finite_voltage_refused(description, voltage_v):
    with pytest.raises(ValueError, match='finite'):
        Simulator(description).advance(voltage_v, 0.1)


def test_ideal_and_plant_config_conflict(description):
    from gripper_sim.plant import PlantConfig
    with pytest.raises(ValueError, match='not both'):
        Simulator(description, ideal=True, plant_config=PlantConfig())
