"""The contact network trained on a calibration bench of one unit (gripper_sim.calibration_bench)
instead of on the project's beam model: the conversion of a recording to the network's
(strain, theta) layout, its tare, and that the unit's own network beats the nominal one."""
from __future__ import annotations

import numpy as np
import pytest

from gripper_description.description import GripperDescription
from gripper_estimation.beam import BeamSections
from gripper_estimation.inverse import model_strains
from gripper_estimation.neural import OneHiddenLayerNetwork
from gripper_estimation.train import (
    BENCH_FZ_WEIGHT,
    CalibrationData,
    bench_training_data,
    force_z_weights,
    generate_calibration_data,
    main,
    train,
)
from gripper_sim.calibration_bench import BenchRecording, record, training_plan
from gripper_sim.gauges import GaugeUnit

DESCRIPTION = GripperDescription.default()
BEAM = DESCRIPTION.beam
SECTIONS = BeamSections.from_params(BEAM)


@pytest.fixture(scope='module')
def exact_recording():
    """The exact-model unit (SPEC §6 term for term, zero offsets 0) on the training plan:
    the whole face, tangential loads up to 3 N, 5 unloaded readings first."""
    plan = training_plan(80, np.random.default_rng(11), BEAM, unloaded=5)
    return record(DESCRIPTION, GaugeUnit.exact(BEAM), plan, samples_per_load=50, seed=11)


def test_bench_recording_converts_to_the_theta_of_the_model(exact_recording):
    """Pins the conversion: on the exact unit, model_strains(theta) reproduces the tared
    readings within their noise. A d_y taken from the face centre, finger 2's own-frame F_y
    or finger 2's d_x mirrored would leave residuals of 17-130 sigma."""
    data = bench_training_data(exact_recording)
    assert data.strain.shape == (80, 8) and data.theta.shape == (80, 7)
    assert data.metadata['source'] == 'bench' and data.metadata['loads'] == 80
    assert data.metadata['unloaded'] == 5 and 'unloaded' in data.metadata['tare']
    # The exact unit has no zero offsets: its tare is the noise of 5 averaged readings.
    assert np.abs(data.metadata['tare_offsets_ue']).max() < 5 * data.strain_sigma * 1e6
    residual = (data.strain - model_strains(SECTIONS, data.theta)) / data.strain_sigma
    assert 0.7 < np.sqrt(np.mean(residual**2)) < 1.3
    assert np.abs(residual).max() < 5.0
    # The test has teeth: finger 1's d_y measured from the face centre is far off.
    shifted = data.theta - np.array([0, 0, 0, 0, BEAM.face_centre_y_m, 0, 0])
    wrong = (data.strain - model_strains(SECTIONS, shifted)) / data.strain_sigma
    assert np.sqrt(np.mean(wrong**2)) > 10.0
    # Whole face, F_z 1-25 N, tangential up to 3 N: the domain the estimator meets.
    assert data.theta[:, 2].min() >= 1.0 and data.theta[:, 2].max() <= 25.0
    assert np.abs(data.theta[:, :2]).max() <= 3.0
    assert np.abs(data.theta[:, 4] - BEAM.face_centre_y_m).max() > 0.3 * BEAM.face_length_m


def test_tare_is_the_unloaded_reading_or_the_fitted_zero():
    """A drawn unit's zero (several uE) is what the bench's unloaded readings give, and what
    the gauge sensitivity's fitted offsets give when a recording has none."""
    unit = GaugeUnit.numbered(BEAM, 3)
    plan = training_plan(60, np.random.default_rng(5), BEAM, unloaded=10)
    recording = record(DESCRIPTION, unit, plan, samples_per_load=50, seed=5)
    noise = recording.noise_strain
    from_unloaded = bench_training_data(recording)
    tare = np.array(from_unloaded.metadata['tare_offsets_ue']) * 1e-6
    assert np.abs(tare - unit.zero_offset).max() < 4 * noise / np.sqrt(10)
    assert np.abs(unit.zero_offset).max() > 20 * noise       # the tare matters
    no_zero = BenchRecording(recording.forces_n[10:], recording.locations_m[10:],
                             recording.strains[10:], noise)
    fitted = bench_training_data(no_zero)
    assert 'fitted' in fitted.metadata['tare']
    fitted_tare = np.array(fitted.metadata['tare_offsets_ue']) * 1e-6
    assert np.abs(fitted_tare - unit.zero_offset).max() < 4 * noise
    given = bench_training_data(no_zero, offsets=unit.zero_offset)
    np.testing.assert_allclose(given.strain, recording.strains[10:] - unit.zero_offset)


def test_bench_recording_refused_when_one_theta_cannot_describe_it(exact_recording):
    forces = exact_recording.forces_n.copy()
    forces[7, 1, 1] = -forces[7, 1, 1] + 0.5     # finger 2's F_y not -F_y of finger 1's
    with pytest.raises(ValueError, match="finger 2's force differs"):
        bench_training_data({'forces_n': forces, 'locations_m': exact_recording.locations_m,
                             'strains': exact_recording.strains,
                             'noise_strain': exact_recording.noise_strain})
    forces = exact_recording.forces_n.copy()
    forces[9, 1] = 0.0                           # finger 2 out of contact
    with pytest.raises(ValueError, match='both fingers'):
        bench_training_data({'forces_n': forces, 'locations_m': exact_recording.locations_m,
                             'strains': exact_recording.strains,
                             'noise_strain': exact_recording.noise_strain})


def test_cli_trains_on_a_bench_file(exact_recording, tmp_path, capsys):
    path = tmp_path / 'bench.npz'
    BenchRecording(exact_recording.forces_n, exact_recording.locations_m,
                   exact_recording.strains, exact_recording.noise_strain, unit=-1).save(path)
    out = tmp_path / 'net.npz'
    assert main(['--bench', str(path), '--hidden', '4', '--iterations', '5',
                 '--save-data', str(tmp_path / 'data.npz'), '--output', str(out)]) == 0
    assert 'on 80 samples' in capsys.readouterr().out
    trained_on = OneHiddenLayerNetwork.load(out).metadata['trained_on']
    assert trained_on['source'] == 'bench' and trained_on['unit'] == -1
    assert trained_on['loads'] == 80 and trained_on['file'] == str(path)
    assert CalibrationData.load(tmp_path / 'data.npz').strain.shape == (80, 8)
    with pytest.raises(SystemExit):
        main(['--bench', str(path), '--generate', '10', '--output', str(out)])
    with pytest.raises(SystemExit):     # a unit's network never replaces the shipped one
        main(['--bench', str(path)])
    assert 'needs --output' in capsys.readouterr().err
    assert main(['--bench', str(tmp_path / 'absent.npz'), '--output', str(out)]) == 2
    assert 'absent.npz does not exist' in capsys.readouterr().err


def _rms(network, data, columns):
    return float(np.sqrt(np.mean((network.predict(data.strain)[:, columns]
                                  - data.theta[:, columns]) ** 2)))


def test_network_trained_on_a_units_bench_beats_the_nominal_one():
    """A small network trained on 1500 bench loads of unit 2 against the same network trained
    on as many samples of the beam model with the same noise, both judged on 200 held-out
    bench loads of unit 2 (the training plan's domain, F_z 1-25 N, 100 readings each).

    Why unit 2: its F_z sensitivity is 3.9 % above nominal (eq. 4.45 on its bench: 0.65 N RMS),
    which the bench must teach; unit 3's is within 0.5 % (eq. 4.45: 0.19 N, mostly noise), so
    there F_z cannot show what the bench adds (it shows in d_x, 1.2 mm against 5.9 mm). The
    floor: a linear map of the held-out strains fitted to the truth gets 0.13 N.

    Measured here (12 hidden units, 600 iterations, F_z weight 10, network seeds 0-2): bench
    network 0.15-0.17 N, nominal 0.57-0.63 N; locations 2.6-2.8 mm RMS against 4.0-4.4 mm
    (other sizes and 300 iterations: bench 0.15-0.23 N). Bounds: F_z under 0.3 N and under
    half the nominal network's; locations under 0.75 of the nominal network's. A network that
    does not learn the unit fails them, and so does the equal-weight loss (F_z 0.40-0.76 N
    with seeds 0-2). The conversion and the tare are pinned by the tests above (a convention
    error common to the training and held-out benches would not show here).
    """
    beam = BEAM
    unit = GaugeUnit.numbered(beam, 2)
    training = bench_training_data(record(
        DESCRIPTION, unit, training_plan(1500, np.random.default_rng(21), beam, unloaded=10),
        samples_per_load=25, seed=21))
    held_out = bench_training_data(record(
        DESCRIPTION, unit, training_plan(200, np.random.default_rng(22), beam, unloaded=10),
        samples_per_load=100, seed=22))
    weights = force_z_weights(BENCH_FZ_WEIGHT)
    bench_network, _ = train(training, hidden_units=12, max_iterations=600,
                             output_weights=weights)
    nominal = generate_calibration_data(1500, training.strain_sigma, seed=23)
    nominal_network, _ = train(nominal, hidden_units=12, max_iterations=600,
                               output_weights=weights)
    fz = [_rms(net, held_out, 2) for net in (bench_network, nominal_network)]
    location = [_rms(net, held_out, slice(3, 7)) for net in (bench_network, nominal_network)]
    assert fz[0] < 0.3 and fz[0] < 0.5 * fz[1], fz
    assert location[0] < 0.75 * location[1], location
