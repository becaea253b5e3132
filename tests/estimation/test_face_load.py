"""The slip warning (gripper_estimation.face_load): the face load from locked contact points.

The tracker's algebra is checked on the report's forward model (its own equations: a unit test
of one class); what it reads from gauges it did not write is checked on the simulator, whose
gauges are gripper_sim's (the outside world), holding an object pulled along the faces.
"""
import math

import numpy as np
import pytest

from gripper_driver.calibration import Calibration
from gripper_estimation.beam import gripper_strains
from gripper_estimation.estimator import ContactEstimator, ContactEstimatorConfig
from gripper_estimation.face_load import FaceLoadTracker, SlipConfig, locked_force_rows
from gripper_sim.scenario import ObjectSpec, Scenario
from gripper_sim.simulator import Simulator
from gripper_sim.slip import FaceLoad

SAMPLE_S = 0.002
LOCATIONS_M = np.array([[0.001, 0.024], [-0.002, 0.027]])   # (d_x, d_y) per finger


def strains(sections, own_forces_n, locations_m=LOCATIONS_M):
    return gripper_strains(sections, np.asarray(own_forces_n, dtype=float), locations_m)


def test_a_pull_reads_as_load_and_a_tilt_as_none(sections):
    load_row, normal_row = locked_force_rows(sections, LOCATIONS_M)
    pull = strains(sections, [[0.0, 1.5, 6.0], [0.0, 2.5, 6.0]])   # same +y in own frames
    assert load_row @ pull == pytest.approx(4.0, abs=1e-9)
    assert normal_row @ pull == pytest.approx(12.0, abs=1e-9)
    tilt = strains(sections, [[0.4, 2.0, 6.0], [0.4, -2.0, 6.0]])   # F_y2 = -F_y1 (own)
    assert load_row @ tilt == pytest.approx(0.0, abs=1e-9)


def test_a_slide_reads_as_load_in_its_direction(sections):
    """Contacts that move by s along both faces at F_z raise the front gauges as a load of
    F_z s / (S/A + d_z) would: a slide under way keeps the warning up."""
    load_row, _ = locked_force_rows(sections, LOCATIONS_M)
    fz, slide_m = 10.0, 1e-3
    at_lock = strains(sections, [[0.0, 0.0, fz]] * 2)
    slid = strains(sections, [[0.0, 0.0, fz]] * 2, LOCATIONS_M + [0.0, slide_m])
    per_finger = fz * slide_m / (sections.bending_n_m / sections.axial_n + sections.dz_m)
    reading = load_row @ (slid - at_lock)
    assert reading > 0.0
    assert reading == pytest.approx(2.0 * per_finger, rel=0.1)


def test_slip_is_warned_at_its_level_and_not_below(sections):
    config = SlipConfig(friction_coefficient=0.3, warning_fraction=0.7, filter_samples=1)
    tracker = FaceLoadTracker(sections, config, strain_sigma=1e-9, drift_per_sqrt_s=0.0)
    held = strains(sections, [[0.0, 0.0, 5.0]] * 2)
    tracker.lock(0.0, LOCATIONS_M, held, samples=250)
    level_n = config.warning_level * 10.0          # 2.1 N on 2 x 5 N
    below = tracker.update(0.1, strains(sections, [[0.0, 0.45 * level_n, 5.0]] * 2))
    assert below.friction_use == pytest.approx(0.9 * config.warning_level, rel=1e-6)
    assert not below.slipping and below.probability < 1e-6
    above = tracker.update(0.2, strains(sections, [[0.0, -0.55 * level_n, 5.0]] * 2))
    assert above.face_load_n == pytest.approx(-1.1 * level_n, rel=1e-6)
    assert above.slipping and above.probability > 0.999


def test_the_drift_since_the_lock_makes_it_less_sure(sections):
    config = SlipConfig(filter_samples=1)
    tracker = FaceLoadTracker(sections, config, strain_sigma=0.2e-6,
                              drift_per_sqrt_s=0.02e-6)
    held = strains(sections, [[0.0, 0.0, 5.0]] * 2)
    tracker.lock(0.0, LOCATIONS_M, held, samples=250)
    loaded = strains(sections, [[0.0, 1.3, 5.0]] * 2)   # friction use 0.26 > 0.21
    early, late = tracker.update(1.0, loaded), tracker.update(600.0, loaded)
    assert late.face_load_stddev_n > 2.0 * early.face_load_stddev_n
    assert late.probability < early.probability


def test_unlocked_reports_nothing(sections):
    tracker = FaceLoadTracker(sections, SlipConfig(), 0.2e-6, 0.0)
    report = tracker.update(0.0, np.zeros(8))
    assert not report.tracking and not report.slipping
    assert math.isnan(report.face_load_n) and math.isnan(report.friction_use)


@pytest.mark.parametrize('field, value', [
    ('friction_coefficient', math.nan), ('friction_coefficient', 0.0),
    ('warning_fraction', 1.5), ('min_probability', 1.0), ('min_probability', 0.2),
    ('filter_samples', 0), ('min_normal_force_n', -1.0), ('lock_steady_fraction', math.inf)])
def test_bad_settings_are_refused(field, value):
    config = SlipConfig(**{field: value})
    assert field in config.check()
    with pytest.raises(ValueError, match=field):
        ContactEstimator(ContactEstimatorConfig(slip=config))


# On the simulator's gauges ----------------------------------------------------------------

def held_object(description, load: FaceLoad, hold_n: float = 5.0, seed: int = 0) -> Simulator:
    """A centred 3 cm object (friction 0.4) held at ``hold_n`` per finger by the locked screw."""
    spec = ObjectSpec(width_m=0.03, friction_coefficient=0.4, mass_kg=0.1, face_load=load)
    opening_m = spec.width_m - 2.0 * hold_n / spec.contact_stiffness_n_per_m
    return Simulator(description, Scenario('pulled', object=spec, initial_opening_m=opening_m),
                     seed=seed)


def run_estimator(sim: Simulator, estimator: ContactEstimator, duration_s: float):
    """Sample at 500 Hz at 0 V, through the driver's calibration (noise, quantisation):
    (time, true load on the faces, slide, lost, result) each."""
    calibration = Calibration(sim.description.potentiometer, sim.description.bridge)
    out = []
    for _ in range(round(duration_s / SAMPLE_S)):
        sim.advance(0.0, SAMPLE_S)
        sample = calibration.apply(sim.sample())
        result = estimator.update(sample.raw.stamp_s, sample.strain, sample.opening_m)
        slider = sim.contact.slider
        out.append((sim.time_s, sum(slider.face_forces_n), slider.slide_m, slider.lost, result))
    return out


def test_a_pull_on_the_simulators_gauges_is_warned_before_the_object_slides(description):
    sim = held_object(description, FaceLoad('ramp', force_n=8.0, rate_n_per_s=1.0,
                                            start_s=3.0))
    estimator = ContactEstimator(description=description)
    trace = run_estimator(sim, estimator, 9.0)
    tracked = [(t, load, r.slip) for t, load, slide, lost, r in trace
               if r.slip.tracking and slide == 0.0]
    assert tracked and tracked[0][0] < 3.0, 'the grasp was locked before the pull began'
    errors = np.array([report.face_load_n - load for _, load, report in tracked])
    sds = np.array([report.face_load_stddev_n for _, _, report in tracked])
    assert np.max(np.abs(errors) / sds) < 5.0, 'the stddev does not cover the error'
    assert np.max(np.abs(errors[50:])) < 0.5, 'a full window reads the load within 0.5 N'
    warned = next(t for t, _, report in tracked if report.slipping)
    slid = next(t for t, _, slide, _, _ in trace if slide != 0.0)
    assert slid - warned > 0.5, f'warned at {warned:.2f} s, slid at {slid:.2f} s'
    assert trace[-1][3], 'unheld, the object slides out'
    assert not trace[-1][4].slip.tracking


def test_a_still_object_raises_no_alarm(description):
    sim = held_object(description, FaceLoad('ramp', force_n=0.0, rate_n_per_s=1.0), seed=3)
    estimator = ContactEstimator(description=description)
    trace = run_estimator(sim, estimator, 60.0)
    reports = [r.slip for *_, r in trace if r.slip.tracking]
    assert len(reports) > 0.9 * len(trace)
    assert not any(report.slipping for report in reports)
    assert max(report.probability for report in reports) < 0.5
