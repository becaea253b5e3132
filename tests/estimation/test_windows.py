import numpy as np
import pytest

from gripper_estimation.windows import RunningWindow


@pytest.mark.parametrize('length, resum_every', [(1, 1000), (4, 1000), (4, 3), (7, 1)])
def test_mean_and_sum_of_the_last_samples(rng, length, resum_every):
    window = RunningWindow(length, 3, resum_every=resum_every)
    samples = rng.normal(size=(25, 3))
    for k, sample in enumerate(samples):
        window.append(sample)
        last = samples[max(0, k + 1 - length): k + 1]
        assert len(window) == len(last)
        np.testing.assert_allclose(window.sum, last.sum(axis=0), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(window.mean(), last.mean(axis=0), rtol=1e-12, atol=1e-12)


def test_reset_forgets_everything(rng):
    window = RunningWindow(3, 2)
    for sample in rng.normal(size=(5, 2)):
        window.append(sample)
    window.reset()
    assert len(window) == 0
    assert np.all(np.isnan(window.mean()))
    np.testing.assert_array_equal(window.sum, np.zeros(2))
    window.append(np.array([1.0, -2.0]))
    np.testing.assert_array_equal(window.mean(), [1.0, -2.0])


def test_sum_is_a_copy():
    window = RunningWindow(2, 1)
    window.append(np.array([1.0]))
    window.sum[0] = 99.0
    np.testing.assert_array_equal(window.sum, [1.0])


@pytest.mark.parametrize('args', [(0, 8), (5, 0), (5, 8, 0)])
def test_bad_sizes_refused(args):
    with pytest.raises(ValueError, match='must be >= 1'):
        RunningWindow(*args)
