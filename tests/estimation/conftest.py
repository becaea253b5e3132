import numpy as np
import pytest

from gripper_description.description import GripperDescription
from gripper_estimation.beam import BeamSections
from gripper_estimation.inverse import FaceExtent


@pytest.fixture(scope='session')
def description():
    return GripperDescription.default()


@pytest.fixture(scope='session')
def sections(description):
    return BeamSections.from_params(description.beam)


@pytest.fixture(scope='session')
def face(description):
    return FaceExtent.from_params(description.beam)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
