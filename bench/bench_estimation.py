"""Benchmark of the contact estimator: accuracy per force band, throughput (printed only).

Run: PYTHONPATH=gripper_driver:gripper_estimation:gripper_sim .venv/bin/python \
     bench/bench_estimation.py

Data: the forward model (beam.gripper_strains, the same function the simulator uses) plus white
gaussian gauge noise at the simulator's default level (gripper_sim.sensors.SensorConfig.strain_noise
when importable) and at 3x. Static contacts: the node's output is the estimate on the strains
averaged over the estimator's filter window (ContactEstimatorConfig.filter_samples), so "node"
rows use sigma / sqrt(window); "1 sample" rows are unfiltered.
"""

from __future__ import annotations

import math
import time

import numpy as np

from gripper_driver.description import GripperDescription
from gripper_estimation.beam import BeamSections, finger2_force
from gripper_estimation.estimator import ContactEstimator, ContactEstimatorConfig
from gripper_estimation.grasp import FingerContactView, GraspClass, GraspConfig, classify_grasp
from gripper_estimation.inverse import FaceExtent, full_inverse, model_strains
from gripper_estimation.neural import DEFAULT_MODEL_FILE, OneHiddenLayerNetwork, report_network
from gripper_estimation.single_finger import decoupled_estimates
from gripper_estimation.train import sample_contacts

try:
    from gripper_sim.sensors import SensorConfig

    SIM_SIGMA, SIGMA_SOURCE = (
        SensorConfig().strain_noise,
        'gripper_sim.sensors.SensorConfig default',
    )
except Exception:  # noqa: BLE001 - the benchmark runs without the simulator too
    SIM_SIGMA, SIGMA_SOURCE = 0.2e-6, 'assumed (gripper_sim not importable)'

BANDS_N = [(1.0, 3.0), (3.0, 7.0), (7.0, 15.0), (15.0, 25.0)]
PER_BAND = 400
FULL_SCALE_N = 25.0


def grasp_classes(face, config, force1, loc_face, holding, location_ok, tangential_ok=True):
    out = []
    for k in range(len(holding)):
        forces = (force1[k], finger2_force(force1[k]))
        views = tuple(
            FingerContactView(
                True, forces[i], loc_face[k, i], bool(location_ok[k, i]), tangential_ok
            )
            for i in range(2)
        )
        out.append(classify_grasp(views, face, config, float(holding[k]))[0])
    return np.array(out)


def to_face(theta, face):
    loc = np.stack([theta[:, 3:5], theta[:, 5:7]], axis=1).copy()
    loc[..., 1] -= face.centre_y_m
    return loc


def fit_report_gain(sections, face, rng):
    """Bench units per SI strain: the gain that minimises the report network's F_z error."""
    theta = sample_contacts(rng, 2000, face, tangential_probability=0.0)
    strain = model_strains(sections, theta)
    gains = np.logspace(5, 8, 301)
    errors = [
        np.sqrt(np.mean((report_network(g * strain[:, :3])[:, 0] - theta[:, 2]) ** 2))
        for g in gains
    ]
    return gains[int(np.argmin(errors))], float(np.min(errors))


def main() -> None:
    description = GripperDescription.default()
    sections = BeamSections.from_params(description.beam)
    face = FaceExtent.from_params(description.beam)
    config = ContactEstimatorConfig()
    grasp_config = GraspConfig()
    network = OneHiddenLayerNetwork.load(DEFAULT_MODEL_FILE)
    window = config.filter_samples
    rng = np.random.default_rng(2024)
    print(
        f'data: beam.gripper_strains + gaussian noise; sigma {SIM_SIGMA:.2g} strain/sample '
        f'({SIGMA_SOURCE}); node output = {window}-sample average'
    )
    print(
        'goals: holding RMS <= 2 % of 25 N (0.5 N); location RMS <= 1 mm on proper grasps; '
        'grasp class >= 95 %; model inverse >= 1 kHz\n'
    )
    gain, gain_rms = fit_report_gain(sections, face, rng)
    print(
        f'report network (eqs 5.52-5.54): SI strain -> bench units by the best single gain '
        f'{gain:.3g}/strain (F_z RMS {gain_rms:.2f} N on noiseless decoupled data), force unit N, '
        'positions 1-9 = face edge to edge (x: d_x / (w/8) + 5, y: (d_y - centre) / (L/8) + 5)\n'
    )
    for noise_factor in (1.0, 3.0):
        for label, sigma in (
            ('1 sample', SIM_SIGMA * noise_factor),
            ('node', SIM_SIGMA * noise_factor / math.sqrt(window)),
        ):
            print(f'=== noise {noise_factor:g}x, {label}: sigma {sigma:.2g} ===')
            print(
                f'{"band N":<9}{"case":<11}{"method":<10}{"F_z RMS N":>10}{"% 25N":>7}'
                f'{"loc RMS mm":>11}{"F_t RMS N":>10}{"class %":>8}'
            )
            for band in BANDS_N:
                for case, p_tangential in (('proper', 0.0), ('tangential', 1.0)):
                    theta = sample_contacts(
                        rng,
                        PER_BAND,
                        face,
                        force_range_n=band,
                        tangential_probability=p_tangential,
                        tangential_max_n=3.0,
                        face_fraction=0.6,
                    )
                    strain = model_strains(sections, theta) + rng.normal(0.0, sigma, (PER_BAND, 8))
                    truth_loc = to_face(theta, face)
                    truth_class = grasp_classes(
                        face,
                        grasp_config,
                        theta[:, :3],
                        truth_loc,
                        theta[:, 2],
                        np.ones((PER_BAND, 2), bool),
                    )
                    rows = {}
                    est = full_inverse(sections, strain, sigma, face)
                    sd = est.stddev
                    ok = (
                        np.column_stack([sd[:, 3:5].max(1), sd[:, 5:7].max(1)])
                        <= config.location_max_stddev_m
                    )
                    rows['model'] = (est.theta, ok, True)
                    nn_theta = network.predict(strain)
                    rows['nn'] = (nn_theta, np.ones((PER_BAND, 2), bool), True)
                    dec = [decoupled_estimates(sections, s, sigma) for s in strain]
                    dec_theta = np.array(
                        [
                            [0, 0, 0.5 * (a.force_z_n + b.force_z_n), *a.location_m, *b.location_m]
                            for a, b in dec
                        ]
                    )
                    rows['decoupled'] = (dec_theta, np.ones((PER_BAND, 2), bool), False)
                    for method, (th, loc_ok, tangential) in rows.items():
                        fz_rms = np.sqrt(np.nanmean((th[:, 2] - theta[:, 2]) ** 2))
                        loc = to_face(th, face)
                        loc_rms = np.sqrt(np.nanmean(np.sum((loc - truth_loc) ** 2, axis=-1))) * 1e3
                        ft_rms = np.sqrt(np.nanmean(np.sum((th[:, :2] - theta[:, :2]) ** 2, -1)))
                        classes = grasp_classes(
                            face, grasp_config, th[:, :3], loc, th[:, 2], loc_ok, tangential
                        )
                        accuracy = 100.0 * np.mean(classes == truth_class)
                        print(
                            f'{band[0]:>3.0f}-{band[1]:<4.0f} {case:<11}{method:<10}{fz_rms:>10.3f}'
                            f'{100 * fz_rms / FULL_SCALE_N:>7.2f}{loc_rms:>11.2f}{ft_rms:>10.2f}'
                            f'{accuracy:>8.1f}'
                        )
                    if case == 'proper':
                        out = report_network(gain * strain[:, :3])
                        fz_rms = np.sqrt(np.mean((out[:, 0] - theta[:, 2]) ** 2))
                        x_mm = (out[:, 2] - 5.0) * face.width_m / 8.0 * 1e3
                        y_mm = (out[:, 1] - 5.0) * face.length_m / 8.0 * 1e3
                        loc_rms = np.sqrt(
                            np.mean(
                                (x_mm - truth_loc[:, 0, 0] * 1e3) ** 2
                                + (y_mm - truth_loc[:, 0, 1] * 1e3) ** 2
                            )
                        )
                        print(
                            f'{band[0]:>3.0f}-{band[1]:<4.0f} {case:<11}{"report":<10}'
                            f'{fz_rms:>10.3f}'
                            f'{100 * fz_rms / FULL_SCALE_N:>7.2f}{loc_rms:>11.2f}{"-":>10}{"-":>8}'
                            '  (finger 1 only)'
                        )
            print()
    throughput(sections, face, network, rng)


def throughput(sections, face, network, rng) -> None:
    print('=== throughput, one core (samples/s) ===')
    theta = sample_contacts(rng, 20000, face)
    strain = model_strains(sections, theta) + rng.normal(0.0, SIM_SIGMA, theta.shape[:1] + (8,))
    for method in ('model', 'decoupled', 'nn'):
        estimator = ContactEstimator(ContactEstimatorConfig(method=method))
        count = 3000
        started = time.perf_counter()
        for k in range(count):
            estimator.update(0.002 * k, strain[k % 50], 0.04)
        rate = count / (time.perf_counter() - started)
        print(
            f'ContactEstimator.update, method {method:<10}: {rate:>9.0f} /s  ({1e6 / rate:.0f} us)'
        )
    started = time.perf_counter()
    full_inverse(sections, strain, SIM_SIGMA, face)
    print(
        f'full_inverse batched (20000)           : '
        f'{20000 / (time.perf_counter() - started):>9.0f} /s'
    )
    started = time.perf_counter()
    network.predict(strain)
    print(
        f'network batched (20000)                : '
        f'{20000 / (time.perf_counter() - started):>9.0f} /s'
    )
    started = time.perf_counter()
    report_network(strain[:, :3] * 1e7)
    print(
        f'report network batched (20000)         : '
        f'{20000 / (time.perf_counter() - started):>9.0f} /s'
    )
    no_contact = ContactEstimator()
    quiet = rng.normal(0.0, SIM_SIGMA, (3000, 8))
    started = time.perf_counter()
    for k in range(3000):
        no_contact.update(0.002 * k, quiet[k], 0.04)
    rate = 3000 / (time.perf_counter() - started)
    print(f'ContactEstimator.update, no contact      : {rate:>9.0f} /s')


if __name__ == '__main__':
    GraspClass  # noqa: B018 - re-exported for readers of the table
    main()
