"""Shared fixtures of the controller tests."""
from __future__ import annotations

import pytest

from gripper_description.description import GripperDescription


@pytest.fixture(scope='session')
def description() -> GripperDescription:
    return GripperDescription.default()
