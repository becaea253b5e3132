"""Tare and zero offsets of an imperfect, untared unit (issue 21), through ContactEstimator.

ROS-free. The strains come from the forward beam model (gripper_estimation.beam.gripper_strains)
with known forces at centred contacts, plus per-gauge zero offsets drawn up to +-20 microstrain
(seeded; 1 microstrain between gauges 1 and 2 reads as 1.56 N) and gauge noise; the opening is
in every sample, at 500 Hz. The estimator is never told the offsets.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gripper_common.reasons import parse_coded
from gripper_estimation.beam import gripper_strains
from gripper_estimation.estimator import ContactEstimator, ContactEstimatorConfig
from gripper_estimation.grasp import GraspClass, GraspConfig
from gripper_estimation.tare import TareEvidence, TareRefusal

RATE_HZ = 500.0
SIGMA = 0.2e-6  # the estimator's default gauge noise
OFFSET_MAX = 20e-6
WIDTH_M = 0.030
GRASP_N = 12.0
SEEDS = (11, 12, 13)


class Unit:
    """One imperfect gripper unit feeding an estimator: zero offsets, noise and a clock."""

    def __init__(self, estimator: ContactEstimator, sections, centre_y_m: float,
                 seed: int) -> None:
        self.estimator = estimator
        self.sections = sections
        self.location_m = np.array([[0.0, centre_y_m], [0.0, centre_y_m]])
        rng = np.random.default_rng(seed)
        self.offsets = rng.uniform(-OFFSET_MAX, OFFSET_MAX, 8)
        self.rng = np.random.default_rng(seed + 1000)
        self.time_s = 0.0

    def feed(self, openings_m, forces_n, extra_offsets=None) -> list:
        """One sample per opening, both fingers at F_z ``forces_n`` (N; 0 = free)."""
        openings = np.asarray(openings_m, dtype=float)
        forces = np.zeros((openings.size, 2, 3))
        forces[:, :, 2] = np.asarray(forces_n, dtype=float).reshape(-1, 1)
        strains = gripper_strains(self.sections, forces, self.location_m) + self.offsets
        if extra_offsets is not None:
            strains = strains + extra_offsets
        strains = strains + self.rng.normal(0.0, SIGMA, strains.shape)
        results = []
        for opening, strain in zip(openings, strains, strict=True):
            self.time_s += 1.0 / RATE_HZ
            results.append(self.estimator.update(self.time_s, strain, float(opening)))
        return results

    def hold(self, opening_m: float, force_n: float, seconds: float) -> list:
        count = round(seconds * RATE_HZ)
        return self.feed(np.full(count, opening_m), np.full(count, force_n))

    def move(self, from_m: float, to_m: float, seconds: float, force_n=0.0) -> list:
        count = round(seconds * RATE_HZ)
        return self.feed(np.linspace(from_m, to_m, count), np.broadcast_to(force_n, (count,)))

    def grasp(self, opening_m: float = WIDTH_M, force_n: float = GRASP_N) -> list:
        """Squeeze to ``force_n`` in 0.2 s at ``opening_m`` and hold for 0.6 s."""
        count = round(0.2 * RATE_HZ)
        self.feed(np.full(count, opening_m), np.linspace(0.0, force_n, count))
        return self.hold(opening_m, force_n, 0.6)


def estimator_for(width_m: float | None) -> ContactEstimator:
    return ContactEstimator(ContactEstimatorConfig(
        grasp=replace(GraspConfig(), object_width_m=width_m)))


@pytest.fixture(params=SEEDS)
def seed(request):
    return request.param


@pytest.fixture
def unit_for(sections, description, seed):
    def make(width_m: float | None) -> Unit:
        return Unit(estimator_for(width_m), sections, description.beam.face_centre_y_m, seed)
    return make


def reply(answer) -> tuple[bool, object, str]:
    ok, message = answer
    code, text = parse_coded(message, TareEvidence, TareRefusal)
    assert code is not None, f'reply without a tare code: {message!r}'
    return ok, code, text


def assert_holding(results, width_m) -> None:
    """The settled grasp: holding force within 2 % of GRASP_N, class PROPER."""
    settled = results[-100:]
    assert all(r.valid for r in settled), settled[-1].invalid_reason
    holding = float(np.mean([r.holding_force_n for r in settled]))
    assert abs(holding - GRASP_N) <= 0.02 * GRASP_N, (holding, width_m)
    for result in settled[-20:]:
        assert all(f.in_contact for f in result.fingers), result.grasp_detail
        assert result.grasp == GraspClass.PROPER, result.grasp_detail


def free_everywhere(results) -> None:
    for result in results:
        assert not any(f.in_contact for f in result.fingers), result.grasp_detail
        assert result.grasp == GraspClass.NO_CONTACT, result.grasp_detail


# (a) accepted with the fingers open, naming the evidence -------------------------------------
@pytest.mark.parametrize('width_m', [WIDTH_M, None])
def test_tare_accepted_with_the_fingers_open(unit_for, width_m):
    unit = unit_for(width_m)
    unit.hold(0.060, 0.0, 0.6)
    ok, code, text = reply(unit.estimator.tare())
    assert ok and code is TareEvidence.FREE_BY_OPENING, text
    assert text.startswith('tared on 200 readings: fingers free by the opening (60.0 mm'), text
    if width_m is not None:
        assert 'object 30 mm' in text, text
    else:
        assert 'no object width set' in text, text
    np.testing.assert_allclose(unit.estimator.diagnostics().offsets, unit.offsets, atol=0.05e-6)


def test_tare_accepted_while_the_fingers_move_freely(unit_for):
    unit = unit_for(None)  # 50 -> 45 mm is not far from an object of unknown width
    unit.move(0.050, 0.045, 0.5)
    ok, code, text = reply(unit.estimator.tare())
    assert ok and code is TareEvidence.FREE_BY_MOTION, text
    assert 'the opening moved' in text, text


# (b) refused in a real grasp -----------------------------------------------------------------
def test_tare_refused_in_a_real_grasp(unit_for):
    unit = unit_for(WIDTH_M)
    unit.hold(0.060, 0.0, 1.2)
    unit.move(0.060, WIDTH_M, 0.5)
    results = unit.grasp()
    assert all(f.in_contact for f in results[-1].fingers), results[-1].grasp_detail
    ok, code, text = reply(unit.estimator.tare())
    assert not ok and code is TareRefusal.IN_CONTACT, text
    assert 'finger 1 and finger 2 in contact' in text, text
    assert_holding(results + unit.hold(WIDTH_M, GRASP_N, 0.2), WIDTH_M)  # nothing changed


def test_tare_refused_while_a_force_changes_with_the_opening(unit_for):
    unit = unit_for(WIDTH_M)
    unit.hold(0.060, 0.0, 1.2)
    unit.move(0.060, WIDTH_M, 0.5)
    unit.grasp()
    unit.move(WIDTH_M, 0.034, 0.2, force_n=np.linspace(GRASP_N, 0.0, 100))  # a release
    released = unit.hold(0.034, 0.0, 0.05)[-1]
    assert not any(f.in_contact for f in released.fingers), released.grasp_detail
    ok, code, text = reply(unit.estimator.tare())
    assert not ok and code is TareRefusal.IN_CONTACT, text
    assert 'changed by' in text and 'while the opening moved' in text, text
    unit.hold(0.034, 0.0, 0.5)  # free since: the reference says so
    ok, code, text = reply(unit.estimator.tare())
    assert ok and code is TareEvidence.FREE_BY_REFERENCE, text


def test_no_evidence_refused_then_the_users_word(unit_for):
    unit = unit_for(WIDTH_M)
    unit.hold(0.035, 0.0, 0.6)  # cold, still and 5 mm above the object: nothing tells
    ok, code, text = reply(unit.estimator.tare())
    assert not ok and code is TareRefusal.NO_EVIDENCE, text
    assert 'tare_free' in text, text
    ok, code, text = reply(unit.estimator.tare_free())
    assert ok and code is TareEvidence.FREE_BY_USER, text
    assert "user's word" in text, text
    free_everywhere(unit.hold(0.035, 0.0, 0.5))
    unit.move(0.035, WIDTH_M, 0.2)
    assert_holding(unit.grasp(), WIDTH_M)


def test_too_few_readings(unit_for):
    unit = unit_for(None)
    unit.hold(0.060, 0.0, 0.1)
    for answer in (unit.estimator.tare(), unit.estimator.tare_free()):
        ok, code, text = reply(answer)
        assert not ok and code is TareRefusal.TOO_FEW_READINGS, text
        assert '50 valid readings of the 200' in text, text


# (c) after the tare the holding force is right -----------------------------------------------
@pytest.mark.parametrize('width_m', [WIDTH_M, None])
def test_grasp_after_a_tare_with_the_fingers_open(unit_for, width_m):
    unit = unit_for(width_m)
    unit.hold(0.060, 0.0, 0.6)
    ok, _, text = reply(unit.estimator.tare())
    assert ok, text
    unit.move(0.060, WIDTH_M, 0.5)
    assert_holding(unit.grasp(), width_m)


# (d) the start-up zero alone does the same ---------------------------------------------------
@pytest.mark.parametrize('width_m, start_m', [(WIDTH_M, 0.060), (None, 0.060), (None, 0.050)])
def test_start_up_zero_alone(unit_for, width_m, start_m):
    unit = unit_for(width_m)
    unit.move(start_m, 0.040, 1.0)  # the first second moving freely
    unit.move(0.040, WIDTH_M, 0.25)
    assert_holding(unit.grasp(), width_m)
    diagnostics = unit.estimator.diagnostics()
    assert diagnostics.tare_stamp_s is None
    assert 'start-up zero' in diagnostics.free_reference, diagnostics.free_reference


# (e) open fingers with only offsets are not in contact ---------------------------------------
@pytest.mark.parametrize('width_m', [WIDTH_M, None])
def test_no_contact_with_the_fingers_open_and_offsets_only(unit_for, width_m):
    unit = unit_for(width_m)
    free_everywhere(unit.hold(0.060, 0.0, 2.0))  # from the very first sample
    free_everywhere(unit.move(0.060, 0.045, 0.5) + unit.hold(0.045, 0.0, 1.0))


def test_offsets_drifting_while_open_are_followed(unit_for, seed):
    """Offsets that drift by up to +-5 microstrain per gauge in 30 s with the fingers open
    (after the start-up zero) never read as contact, and the grasp after is right."""
    unit = unit_for(WIDTH_M)
    unit.hold(0.060, 0.0, 1.2)
    drift = np.random.default_rng(seed + 2000).uniform(-5e-6, 5e-6, 8)
    count = round(30.0 * RATE_HZ)
    ramp = np.linspace(0.0, 1.0, count).reshape(-1, 1) * drift
    free_everywhere(unit.feed(np.full(count, 0.060), np.zeros(count), extra_offsets=ramp))
    unit.offsets = unit.offsets + drift
    free_everywhere(unit.hold(0.060, 0.0, 1.0))
    unit.move(0.060, WIDTH_M, 0.5)
    assert_holding(unit.grasp(), WIDTH_M)
