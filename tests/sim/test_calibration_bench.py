"""The simulated calibration bench and `gripper calibrate`: known loads on an imperfect unit,
fitted into a sensitivity that predicts that unit better than the report's constants."""
from __future__ import annotations

import numpy as np

from gripper_bringup.cli import run_calibrate
from gripper_description.description import GripperDescription
from gripper_estimation.gauge_calibration import GaugeSensitivity
from gripper_sim.calibration_bench import bench_plan, record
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
