"""The motion observer rides over potentiometer outliers (a wiper lifting off the track)."""
from __future__ import annotations

import pytest

from gripper_control.controller import MotionObserver
from gripper_control.time_optimal import PlantModel

DT_S = 0.002


@pytest.fixture
def observer(description) -> MotionObserver:
    observer = MotionObserver(PlantModel.from_description(description))
    observer.reset(0.04)
    for _ in range(200):
        observer.update(0.04, 0.0, DT_S)
    return observer


def test_a_single_jump_does_not_move_the_estimate(observer):
    for jump_m in (0.007, -0.007):
        observer.update(0.04 + jump_m, 0.0, DT_S)
        assert observer.state[0] == pytest.approx(0.04, abs=1e-6)
        assert observer.state[1] == pytest.approx(0.0, abs=1e-6)
        observer.update(0.04, 0.0, DT_S)
    assert observer.outliers == 0


def test_an_opening_that_stays_elsewhere_is_taken(observer):
    for _ in range(MotionObserver.JUMP_PERSIST_SAMPLES):
        observer.update(0.047, 0.0, DT_S)
    assert observer.state[0] == pytest.approx(0.047, abs=1e-6)
