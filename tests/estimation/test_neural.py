import math

import numpy as np
import pytest

from gripper_estimation.neural import (
    DEFAULT_MODEL_FILE,
    ModelFileError,
    OneHiddenLayerNetwork,
    report_network,
    report_network_inputs,
)
from gripper_estimation.train import generate_calibration_data, train


def _logistic(z):
    return 1.0 / (1.0 + math.exp(-z))


@pytest.mark.parametrize(
    'readings', [(0.0, 0.0, 0.0), (-20.0, -20.0, -20.0), (40.0, 100.0, 60.0), (130.0, 95.0, 280.0)]
)
def test_report_network_matches_hand_computation(readings):
    x1, x2, x3 = ((r + 20.0) / 300.0 for r in readings)
    force = 25.0 * _logistic(2.2 - 19.4 * x1 + 20.8 * x2 + 0.8 * x3)
    dy = 8.0 * _logistic(2.2 + 109.8 * x1 - 85.5 * x2 - 2.3 * x3) + 1.0
    dx = 8.0 * _logistic(-1.3 - 11.7 * x1 + 22.6 * x2 - 31.3 * x3) + 1.0
    np.testing.assert_allclose(report_network(readings), [force, dy, dx], rtol=1e-12)


def test_report_network_values():
    # xi = 1/15 at zero readings: F_z = 25 / (1 + exp(-2.2 + (19.4 - 20.8 - 0.8) / 15)) = 22.82
    np.testing.assert_allclose(report_network_inputs([0.0, 0.0, 0.0]), [1 / 15] * 3)
    assert report_network([0.0, 0.0, 0.0])[0] == pytest.approx(
        25.0 / (1.0 + math.exp(-2.2 - 2.2 / 15))
    )


@pytest.fixture(scope='module')
def small_network():
    data = generate_calibration_data(1500, 1e-7, seed=1, tangential_probability=0.0)
    network, report = train(data, hidden_units=8, max_iterations=150)
    return data, network, report


def test_training_reduces_error(small_network):
    data, network, report = small_network
    assert report['final_loss'] < 0.2 * report['initial_loss']
    fresh = generate_calibration_data(500, 1e-7, seed=2, tangential_probability=0.0)
    rms_fz = np.sqrt(np.mean((network.predict(fresh.strain)[:, 2] - fresh.theta[:, 2]) ** 2))
    assert rms_fz < 0.2 * np.std(fresh.theta[:, 2])


def test_saved_model_reloads_to_same_outputs(small_network, tmp_path):
    data, network, _ = small_network
    path = network.save(tmp_path / 'net.npz')
    loaded = OneHiddenLayerNetwork.load(path)
    np.testing.assert_array_equal(
        loaded.predict(data.strain[:50]), network.predict(data.strain[:50])
    )
    assert loaded.output_names == network.output_names
    assert loaded.metadata['samples'] == 1500
    numeric = np.column_stack(
        [
            (network.predict(data.strain[0] + d) - network.predict(data.strain[0] - d)) / 2e-9
            for d in np.eye(8) * 1e-9
        ]
    )
    np.testing.assert_allclose(network.jacobian(data.strain[0]), numeric, rtol=1e-4, atol=1e-3)


def test_missing_model_file_is_named(tmp_path):
    path = tmp_path / 'absent.npz'
    with pytest.raises(ModelFileError, match='absent.npz'):
        OneHiddenLayerNetwork.load(path)


@pytest.mark.parametrize('content', [b'not a zip file', b'PK\x03\x04 truncated'])
def test_corrupt_model_file_is_named(tmp_path, content):
    path = tmp_path / 'corrupt.npz'
    path.write_bytes(content)
    with pytest.raises(ModelFileError, match='corrupt.npz'):
        OneHiddenLayerNetwork.load(path)


def test_wrong_format_is_named(tmp_path):
    path = tmp_path / 'other.npz'
    np.savez(path, weights=np.zeros(3))
    with pytest.raises(ModelFileError, match='other.npz'):
        OneHiddenLayerNetwork.load(path)


def test_default_model_ships_and_loads():
    if not DEFAULT_MODEL_FILE.is_file():
        pytest.skip('no default model trained yet')
    network = OneHiddenLayerNetwork.load(DEFAULT_MODEL_FILE)
    assert network.w1.shape[1] == 8 and len(network.output_names) == 7
