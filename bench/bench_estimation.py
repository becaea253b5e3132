"""Benchmark of the contact estimator on simulator data with ground truth (printed only).

Run: (after make setup) .venv/bin/python \
     bench/bench_estimation.py [--quick]

Simulator path (the figures that count). Each scenario is built with gripper_sim.scenario
(ObjectSpec/Scenario) and run in gripper_sim.simulator.Simulator with its default sensor model
(noise, zero drift, slow release, A/D) at default noise and 3x noise; the strains the node sees
are gripper_driver.calibration.Calibration(...).apply(sample).strain. Per scenario: 0.5 s with
no object and the fingers open (the estimator tares after 0.45 s on that evidence), then the
fingers are set at an object at the opening that gives the wanted holding force (the
self-locking screw holds it at 0 V; closing at a small voltage would take seconds through the
10 N friction dead zone), and 1.2 s of
grasp. The node's outputs (ContactEstimator.update on every 500 Hz sample, the estimator
configured with the simulator's noise) are scored from 0.7 s after contact, every 10th sample.

Scenario set: proper grasps (a grid of holding forces 1.5-24 N x contact points across both
faces, no tangential force), tilted grasps (tangential force proportional to F_z, or constant),
edge contacts (1.5 mm from an edge) and one-finger contacts (bolted object off centre).

Imperfect units (``--units N``, default 20; the figures that count): the same scenario set on
N seeded simulated units (gripper_sim.gauges.GaugeUnit.numbered: gauge placement and angles,
gauge-factor spread, the 45-degree gauges' Poisson pickup, transverse sensitivity, zero
offsets, a contact patch) at the report era's 0.8 uE noise (40-sample holding-force window),
each estimator tared once with the fingers open: (a) "nominal", the model method on the
report's coefficients, what an uncalibrated gripper gives; (b) "calibrated", the model method
on the unit's calibration file, fitted to a simulated Fig. 4 bench of 60 known loads
(gripper_sim.calibration_bench); (c) "nn bench", the network trained on 2000 bench loads of
the unit; (d) "decoupled", eqs 4.45 and 5.49-5.51.

Cross-check: the forward model + white gaussian noise (no simulator), as before.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import tempfile
import time
from dataclasses import replace

import numpy as np

from gripper_description.description import GripperDescription
from gripper_driver.calibration import Calibration
from gripper_estimation.beam import BeamSections, finger2_force
from gripper_estimation.estimator import ContactEstimator, ContactEstimatorConfig
from gripper_estimation.gauge_calibration import fit_sensitivity
from gripper_estimation.grasp import FingerContactView, GraspClass, GraspConfig, classify_grasp
from gripper_estimation.inverse import (
    ContactSolver,
    FaceExtent,
    full_inverse,
    model_strains,
    model_strains_and_jacobian,
    weighted_covariance,
)
from gripper_estimation.neural import DEFAULT_MODEL_FILE, OneHiddenLayerNetwork, report_network
from gripper_estimation.tare import TareConfig
from gripper_estimation.train import (
    BENCH_FZ_WEIGHT,
    bench_training_data,
    force_z_weights,
    sample_contacts,
    train,
)
from gripper_sim import calibration_bench
from gripper_sim.gauges import GaugeUnit
from gripper_sim.scenario import ObjectSpec, Scenario
from gripper_sim.sensors import SensorConfig
from gripper_sim.simulator import Simulator

PARTS = ('exact', 'units', 'bound', 'cross-check', 'throughput')
BANDS_N = [(1.0, 3.0), (3.0, 7.0), (7.0, 15.0), (15.0, 25.0)]
FULL_SCALE_N = 25.0
METHODS = ('model', 'decoupled', 'nn')
RATE_HZ = 500.0
WIDTH_M = 0.03
STIFFNESS = 1.0e6
# The holding-force window at the report era's noise (0.8 uE): 40 samples (80 ms) keep a
# finger's F_z noise at 0.27 N, so contact detection (5 sigma) starts at 1.4 N, not 2.7 N.
NOISY_FILTER_SAMPLES = 40
NETWORK_BENCH_LOADS = 2000  # the network's training bench per unit (25 readings each)
BENCH_LOADS = 60          # the calibration bench's loads per unit (gripper calibrate's default)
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
    # The fingers open and free first (the tare's evidence), then the object between them.
    open_m = description.stroke.max_opening_m - 0.005
    sim = Simulator(description, Scenario('free', object=None, initial_opening_m=open_m),
                    seed=seed, sensor_config=sensor_config, gauges=gauges)
    calibration = Calibration(description.potentiometer, description.bridge)
    dt = 1.0 / RATE_HZ
    scored = []
    total = int(1.7 * RATE_HZ)
    for k in range(total):
        if k == int(0.5 * RATE_HZ):
            sim.plant.reset(opening)  # the fingers set at the object (the screw holds them)
            sim.set_scenario(Scenario('grasp', object=spec, initial_opening_m=opening))
        sim.advance(0.0, dt)
        sample = calibration.apply(sim.sample())
        results = {m: e.update(sim.time_s, sample.strain, sample.opening_m)
                   for m, e in estimators.items()}
        if k == int(0.45 * RATE_HZ):
            for label, estimator in estimators.items():
                ok, reply = estimator.tare()
                if not ok:
                    raise RuntimeError(f'{label}: the tare with the fingers open was refused: '
                                       f'{reply}')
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
        configs = {m: replace(config, method=m) for m in methods}
        started = time.perf_counter()
        rows = scored_rows(description, scenarios, sensor_config, lambda _u, c=configs: c)
        print(f'=== simulator, exact gauge model, noise {factor:g}x '
              f'({sensor_config.strain_noise:.2g} strain/sample), {len(scenarios)} scenarios, '
              f'{len(rows)} scored outputs, {time.perf_counter() - started:.0f} s ===')
        print_scores(description, config, rows, list(configs))


def unit_configs(description, config, unit: GaugeUnit, number: int, folder: pathlib.Path,
                 bench_loads: int, train_network: bool) -> dict[str, ContactEstimatorConfig]:
    """The four estimators of one unit: (a) nominal model, (b) the model on this unit's
    calibration (a simulated Fig. 4 bench of ``bench_loads`` loads, gripper_sim.calibration_bench,
    fitted by gauge_calibration.fit_sensitivity), (c) the network trained on this unit's bench
    data, (d) the decoupled eqs 5.49-5.51."""
    rng = np.random.default_rng(1000 + number)
    recording = calibration_bench.record(description, unit,
                                         calibration_bench.bench_plan(bench_loads, rng),
                                         seed=number)
    sensitivity = fit_sensitivity(recording.forces_n, recording.locations_m, recording.strains,
                                  recording.noise_strain)
    calibration_file = folder / f'unit{number}_calibration.npz'
    sensitivity.save(calibration_file)
    configs = {
        'nominal': replace(config, method='model'),
        'calibrated': replace(config, method='model', calibration_file=calibration_file),
    }
    if train_network:
        configs['nn bench'] = replace(config, method='nn',
                                      model_file=bench_network(description, unit, number, folder))
    configs['decoupled'] = replace(config, method='decoupled')
    return configs


def bench_network(description, unit: GaugeUnit, number: int, folder: pathlib.Path):
    """Method "nn" for one unit: the network trained on that unit's bench recordings
    (gripper_sim.calibration_bench.training_plan, ``NETWORK_BENCH_LOADS`` loads over the whole
    face, 1-25 N, tangential on half; tared on its unloaded readings) by
    gripper_estimation.train with its bench defaults; returns the network file."""
    rng = np.random.default_rng(2000 + number)
    plan = calibration_bench.training_plan(NETWORK_BENCH_LOADS, rng, description.beam)
    recording = calibration_bench.record(description, unit, plan, samples_per_load=25,
                                         seed=5000 + number)
    network, _ = train(bench_training_data(recording), hidden_units=24,
                       output_weights=force_z_weights(BENCH_FZ_WEIGHT), seed=number)
    return network.save(folder / f'unit{number}_network.npz')


def units_benchmark(description, units: int, quick: bool, network_ok: bool) -> None:
    """Seeded simulated units (gripper_sim.gauges: placement, gauge factors, Poisson pickup,
    transverse sensitivity, zero offsets, a contact patch) at the report era's noise, each
    estimator tared once with the fingers open."""
    scenarios = scenario_set(quick)
    sensor_config = SensorConfig.report_era()
    config = ContactEstimatorConfig(strain_sigma=sensor_config.strain_noise,
                                    filter_samples=NOISY_FILTER_SAMPLES)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        def configs_of(number):
            unit = GaugeUnit.numbered(description.beam, number)
            return unit, unit_configs(description, config, unit, number, pathlib.Path(folder),
                                      BENCH_LOADS, network_ok)
        rows = scored_rows(description, scenarios, sensor_config, configs_of, units)
    labels = list(rows[0][3])
    print(f'=== {units} simulated units (gripper_sim.gauges), report-era noise '
          f'({sensor_config.strain_noise:.2g} strain/sample), {len(scenarios)} scenarios each, '
          f'{len(rows)} scored outputs, {time.perf_counter() - started:.0f} s; calibration: '
          f'{BENCH_LOADS} bench loads per unit ===')
    print_scores(description, config, rows, labels)


def information_bound(description, quick: bool) -> None:
    """The Cramer-Rao bound of the scenario set on the exact gauge model at the report era's
    noise over the location window: the smallest stddev any unbiased estimator can have,
    before model error, and the grasp class such an ideal estimator would give (its
    estimates drawn from N(truth, bound), the tangential force counted when its Mahalanobis
    distance from zero exceeds the estimator's significance k, the point location deciding
    the edges). F_y reaches the gauges only through eps_4 and eps_8 (F_y / A), and trades
    against d_y1 - d_y2 (SPEC §6), so its bound is wide; a load near a class threshold
    (an edge margin, the tilt limit) is then classified by chance. The set's mean of the
    ideal class is a ceiling for any estimator on these gauges: on proper and edge grasps
    the ideal estimator is told F_t = 0 (an oracle: the real one must test for it), one-finger
    cases are counted right."""
    sections = BeamSections.from_params(description.beam)
    face = FaceExtent.from_params(description.beam)
    config = ContactEstimatorConfig()
    grasp_config = GraspConfig()
    window = config.location_filter_samples
    tare_readings = TareConfig().window_samples
    noise = SensorConfig.report_era().strain_noise
    sigma = np.full(8, noise / math.sqrt(window))
    sigma_tared = np.full(8, noise * math.sqrt(1.0 / window + 1.0 / tare_readings))
    limit_fraction, limit_min_n = grasp_config.tangential_fraction, grasp_config.min_tangential_n
    rng = np.random.default_rng(7)
    draws = 4000
    print(f'=== Cramer-Rao bound, exact gauge model, report-era noise over the {window}-sample '
          'window (no model error, no zero error; F_t = 0 given on proper and edge grasps) ===')
    print(f'{"scenario":<42}{"|F_t| N":>8}{"limit N":>8}{"sd F_x":>7}{"sd F_y":>7}'
          f'{"sd d_x mm":>10}{"sd d_y mm":>10}{"ideal %":>8}{"tared %":>8}')
    ideal, ideal_tared = [], []
    for kind, force, spec in scenario_set(quick):
        if kind == 'one finger':
            ideal.append(1.0)
            ideal_tared.append(1.0)
            continue
        tangential = (np.multiply(spec.tangential_per_normal, force)
                      + np.asarray(spec.tangential_force_n))
        points = np.array(spec.contact_offset_m) + (0.0, face.centre_y_m)
        theta = np.array([*tangential, force, *points.reshape(-1)])
        _, jacobian = model_strains_and_jacobian(sections, theta)
        free = slice(0, 7) if kind == 'tilted' else slice(2, 7)  # F_t = 0 known: an oracle
        shares = []
        for strain_sigma in (sigma, sigma_tared):
            covariance = np.zeros((7, 7))
            covariance[free, free] = weighted_covariance(jacobian[:, free], strain_sigma)
            shares.append(ideal_class_share(face, grasp_config, theta, covariance,
                                            config.tangential_significance_k, rng, draws))
            if strain_sigma is sigma:
                sd = np.sqrt(np.diag(covariance))
        ideal.append(shares[0])
        ideal_tared.append(shares[1])
        limit = max(limit_fraction * force, limit_min_n)
        label = f'{kind} {force:g} N at {spec.contact_offset_m[0]}'
        print(f'{label:<42}{math.hypot(*tangential):>8.2f}{limit:>8.2f}{sd[0]:>7.2f}'
              f'{sd[1]:>7.2f}{1e3 * sd[3]:>10.2f}{1e3 * sd[4]:>10.2f}{100 * shares[0]:>8.1f}'
              f'{100 * shares[1]:>8.1f}')
    print(f'ideal class over the set: {100 * np.mean(ideal):.1f} % on the window alone, '
          f'{100 * np.mean(ideal_tared):.1f} % with the zero of a {tare_readings}-reading tare '
          "(\"tared\"; the benchmark's estimators are tared so): the ceiling of the units' "
          'class figure on these gauges at this noise, before model error')
    print()


def ideal_class_share(face, grasp_config, theta, covariance, significance_k, rng,
                      draws: int) -> float:
    """The share of draws from N(theta, covariance) whose grasp class is the truth's."""
    truth = grasp_classes(face, grasp_config, theta[None, :3], to_face(theta[None], face),
                          theta[None, 2], np.ones((1, 2), bool))[0]
    estimates = rng.multivariate_normal(theta, covariance, size=draws, method='eigh')
    tangential_inverse = np.linalg.pinv(covariance[:2, :2])
    distance = np.sqrt(np.einsum('ni,ij,nj->n', estimates[:, :2], tangential_inverse,
                                 estimates[:, :2]))
    classes = grasp_classes(face, grasp_config, estimates[:, :3], to_face(estimates, face),
                            estimates[:, 2], np.ones((draws, 2), bool),
                            significant=distance > significance_k)
    return float(np.mean(classes == truth))


def scored_rows(description, scenarios, sensor_config, configs_of, units: int = 0) -> list:
    """(kind, truth, truth class, {label: result}) of every scored output of the set, on the
    exact model (``units`` 0: ``configs_of(None)`` gives the configurations) or on units
    0 .. units-1 (``configs_of(n)`` gives (gauge unit, configurations))."""
    face = FaceExtent.from_params(description.beam)
    grasp_config = GraspConfig()
    rows = []
    for number in range(units) if units else (None,):
        gauges, configs = (None, configs_of(None)) if number is None else configs_of(number)
        for index, (kind, force, spec) in enumerate(scenarios):
            estimators = {label: ContactEstimator(c, description) for label, c in configs.items()}
            seed = index if number is None else 10_000 * (number + 1) + index
            for truth, results in run_scenario(description, spec, force, sensor_config,
                                               estimators, seed=seed, gauges=gauges):
                rows.append((kind, truth, truth_class(face, grasp_config, truth), results))
    return rows


def print_scores(description, config, rows, labels) -> None:
    """Holding-force RMS, location RMS per force band (proper grasps), tangential-force RMS
    (tilted), the 2-sigma coverage of the location and holding force, and the grasp class."""
    face = FaceExtent.from_params(description.beam)
    print(f'node config: filter_samples {config.filter_samples}, location_filter_samples '
          f'{config.location_filter_samples}, tangential prior sigma '
          f'{config.tangential_prior_sigma_n} N, significance k '
          f'{config.tangential_significance_k}')
    header = f'{"estimator":<11}{"hold RMS N":>11}{"% 25N":>7}'
    header += ''.join(f'{f"loc {lo:.0f}-{hi:.0f}N":>11}' for lo, hi in BANDS_N)
    header += f'{"F_t RMS N":>10}{"loc 2sd":>8}{"F_z 2sd":>8}{"class %":>8}  class % by kind'
    print(header + '   (goal: <= 2 %, <= 1 mm above 3 N, 2sd 90-98 %, class >= 95 %)')
    for label in labels:
        hold_err, hold_in, loc_err, band_of, within, tangential_err = [], [], [], [], [], []
        correct, kinds = [], {}
        for kind, truth, expected, results in rows:
            result = results[label]
            ok = result.grasp == expected
            correct.append(ok)
            kinds.setdefault(kind, []).append(ok)
            if not all(truth.in_contact):
                continue
            error_n = result.holding_force_n - truth.holding_force_n
            hold_err.append(error_n)
            hold_in.append(abs(error_n) <= 2.0 * result.holding_force_stddev_n)
            if kind == 'tilted':
                estimated = result.fingers[0].force_n[:2]
                tangential_err.append(float(np.sum((estimated - truth.force_n[0][:2]) ** 2)))
            if kind != 'proper':
                continue
            for i in range(2):
                finger = result.fingers[i]
                true_loc = truth.location_m[i] - (0.0, face.centre_y_m)
                error = finger.location_m - true_loc
                loc_err.append(float(error @ error))
                band_of.append(truth.holding_force_n)
                within.extend(np.abs(error) <= 2.0 * finger.location_stddev_m)
        hold = math.sqrt(np.mean(np.square(hold_err)))
        loc_err, band_of = np.array(loc_err), np.array(band_of)
        line = f'{label:<11}{hold:>11.3f}{100 * hold / FULL_SCALE_N:>7.2f}'
        for lo, hi in BANDS_N:
            sel = (band_of >= lo) & (band_of < hi)
            value = math.sqrt(np.mean(loc_err[sel])) * 1e3 if np.any(sel) else math.nan
            line += f'{value:>8.2f} mm'
        line += f'{math.sqrt(np.mean(tangential_err)):>10.3f}'
        line += f'{100 * np.mean(within):>8.1f}{100 * np.mean(hold_in):>8.1f}'
        line += f'{100 * np.mean(correct):>8.1f}  '
        line += ', '.join(f'{k} {100 * np.mean(v):.0f}' for k, v in kinds.items())
        print(line)
    print('(F_t: finger 1\'s tangential force on tilted grasps, 0 for estimators that assume '
          'none; 2sd: components within 2 reported stddevs - location on proper grasps, '
          'holding force on all; decoupled/nn stddevs cover noise only)\n')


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
    parser.add_argument('--parts', default=','.join(PARTS),
                        help=f'comma-separated parts to run, of {",".join(PARTS)} (default all)')
    args = parser.parse_args()
    parts = set(args.parts.split(','))
    if not parts <= set(PARTS):
        parser.error(f'--parts: unknown {",".join(sorted(parts - set(PARTS)))}')
    description = GripperDescription.default()
    try:
        network = OneHiddenLayerNetwork.load(DEFAULT_MODEL_FILE)
    except ValueError as error:
        print(f'trained network unavailable, skipped: {error}')
        network = None
    print(GOALS + '\n')
    print('report network: evaluated only in the beam cross-check (its own decoupled domain, '
          'finger 1, gauges 1-3); it cannot be mapped to SI, see there\n')
    if 'exact' in parts:
        simulator_benchmark(description, args.quick, network is not None)
    if 'units' in parts and args.units > 0:
        units_benchmark(description, args.units, args.quick, network is not None)
    if 'bound' in parts:
        information_bound(description, args.quick)
    if 'cross-check' in parts:
        beam_cross_check(description, network, args.quick)
    if 'throughput' in parts:
        throughput(description, network)


if __name__ == '__main__':
    main()
