"""Benchmark of the contact estimator on simulator data with ground truth (printed only).

Run: (after make setup) .venv/bin/python \
     bench/bench_estimation.py [--quick]

Simulator path (the figures that count). Each scenario is built with gripper_sim.scenario
(ObjectSpec/Scenario) and run in gripper_sim.simulator.Simulator with its default sensor model
(noise, zero drift, slow release, A/D) at default noise and 3x noise; the strains the node sees
are gripper_driver.calibration.Calibration(...).apply(sample).strain. Per scenario: 0.5 s with
no object (the estimator tares after 0.4 s), then the object is put between the fingers at an
opening that gives the wanted holding force (the self-locking screw holds it at 0 V; closing
at a small voltage would take seconds through the 10 N friction dead zone), and 1.2 s of
grasp. The node's outputs (ContactEstimator.update on every 500 Hz sample, the estimator
configured with the simulator's noise) are scored from 0.7 s after contact, every 10th sample.

Scenario set: proper grasps (a grid of holding forces 1.5-24 N x contact points across both
faces, no tangential force), tilted grasps (tangential force proportional to F_z, or constant),
edge contacts (1.5 mm from an edge) and one-finger contacts (bolted object off centre).

Imperfect units (``--units N``, default 20): the same scenario set on N seeded simulated units
(gripper_sim.gauges.GaugeUnit.numbered: gauge placement and angles, gauge-factor spread,
the 45-degree gauges' Poisson pickup, transverse sensitivity, zero offsets, a contact patch)
at the report era's 0.8 uE noise, the estimator on its nominal model and tared once with the
fingers open: what an uncalibrated real gripper would give.

Cross-check: the forward model + white gaussian noise (no simulator), as before.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numpy as np

from gripper_description.description import GripperDescription
from gripper_driver.calibration import Calibration
from gripper_estimation.beam import BeamSections, finger2_force
from gripper_estimation.estimator import ContactEstimator, ContactEstimatorConfig
from gripper_estimation.grasp import FingerContactView, GraspClass, GraspConfig, classify_grasp
from gripper_estimation.inverse import ContactSolver, FaceExtent, full_inverse, model_strains
from gripper_estimation.neural import DEFAULT_MODEL_FILE, OneHiddenLayerNetwork, report_network
from gripper_estimation.train import sample_contacts
from gripper_sim.gauges import GaugeUnit
from gripper_sim.scenario import ObjectSpec, Scenario
from gripper_sim.sensors import SensorConfig
from gripper_sim.simulator import Simulator

BANDS_N = [(1.0, 3.0), (3.0, 7.0), (7.0, 15.0), (15.0, 25.0)]
FULL_SCALE_N = 25.0
METHODS = ('model', 'decoupled', 'nn')
RATE_HZ = 500.0
WIDTH_M = 0.03
STIFFNESS = 1.0e6
GOALS = ('goals: holding RMS <= 2 % of 25 N (0.5 N); location RMS <= 1 mm on proper grasps; '
         'grasp class >= 95 % over the scenario set; model update() >= 5 kHz per sample')
REPORT_NETWORK_NOTE = (
    'report network (eqs 5.52-5.54): NOT MAPPED to SI - its inputs are bench readings of an '
    'unrecoverable unit and no single gain makes it fit the beam model (best gain F_z RMS '
    '{rms:.1f} N on noiseless decoupled data); figures below are that best-gain fit, finger 1 '
    'only, for the record')


def scenario_set(quick: bool) -> list[tuple[str, float, ObjectSpec]]:
    """(kind, wanted holding force, object) for the whole set."""
    forces = [2.0, 5.0, 10.0, 20.0] if quick else [1.5, 2.5, 4.0, 6.0, 9.0, 12.0, 17.0, 23.0]
    points = [
        ((0.0, 0.0), (0.0, 0.0)),
        ((0.002, 0.006), (-0.002, -0.006)),
        ((-0.002, -0.009), (0.001, 0.008)),
        ((0.0025, 0.010), (0.0, -0.010)),
    ]
    if quick:
        points = points[:2]
    out = []
    for force in forces:
        for point in points:
            out.append(('proper', force, ObjectSpec(width_m=WIDTH_M, contact_offset_m=point)))
        out.append(('tilted', force, ObjectSpec(
            width_m=WIDTH_M, contact_offset_m=points[1], tangential_per_normal=(0.15, 0.25))))
        out.append(('tilted', force, ObjectSpec(
            width_m=WIDTH_M, contact_offset_m=points[0], tangential_force_n=(1.5, 1.5))))
        out.append(('edge', force, ObjectSpec(
            width_m=WIDTH_M, contact_offset_m=((0.0, 0.0135), (0.0, 0.0)))))
    for force in forces[:: 2 if not quick else 1]:
        out.append(('one finger', force, ObjectSpec(width_m=WIDTH_M, centre_offset_m=-0.001)))
    return out


def truth_class(face, grasp_config, truth) -> GraspClass:
    location = truth.location_m.copy()
    location[:, 1] -= face.centre_y_m
    views = tuple(
        FingerContactView(truth.in_contact[i], truth.force_n[i], location[i], True, True)
        for i in range(2)
    )
    return classify_grasp(views, face, grasp_config, truth.holding_force_n)[0]


def run_scenario(description, spec, force_n, sensor_config, estimators, seed, gauges=None):
    """Run one scenario on the gauges ``gauges`` (a GaugeUnit; None: the exact model); returns a
    list of (truth, {method: result}) for the scored outputs."""
    # Opening for the wanted force: F_i = k p_i, p_i = w/2 -+ c - x/2 (gripper_sim.scenario).
    if spec.centre_offset_m == 0.0:
        opening = spec.width_m - 2.0 * force_n / STIFFNESS
    else:  # finger 1 touches alone: p1 = force / k, p2 = p1 + 2c < 0
        opening = spec.width_m - 2.0 * spec.centre_offset_m - 2.0 * force_n / STIFFNESS
    sim = Simulator(description, Scenario('free', object=None, initial_opening_m=opening),
                    seed=seed, sensor_config=sensor_config, gauges=gauges)
    calibration = Calibration(description.potentiometer, description.bridge)
    dt = 1.0 / RATE_HZ
    scored = []
    total = int(1.7 * RATE_HZ)
    for k in range(total):
        if k == int(0.5 * RATE_HZ):
            sim.set_scenario(Scenario('grasp', object=spec, initial_opening_m=opening))
        sim.advance(0.0, dt)
        sample = calibration.apply(sim.sample())
        results = {m: e.update(sim.time_s, sample.strain, sample.opening_m)
                   for m, e in estimators.items()}
        if k == int(0.4 * RATE_HZ):
            for estimator in estimators.values():
                estimator.tare()
        if k >= int(1.2 * RATE_HZ) and k % 10 == 0:
            scored.append((sim.truth, results))
    return scored


def simulator_benchmark(description, quick: bool, network_ok: bool) -> None:
    """The exact gauge model (the estimator's own equations) at default and 3x noise."""
    methods = METHODS if network_ok else METHODS[:2]
    scenarios = scenario_set(quick)
    for factor in (1.0, 3.0):
        sensor_config = SensorConfig(strain_noise=SensorConfig().strain_noise * factor)
        config = ContactEstimatorConfig(strain_sigma=sensor_config.strain_noise)
        started = time.perf_counter()
        rows = scored_rows(description, scenarios, sensor_config, config, methods)
        print(f'=== simulator, exact gauge model, noise {factor:g}x '
              f'({sensor_config.strain_noise:.2g} strain/sample), {len(scenarios)} scenarios, '
              f'{len(rows)} scored outputs, {time.perf_counter() - started:.0f} s ===')
        print_scores(description, config, rows, methods)


def units_benchmark(description, units: int, quick: bool, network_ok: bool) -> None:
    """Seeded simulated units (gripper_sim.gauges: placement, gauge factors, Poisson pickup,
    transverse sensitivity, zero offsets, a contact patch) at the report era's noise, the
    estimator on its nominal model, tared once with the fingers open."""
    methods = METHODS if network_ok else METHODS[:2]
    scenarios = scenario_set(quick)
    sensor_config = SensorConfig.report_era()
    config = ContactEstimatorConfig(strain_sigma=sensor_config.strain_noise)
    started = time.perf_counter()
    rows = []
    for unit in range(units):
        gauges = GaugeUnit.numbered(description.beam, unit)
        rows += scored_rows(description, scenarios, sensor_config, config, methods, gauges)
    print(f'=== {units} simulated units, report-era noise ({sensor_config.strain_noise:.2g} '
          f'strain/sample), nominal model (not calibrated), {len(scenarios)} scenarios each, '
          f'{len(rows)} scored outputs, {time.perf_counter() - started:.0f} s ===')
    print_scores(description, config, rows, methods)
    print('(calibrated model and a network trained on calibration data: not yet; issue 14)\n')


def scored_rows(description, scenarios, sensor_config, config, methods, gauges=None) -> list:
    """(kind, truth, truth class, {method: result}) of every scored output of the set."""
    face = FaceExtent.from_params(description.beam)
    grasp_config = GraspConfig()
    rows = []
    for index, (kind, force, spec) in enumerate(scenarios):
        estimators = {m: ContactEstimator(replace(config, method=m), description)
                      for m in methods}
        for truth, results in run_scenario(description, spec, force, sensor_config, estimators,
                                           seed=index, gauges=gauges):
            rows.append((kind, truth, truth_class(face, grasp_config, truth), results))
    return rows


def print_scores(description, config, rows, methods) -> None:
    """Holding-force RMS, location RMS per force band, 2-sigma coverage and grasp class."""
    face = FaceExtent.from_params(description.beam)
    print(f'node config: filter_samples {config.filter_samples}, location_filter_samples '
          f'{config.location_filter_samples}, tangential prior sigma '
          f'{config.tangential_prior_sigma_n} N, significance k '
          f'{config.tangential_significance_k}')
    header = f'{"method":<10}{"hold RMS N":>11}{"% 25N":>7}'
    header += ''.join(f'{f"loc {lo:.0f}-{hi:.0f}N":>11}' for lo, hi in BANDS_N)
    header += f'{"in 2sd %":>9}{"class %":>8}  class % by kind'
    print(header + '   (goal: <= 2 %, <= 1 mm, >= 95 %)')
    for method in methods:
        hold_err, loc_err, band_of, within, correct, kinds = [], [], [], [], [], {}
        for kind, truth, expected, results in rows:
            result = results[method]
            ok = result.grasp == expected
            correct.append(ok)
            kinds.setdefault(kind, []).append(ok)
            if not all(truth.in_contact):
                continue
            hold_err.append(result.holding_force_n - truth.holding_force_n)
            if kind != 'proper':
                continue
            for i in range(2):
                finger = result.fingers[i]
                true_loc = truth.location_m[i] - (0.0, face.centre_y_m)
                error = finger.location_m - true_loc
                loc_err.append(float(error @ error))
                band_of.append(truth.holding_force_n)
                within.append(np.all(np.abs(error) <= 2.0 * finger.location_stddev_m))
        hold = math.sqrt(np.mean(np.square(hold_err)))
        loc_err, band_of = np.array(loc_err), np.array(band_of)
        line = f'{method:<10}{hold:>11.3f}{100 * hold / FULL_SCALE_N:>7.2f}'
        for lo, hi in BANDS_N:
            sel = (band_of >= lo) & (band_of < hi)
            value = math.sqrt(np.mean(loc_err[sel])) * 1e3 if np.any(sel) else math.nan
            line += f'{value:>8.2f} mm'
        line += f'{100 * np.mean(within):>9.1f}{100 * np.mean(correct):>8.1f}  '
        line += ', '.join(f'{k} {100 * np.mean(v):.0f}' for k, v in kinds.items())
        print(line)
    print('(in 2sd %: proper-grasp location components within 2 reported stddevs; '
          'decoupled/nn stddevs cover noise only)\n')


def grasp_classes(face, config, force1, loc_face, holding, location_ok, tangential_ok=True,
                  significant=None):
    out = []
    for k in range(len(holding)):
        forces = (force1[k], finger2_force(force1[k]))
        sig = None if significant is None else bool(significant[k])
        views = tuple(
            FingerContactView(
                True, forces[i], loc_face[k, i], bool(location_ok[k, i]), tangential_ok, sig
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


def beam_cross_check(description, network, quick: bool) -> None:
    """Forward model + gaussian noise at the node's windows (the old benchmark's path)."""
    sections = BeamSections.from_params(description.beam)
    face = FaceExtent.from_params(description.beam)
    config = ContactEstimatorConfig()
    grasp_config = GraspConfig()
    per_band = 150 if quick else 400
    rng = np.random.default_rng(2024)
    gain, gain_rms = fit_report_gain(sections, face, rng)
    print('=== cross-check: beam.gripper_strains + gaussian noise, no simulator ===')
    print(REPORT_NETWORK_NOTE.format(rms=gain_rms) + f' (gain {gain:.3g}/strain)')
    for factor in (1.0, 3.0):
        sigma = config.strain_sigma * factor
        sigma_loc = sigma / math.sqrt(config.location_filter_samples)
        solver = ContactSolver(sections, sigma, config.tangential_prior_sigma_n,  # per sample
                               config.tangential_significance_k)
        print(f'noise {factor:g}x: location/tangential on the {config.location_filter_samples}'
              f'-sample window (sigma {sigma_loc:.2g})')
        print(f'{"band N":<9}{"case":<11}{"method":<10}{"loc RMS mm":>11}{"F_t RMS N":>10}'
              f'{"class %":>8}')
        for band in BANDS_N:
            for case, p_tangential in (('proper', 0.0), ('tangential', 1.0)):
                theta = sample_contacts(rng, per_band, face, force_range_n=band,
                                        tangential_probability=p_tangential,
                                        tangential_max_n=3.0, face_fraction=0.6)
                strain = model_strains(sections, theta) + rng.normal(0.0, sigma_loc,
                                                                     (per_band, 8))
                truth_loc = to_face(theta, face)
                ones = np.ones((per_band, 2), bool)
                expected = grasp_classes(face, grasp_config, theta[:, :3], truth_loc,
                                         theta[:, 2], ones)
                sol = solver.solve(strain, 1.0 / config.location_filter_samples)
                th = np.stack(sol.theta, axis=-1)
                sd = np.stack(sol.stddev, axis=-1)
                ok = np.column_stack([sd[:, 3:5].max(1), sd[:, 5:7].max(1)]) \
                    <= config.location_max_stddev_m
                rows = {'model': (th, ok, True, sol.significant)}
                if network is not None:
                    rows['nn'] = (network.predict(strain), ones, True, None)
                rows['full inv'] = (full_inverse(sections, strain, sigma_loc, face).theta, ones,
                                    True, None)
                for method, (est, loc_ok, tangential, sig) in rows.items():
                    loc = to_face(est, face)
                    loc_rms = np.sqrt(np.nanmean(np.sum((loc - truth_loc) ** 2, -1))) * 1e3
                    ft_rms = np.sqrt(np.nanmean(np.sum((est[:, :2] - theta[:, :2]) ** 2, -1)))
                    classes = grasp_classes(face, grasp_config, est[:, :3], loc, theta[:, 2],
                                            loc_ok, tangential, sig)
                    print(f'{band[0]:>3.0f}-{band[1]:<4.0f} {case:<11}{method:<10}'
                          f'{loc_rms:>11.2f}{ft_rms:>10.2f}'
                          f'{100 * np.mean(classes == expected):>8.1f}')
                if case == 'proper':
                    out = report_network(gain * strain[:, :3])
                    x_mm = (out[:, 2] - 5.0) * face.width_m / 8.0 * 1e3
                    y_mm = (out[:, 1] - 5.0) * face.length_m / 8.0 * 1e3
                    loc_rms = np.sqrt(np.mean((x_mm - truth_loc[:, 0, 0] * 1e3) ** 2
                                              + (y_mm - truth_loc[:, 0, 1] * 1e3) ** 2))
                    print(f'{band[0]:>3.0f}-{band[1]:<4.0f} {case:<11}{"report":<10}'
                          f'{loc_rms:>11.2f}{"-":>10}{"-":>8}  (not mapped; best-gain fit)')
        print()


def throughput(description, network) -> None:
    sections = BeamSections.from_params(description.beam)
    face = FaceExtent.from_params(description.beam)
    rng = np.random.default_rng(5)
    print('=== throughput, one core (samples/s; goal: model update() >= 5000 /s) ===')
    theta = sample_contacts(rng, 20000, face, face_fraction=0.6, tangential_probability=0.0,
                            force_range_n=(3.0, 25.0))
    sigma = SensorConfig().strain_noise
    strain = model_strains(sections, theta) + rng.normal(0.0, sigma, (20000, 8))
    for method in METHODS:
        if method == 'nn' and network is None:
            continue
        estimator = ContactEstimator(ContactEstimatorConfig(method=method), description)
        count = 3000
        started = time.perf_counter()
        for k in range(count):
            estimator.update(0.002 * k, strain[k % 20], 0.03)
        rate = count / (time.perf_counter() - started)
        print(f'update(), both fingers, method {method:<10}: {rate:>10.0f} /s '
              f'({1e6 / rate:.0f} us)')
    config = ContactEstimatorConfig()
    solver = ContactSolver(sections, sigma, config.tangential_prior_sigma_n,
                           config.tangential_significance_k)
    one = strain[0].tolist()
    started = time.perf_counter()
    for _ in range(3000):
        solver.solve(one, 0.004)
    print(f'ContactSolver.solve, one sample           : '
          f'{3000 / (time.perf_counter() - started):>10.0f} /s')
    for name, call in (
        ('ContactSolver.solve batched (20000)', lambda: solver.solve(strain, 0.004)),
        ('full_inverse batched, + covariance', lambda: full_inverse(sections, strain, sigma,
                                                                   face)),
        ('network batched (20000)', (lambda: network.predict(strain)) if network else None),
        ('report network batched (20000)', lambda: report_network(strain[:, :3] * 1e7)),
    ):
        if call is None:
            continue
        started = time.perf_counter()
        call()
        print(f'{name:<41}: {20000 / (time.perf_counter() - started):>10.0f} /s')
    quiet = ContactEstimator(description=description)
    noise = rng.normal(0.0, sigma, (3000, 8))
    started = time.perf_counter()
    for k in range(3000):
        quiet.update(0.002 * k, noise[k], 0.04)
    print(f'update(), no contact                      : '
          f'{3000 / (time.perf_counter() - started):>10.0f} /s')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='smaller scenario grid')
    parser.add_argument('--units', type=int, default=20,
                        help='simulated units of the imperfect-gauge benchmark (default 20; 0: '
                             'skip it)')
    args = parser.parse_args()
    description = GripperDescription.default()
    try:
        network = OneHiddenLayerNetwork.load(DEFAULT_MODEL_FILE)
    except ValueError as error:
        print(f'trained network unavailable, skipped: {error}')
        network = None
    print(GOALS + '\n')
    print('report network: evaluated only in the beam cross-check (its own decoupled domain, '
          'finger 1, gauges 1-3); it cannot be mapped to SI, see there\n')
    simulator_benchmark(description, args.quick, network is not None)
    if args.units > 0:
        units_benchmark(description, args.units, args.quick, network is not None)
    beam_cross_check(description, network, args.quick)
    throughput(description, network)


if __name__ == '__main__':
    main()
