import math

import numpy as np
import pytest

from gripper_estimation.beam import gripper_strains
from gripper_estimation.estimator import ContactEstimator, ContactEstimatorConfig, ValidityConfig
from gripper_estimation.grasp import GraspClass
from gripper_estimation.neural import DEFAULT_MODEL_FILE

SIGMA = 0.2e-6


def strains(
    sections, force=(0.0, 0.0, 10.0), loc1=(0.0, 0.025), loc2=(0.0, 0.025), touching=(True, True)
):
    force2 = (force[0], -force[1], force[2])
    forces = np.array([force if touching[0] else (0, 0, 0), force2 if touching[1] else (0, 0, 0)])
    return gripper_strains(sections, forces, [loc1, loc2])


def run(estimator, strain, rng, count=30, start_s=0.0, noise=SIGMA, opening_m=0.04):
    result = None
    for k in range(count):
        result = estimator.update(start_s + 0.002 * k, strain + rng.normal(0.0, noise, 8),
                                  opening_m)
    return result


@pytest.mark.parametrize('method', ['model', 'decoupled', 'nn'])
def test_proper_grasp(sections, rng, method):
    if method == 'nn' and not DEFAULT_MODEL_FILE.is_file():
        pytest.skip('no default model')
    estimator = ContactEstimator(ContactEstimatorConfig(method=method))
    result = run(estimator, strains(sections), rng)
    assert result.valid, result.invalid_reason
    assert result.grasp == GraspClass.PROPER, result.grasp_detail
    assert result.holding_force_n == pytest.approx(10.0, abs=0.5)
    assert all(f.in_contact for f in result.fingers)
    assert result.method == method
    finger = result.fingers[0]
    assert np.all(np.abs(finger.location_m) <= 4.0 * finger.location_stddev_m + 1e-4)


def test_model_reports_tangential_and_location(sections, rng):
    estimator = ContactEstimator()
    result = run(estimator, strains(sections, (3.0, 0.0, 15.0), (0.002, 0.03), (-0.001, 0.02)), rng)
    first, second = result.fingers
    assert first.tangential_valid and first.location_valid
    assert first.force_n[0] == pytest.approx(3.0, abs=4 * first.force_stddev_n[0])
    np.testing.assert_allclose(
        first.location_m, (0.002, 0.005), atol=4 * first.location_stddev_m.max()
    )
    assert second.force_n[1] == pytest.approx(-first.force_n[1])
    assert result.grasp == GraspClass.IMPROPER and 'tilted' in result.grasp_detail


def test_one_finger_is_marked_assumed(sections, rng):
    estimator = ContactEstimator()
    result = run(estimator, strains(sections, touching=(False, True)), rng)
    assert result.grasp == GraspClass.ONE_FINGER and 'only finger 2' in result.grasp_detail
    finger = result.fingers[1]
    assert finger.in_contact and not result.fingers[0].in_contact
    assert not finger.tangential_valid and not finger.location_valid and finger.location_assumed
    assert result.holding_force_n == pytest.approx(10.0, abs=0.5)
    assert math.isinf(finger.force_stddev_n[0])


def test_no_contact_and_tare(sections, rng):
    estimator = ContactEstimator()
    offset = np.array([1.0, 1.2, -1.0, 2.0, -2.0, -2.1, 0.5, 1.0]) * 1e-6  # untared offsets
    result = run(estimator, offset, rng, count=250, opening_m=0.06)  # open: free by the opening
    assert result.grasp == GraspClass.NO_CONTACT
    ok, message = estimator.tare()
    assert ok, message
    result = run(estimator, offset + strains(sections), rng, start_s=1.0)
    assert result.grasp == GraspClass.PROPER and result.holding_force_n == pytest.approx(
        10, abs=0.5
    )
    ok, message = estimator.tare()
    assert not ok and 'in contact' in message


def test_invalid_inputs_never_raise(sections, rng):
    estimator = ContactEstimator(
        ContactEstimatorConfig(validity=ValidityConfig(saturation_strain=1e-3, stuck_samples=20))
    )
    good = strains(sections)
    run(estimator, good, rng)
    bad = good.copy()
    bad[2] = np.nan
    result = estimator.update(1.0, bad)
    assert not result.valid and 'gauge 3 reads nan' in result.invalid_reason
    assert math.isnan(result.holding_force_n)
    bad = good.copy()
    bad[6] = np.inf
    assert 'gauge 7' in estimator.update(1.0, bad).invalid_reason
    bad = good.copy()
    bad[0] = 2e-3
    assert 'gauge 1 saturated' in estimator.update(1.0, bad).invalid_reason
    flags = np.zeros(8, dtype=bool)
    flags[4] = True
    assert 'gauge 5 saturated' in estimator.update(1.0, good, saturated=flags).invalid_reason
    assert 'expected 8 strains' in estimator.update(1.0, [1.0, 2.0]).invalid_reason
    assert not estimator.update(1.0, 'garbage').valid
    assert run(estimator, good, rng, start_s=2.0).valid  # recovers


def test_stuck_gauge(sections, rng):
    estimator = ContactEstimator(ContactEstimatorConfig(validity=ValidityConfig(stuck_samples=20)))
    good = strains(sections)
    result = None
    for k in range(40):
        sample = good + rng.normal(0.0, SIGMA, 8)
        sample[3] = 1.234e-6
        result = estimator.update(0.002 * k, sample)
    assert not result.valid and 'gauge 4 stuck' in result.invalid_reason
    # noiseless data (every gauge constant) is not a stuck gauge
    quiet = ContactEstimator(ContactEstimatorConfig(validity=ValidityConfig(stuck_samples=20)))
    assert run(quiet, good, rng, count=40, noise=0.0).valid


def test_unexplained_readings_flagged(sections, rng):
    estimator = ContactEstimator()
    broken = strains(sections)
    broken[5] += 3e-6  # gauge 6 off by 3 microstrain: the two eq. 4.45 disagree
    result = run(estimator, broken, rng)
    assert not result.valid and 'not explained by the beam model' in result.invalid_reason
    assert abs(estimator.diagnostics().force_z_mismatch_n) > 3.0


def _hold_with_drift(config, sections, mismatch_strain: float, hold_s: float,
                     rate_hz: float = 50.0):
    """Free and open for 2 s (the start-up zero), then a 10 N grasp held ``hold_s`` while
    gauges 2 and 6 drift apart to ``mismatch_strain`` (the two eq. 4.45 disagree), at
    ``rate_hz`` with a twentieth of the configured noise (none would read as stuck gauges);
    the last estimate."""
    estimator = ContactEstimator(config)
    rng = np.random.default_rng(3)
    for k in range(100):
        estimator.update(0.02 * k, rng.normal(0.0, 0.01e-6, 8), 0.065)
    held = strains(sections)
    count = int(hold_s * rate_hz)
    result = None
    for k in range(count + 1):
        drift = np.zeros(8)
        drift[[1, 5]] = 0.5 * mismatch_strain * k / count * np.array([1.0, -1.0])
        result = estimator.update(2.0 + k / rate_hz,
                                  held + drift + rng.normal(0.0, 0.01e-6, 8), 0.03)
    return result


def test_zero_drift_during_a_long_hold_is_not_a_fault(sections):
    """While a finger touches the zero cannot follow the gauges: 1 uE of mismatch grown
    over a 10 min hold is the drift of 0.02 uE/sqrt(s) (the default), not a model failure;
    the same mismatch one second into a grasp is."""
    for config in (ContactEstimatorConfig(), ContactEstimatorConfig(strain_drift_per_sqrt_s=0.0)):
        # 5 Hz: the drift allowance grows with the hold's time, not its number of samples
        long_hold = _hold_with_drift(config, sections, 1e-6, 600.0, rate_hz=5.0)
        assert long_hold.holding_force_n == pytest.approx(10.0, abs=1.0)
        if config.strain_drift_per_sqrt_s > 0.0:
            assert long_hold.valid, long_hold.invalid_reason
        else:
            assert not long_hold.valid and 'not explained' in long_hold.invalid_reason
    sudden = _hold_with_drift(ContactEstimatorConfig(), sections, 1e-6, 1.0)
    assert not sudden.valid and 'not explained' in sudden.invalid_reason


def test_a_tare_after_a_release_takes_no_reading_of_the_touch(sections, rng):
    """A tare on evidence averages only readings taken since a finger last touched: right
    after a release it asks to retry, and once the window is free the zero is the free
    gauges' (a window still holding readings of a 12 N touch would read 0.3 N per 5 of
    them)."""
    from gripper_estimation.tare import TareRefusal

    estimator = ContactEstimator()
    offsets = np.array([1.0, 1.25, -0.5, 0.8, -0.6, -0.35, 0.3, 0.2]) * 1e-6
    run(estimator, offsets, rng, count=600, opening_m=0.065)          # start-up zero, open
    held = strains(sections, (0.0, 0.0, 12.0)) + offsets
    run(estimator, held, rng, count=250, start_s=1.2, opening_m=0.03)
    run(estimator, offsets, rng, count=50, start_s=1.7, opening_m=0.03)  # released
    ok, message = estimator.tare()
    assert not ok and message.startswith(TareRefusal.TOO_FEW_READINGS.value), message
    assert 'since a finger last touched' in message, message
    run(estimator, offsets, rng, count=200, start_s=1.8, opening_m=0.03)
    ok, message = estimator.tare()
    assert ok, message
    np.testing.assert_allclose(estimator.diagnostics().offsets, offsets, atol=3 * SIGMA / 14)
    result = run(estimator, held, rng, count=100, start_s=2.3, opening_m=0.03)
    assert result.holding_force_n == pytest.approx(12.0, abs=0.1)


def test_drift_tracked_out_of_contact(sections, rng):
    from gripper_estimation.tare import TareConfig

    config = ContactEstimatorConfig(
        tare=TareConfig(drift_time_constant_s=0.5, drift_max_rate_per_s=1e-5, holdoff_s=0.1)
    )
    estimator = ContactEstimator(config)
    run(estimator, np.zeros(8), rng, count=600, opening_m=0.06)  # the start-up zero, open
    drift = np.full(8, 3e-7)
    run(estimator, drift, rng, count=1500, start_s=1.2)  # then only the reference says free
    np.testing.assert_allclose(estimator.diagnostics().drift, drift, atol=1e-7)


def test_bad_config_refused():
    with pytest.raises(ValueError, match='method'):
        ContactEstimator(ContactEstimatorConfig(method='magic'))


def test_missing_model_file_named(tmp_path):
    from gripper_estimation.neural import ModelFileError

    with pytest.raises(ModelFileError, match='nothing.npz'):
        ContactEstimator(ContactEstimatorConfig(method='nn', model_file=tmp_path / 'nothing.npz'))


def test_insignificant_tangential_is_not_a_tilt(sections, rng):
    """A proper grasp at low force: the noisy F_y must not be called a tilt (significance)."""
    estimator = ContactEstimator()
    result = run(estimator, strains(sections, (0.0, 0.0, 2.0)), rng, count=300)
    assert result.grasp == GraspClass.PROPER, result.grasp_detail
    finger = result.fingers[0]
    assert finger.location_valid
    assert np.all(np.abs(finger.location_m) <= 4.0 * finger.location_stddev_m + 1e-4)


def test_long_window_restarts_at_contact_and_sharpens_location(sections, rng):
    estimator = ContactEstimator()
    run(estimator, np.zeros(8), rng, count=20)
    early = run(estimator, strains(sections), rng, count=5, start_s=1.0).fingers[0]
    late = run(estimator, strains(sections), rng, count=300, start_s=1.1).fingers[0]
    assert late.location_stddev_m[1] < 0.3 * early.location_stddev_m[1]


@pytest.mark.parametrize('field, value', [('location_filter_samples', 0),
                                          ('tangential_prior_sigma_n', 0.0),
                                          ('tangential_significance_k', -1.0)])
def test_new_config_bounds_refused(field, value):
    from dataclasses import replace

    with pytest.raises(ValueError, match=field):
        ContactEstimator(replace(ContactEstimatorConfig(), **{field: value}))


def test_the_location_stddev_counts_the_tare_noise(sections):
    """A tare of 200 readings is about as noisy as the 250-sample location window and stays
    in every estimate until the next zero: over trials each tared afresh on noisy readings,
    2 stddevs cover 93-99.5 % of the location errors (98 % here; with the window's noise
    alone, 90 %)."""
    rng = np.random.default_rng(7)
    load = strains(sections, loc1=(0.001, 0.030), loc2=(-0.001, 0.020))
    truths = ((0.001, 0.005), (-0.001, -0.005))  # face-centred
    inside = []
    config = ContactEstimatorConfig(strain_sigma=SIGMA, strain_drift_per_sqrt_s=0.0)  # none here
    for _ in range(40):
        estimator = ContactEstimator(config)
        run(estimator, np.zeros(8), rng, count=250, opening_m=0.06)
        ok, message = estimator.tare()
        assert ok, message
        result = run(estimator, load, rng, count=260, start_s=1.0)
        for finger, truth in zip(result.fingers, truths, strict=True):
            inside.extend(np.abs(finger.location_m - truth) <= 2.0 * finger.location_stddev_m)
    assert 0.93 <= np.mean(inside) <= 0.995, np.mean(inside)
