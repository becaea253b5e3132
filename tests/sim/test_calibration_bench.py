"""The simulated calibration bench and `gripper calibrate`: known loads on an imperfect unit,
fitted into a sensitivity that predicts that unit better than the report's constants."""
from __future__ import annotations

import numpy as np
import pytest

from gripper_bringup.cli import run_calibrate
from gripper_description.description import GripperDescription
from gripper_estimation.gauge_calibration import GaugeSensitivity
from gripper_sim.calibration_bench import (
    UNLOADED,
    bench_plan,
    face_offsets_m,
    main,
    record,
    training_plan,
)
from gripper_sim.gauges import GaugeUnit

DESCRIPTION = GripperDescription.default()


def test_bench_recording_calibrates_the_unit(tmp_path, capsys):
    unit = GaugeUnit.numbered(DESCRIPTION.beam, 3)
    plan = bench_plan(40, np.random.default_rng(0))
    recording = record(DESCRIPTION, unit, plan, samples_per_load=40)
    path = tmp_path / 'bench.npz'
    recording.save(path)
    assert run_calibrate(str(path), str(tmp_path / 'cal.npz')) == 0
    printed = capsys.readouterr().out
    assert 'gauge 8:' in printed and 'written:' in printed
    fitted = GaugeSensitivity.load(tmp_path / 'cal.npz')
    # New loads, noiseless: the fitted unit against the report's constants.
    forces = np.array([[[0.3, 0.5, 15.0], [0.3, -0.5, 15.0]]] * 5)
    locations = np.array([[[1e-3, 0.022], [-1e-3, 0.028]]] * 5)
    truth = np.array([unit.strains(f, loc) for f, loc in zip(forces, locations, strict=True)])
    fitted_error = np.abs(fitted.strains(forces, locations) - truth).max()
    nominal_error = np.abs(GaugeSensitivity.nominal(DESCRIPTION.beam).strains(forces, locations)
                           - truth).max()
    assert fitted_error < 0.25 * nominal_error, (fitted_error, nominal_error)


def test_calibrate_refuses_a_recording_it_cannot_use(tmp_path, capsys):
    path = tmp_path / 'few.npz'
    np.savez(path, forces_n=np.zeros((3, 2, 3)), locations_m=np.zeros((3, 2, 2)),
             strains=np.zeros((3, 8)), noise_strain=1e-7)
    assert run_calibrate(str(path), str(tmp_path / 'cal.npz')) == 1
    assert 'calibration refused: 3 recordings' in capsys.readouterr().err


def test_default_plan_is_unchanged():
    """The calibration plan draws as it did before its options (values pinned from then)."""
    plan = bench_plan(200, np.random.default_rng(7))
    first, last = plan[0], plan[199]
    assert first.force_z_n == pytest.approx(10.303491983135734, abs=1e-12)
    assert first.tangential_n == pytest.approx((0.7471068907925238, -0.9894693908688506))
    assert first.offsets_m[1] == pytest.approx((0.001654114141471161, -0.00439668496015053))
    assert last.force_z_n == pytest.approx(19.645901076314164, abs=1e-12)
    assert last.offsets_m[0] == pytest.approx((0.0010385557484293888, -0.0005708138599072434))
    # Unloaded readings draw nothing: the loads after them are the same loads.
    assert bench_plan(200, np.random.default_rng(7), unloaded=3) == [UNLOADED] * 3 + plan


def test_training_plan_covers_what_the_estimator_meets():
    beam = DESCRIPTION.beam
    plan = training_plan(2000, np.random.default_rng(1), beam)
    assert plan[:20] == [UNLOADED] * 20
    loads = plan[20:]
    fz = np.array([load.force_z_n for load in loads])
    tangential = np.array([load.tangential_n for load in loads])
    offsets = np.array([load.offsets_m for load in loads])          # (n, 2, 2)
    assert 1.0 <= fz.min() < 1.5 and 24.5 < fz.max() <= 25.0
    assert 2.9 < np.abs(tangential).max() <= 3.0
    assert 0.45 < np.mean(np.any(tangential != 0.0, axis=1)) < 0.55
    half = np.array([0.5 * beam.face_width_m, 0.5 * beam.face_length_m])
    assert np.all(np.abs(offsets) <= half)
    assert np.all(np.abs(offsets).max(axis=(0, 1)) > 0.97 * half)   # the whole face
    assert face_offsets_m(beam, 0.5) == pytest.approx(tuple(0.5 * half))
    with pytest.raises(ValueError, match='face_fraction'):
        training_plan(5, np.random.default_rng(1), beam, face_fraction=1.5)
    with pytest.raises(ValueError, match='force_range_n'):
        bench_plan(5, np.random.default_rng(1), force_range_n=(0.0, 5.0))


def test_unloaded_reading_is_the_units_zero():
    unit = GaugeUnit.numbered(DESCRIPTION.beam, 3)
    recording = record(DESCRIPTION, unit, [UNLOADED] * 4, samples_per_load=50)
    assert np.all(recording.forces_n == 0.0)
    zero = recording.strains.mean(axis=0)
    assert np.abs(zero - unit.zero_offset).max() < 4 * recording.noise_strain / 2.0


def test_cli_records_a_training_plan(tmp_path, capsys):
    out = tmp_path / 'train.npz'
    main(['--unit', '2', '--plan', 'training', '--loads', '6', '--unloaded', '2', '--samples',
          '2', '--force-range', '5', '6', '--face-fraction', '0.5', '--out', str(out)])
    assert '8 loads on unit 2' in capsys.readouterr().out
    with np.load(out) as data:
        assert int(data['unit']) == 2
        forces, locations = data['forces_n'], data['locations_m']
    assert np.all(forces[:2] == 0.0)
    assert np.all((forces[2:, :, 2] >= 5.0) & (forces[2:, :, 2] <= 6.0))
    centre = DESCRIPTION.beam.face_centre_y_m
    assert np.abs(locations[2:, :, 1] - centre).max() <= 0.25 * DESCRIPTION.beam.face_length_m
    with pytest.raises(SystemExit):
        main(['--unit', '2', '--tangential-probability', '2', '--out', str(out)])
