import math

import numpy as np
import pytest

from gripper_estimation.contact_detection import ContactDetectionConfig, ContactDetector
from gripper_estimation.grasp import FingerContactView, GraspClass, GraspConfig, classify_grasp
from gripper_estimation.tare import TareConfig, ZeroTracker


def view(contact=True, force=(0.0, 0.0, 10.0), location=(0.0, 0.0), valid=True):
    return FingerContactView(contact, np.array(force), np.array(location), valid, valid)


@pytest.mark.parametrize(
    'fingers, holding, expected, text',
    [
        ((view(), view()), 10.0, GraspClass.PROPER, 'near the face centre'),
        ((view(False), view(False)), 0.0, GraspClass.NO_CONTACT, 'no finger'),
        ((view(), view(False)), 10.0, GraspClass.ONE_FINGER, 'only finger 1 in contact'),
        ((view(False), view()), 10.0, GraspClass.ONE_FINGER, 'only finger 2 in contact'),
        (
            (view(), view(location=(0.0, 0.013))),
            10.0,
            GraspClass.IMPROPER,
            'finger 2 contact 2 mm from the top edge',
        ),
        (
            (view(location=(0.0, -0.017)), view()),
            10.0,
            GraspClass.IMPROPER,
            'finger 1 contact 2 mm beyond the bottom edge',
        ),
        (
            (view(force=(3.1, 0.0, 10.0)), view(force=(3.1, 0.0, 10.0))),
            10.0,
            GraspClass.IMPROPER,
            'tangential force 3.1 N: object tilted',
        ),
        (
            (view(force=(0, 0, 0.5)), view(force=(0, 0, 0.5))),
            0.5,
            GraspClass.IMPROPER,
            'holding force',
        ),
    ],
)
def test_grasp_classes(face, fingers, holding, expected, text):
    grasp, detail = classify_grasp(fingers, face, GraspConfig(), holding)
    assert grasp == expected and text in detail, detail


def test_opening_as_evidence(face):
    config = GraspConfig(object_width_m=0.040)
    assert classify_grasp((view(), view()), face, config, 10.0, 0.0405)[0] == GraspClass.PROPER
    grasp, detail = classify_grasp((view(), view()), face, config, 10.0, 0.030)
    assert grasp == GraspClass.IMPROPER and 'object width' in detail


def test_hysteresis():
    detector = ContactDetector(ContactDetectionConfig(on_threshold_n=1.0, off_threshold_n=0.5))
    states = [detector.update([f, 0.0])[0] for f in (0.2, 0.9, 1.1, 0.8, 0.6, 0.4, 0.9, 1.2)]
    assert states == [False, False, True, True, True, False, False, True]


def test_thresholds_never_below_the_noise():
    """At the report's 0.8 uE a finger's F_z is 1.7 N per sample: 5 sigma of a 10-sample
    window against a 200-reading reference is 2.8 N, above the configured 1 N; a reference of
    4 readings raises it further; without noise the configured thresholds hold."""
    config = ContactDetectionConfig(on_threshold_n=1.0, off_threshold_n=0.5)
    quiet = ContactDetector(config)
    assert (quiet.on_n, quiet.off_n) == (1.0, 0.5)
    noisy = ContactDetector(config, sample_noise_n=1.7, window_samples=10)
    noisy.set_reference([0.0, 0.0], samples=200)
    assert noisy.on_n == pytest.approx(5 * 1.7 * (1 / 10 + 1 / 200) ** 0.5)
    assert noisy.off_n == pytest.approx(3 * 1.7 * (1 / 10 + 1 / 200) ** 0.5)
    assert noisy.update([2.0, 0.0]) == (False, False)   # 2 N is noise here
    assert noisy.update([3.0, 0.0]) == (True, False)
    young = noisy.on_n
    noisy.set_reference([0.0, 0.0], samples=4)
    assert noisy.on_n > 1.5 * young


def test_bad_hysteresis_refused():
    with pytest.raises(ValueError, match='off_threshold_n'):
        ContactDetector(ContactDetectionConfig(on_threshold_n=0.5, off_threshold_n=1.0))


def test_tare_refused_in_contact_and_before_window():
    tracker = ZeroTracker(TareConfig(window_samples=10))
    ok, message = tracker.tare(0.0, (False, False))
    assert not ok and '0 valid readings of the 10' in message
    for _ in range(10):
        tracker.record(np.full(8, 1e-6))
    ok, message = tracker.tare(1.0, (False, True))
    assert not ok and 'finger 2 in contact' in message
    ok, _ = tracker.tare(1.0, (False, False))
    assert ok
    np.testing.assert_allclose(tracker.offsets, 1e-6)


def test_drift_tracking_is_slow_and_rate_limited():
    config = TareConfig(drift_time_constant_s=1.0, drift_max_rate_per_s=1e-7, holdoff_s=0.1)
    tracker = ZeroTracker(config)
    reading = np.full(8, 1e-6)
    stamps = np.arange(0.0, 20.0, 0.01)
    for stamp in stamps[:500]:  # 5 s: the rate limit (1e-7 / s) dominates the 1 s time constant
        tracker.track(stamp, reading, any_contact=False)
    assert np.all(tracker.drift <= 5e-7 + 1e-12) and np.all(tracker.drift > 4e-7)
    for stamp in stamps[500:]:
        tracker.track(stamp, reading, any_contact=False)
    np.testing.assert_allclose(tracker.offsets, 1e-6, rtol=1e-2)
    frozen = tracker.offsets.copy()
    for stamp in stamps[-100:] + 20.0:
        tracker.track(stamp, reading * 5.0, any_contact=True)
    np.testing.assert_array_equal(tracker.offsets, frozen)


def test_tilt_needs_significance(face):
    tilted = view(force=(3.1, 0.0, 10.0))
    noisy = FingerContactView(True, np.array([3.1, 0.0, 10.0]), np.zeros(2), True, True, False)
    assert classify_grasp((tilted, tilted), face, GraspConfig(), 10.0)[0] == GraspClass.IMPROPER
    assert classify_grasp((noisy, noisy), face, GraspConfig(), 10.0)[0] == GraspClass.PROPER


def test_an_undetermined_location_decides_only_when_clear_of_the_edges(face):
    """Face 12.5 x 30 mm, margin 3 mm: the box of one stddev (the default k) around the
    location must lie within +-3.25 x +-12 mm."""
    def undetermined(location_m, stddev_m):
        return FingerContactView(True, np.array([0.0, 0.0, 2.0]), np.array(location_m), False,
                                 True, False, np.array(stddev_m))
    centre = view(force=(0.0, 0.0, 2.0))
    clear = undetermined((0.001, 0.004), (0.002, 0.0079))      # reaches 3.0 x 11.9 mm
    grasp, detail = classify_grasp((clear, centre), face, GraspConfig(), 2.0)
    assert grasp == GraspClass.PROPER, detail
    for location_m, stddev_m in (((0.001, 0.004), (0.002, 0.0081)),   # reaches 12.1 mm
                                 ((0.0015, 0.0), (0.002, 0.005)),      # reaches 3.5 mm in x
                                 ((0.0, 0.0), (np.inf, np.inf))):      # nothing known
        grasp, detail = classify_grasp((undetermined(location_m, stddev_m), centre), face,
                                       GraspConfig(), 2.0)
        assert grasp == GraspClass.IMPROPER, (location_m, stddev_m)
        assert 'finger 1 contact location not determined' in detail
    # without stddevs an undetermined location decides nothing, as before
    bare = FingerContactView(True, np.array([0.0, 0.0, 2.0]), np.zeros(2), False, True, False)
    assert classify_grasp((bare, centre), face, GraspConfig(), 2.0)[0] == GraspClass.IMPROPER
    assert GraspConfig(location_confidence_k=math.nan).check() is not None
    k2 = GraspConfig(location_confidence_k=2.0)  # a stricter k refuses the first box
    assert classify_grasp((clear, centre), face, k2, 2.0)[0] == GraspClass.IMPROPER


def test_the_zero_knows_how_noisy_it_is():
    """A tare averages its window: its noise is 1 / n of a reading's; an exponential tracker
    of gain g settles at g / (2 - g), whatever it started from."""
    config = TareConfig(window_samples=50, holdoff_s=0.0, free_time_constant_s=0.5)
    tracker = ZeroTracker(config)
    assert math.isinf(tracker.variance_share)  # no zero yet
    for _ in range(50):
        tracker.record(np.zeros(8))
    ok, _ = tracker.tare(1.0, (False, False))
    assert ok and tracker.variance_share == pytest.approx(1.0 / 50)
    for stamp in np.arange(1.0, 11.0, 0.002):
        tracker.track(stamp, np.zeros(8), any_contact=False, fast=True)
    gain = 0.002 / (0.5 + 0.002)
    assert tracker.variance_share == pytest.approx(gain / (2.0 - gain), rel=1e-3)
