"""Calibration data sets and the command line that trains the contact network.

ROS-free. A data set is an .npz of strains with ground truth, both fingers in contact:
``strain`` (N, 8), ``theta`` (N, 7) in the order of :data:`inverse.PARAMETER_NAMES`
(F_x, F_y, F_z in finger 1's frame, then d_x, d_y of each finger), ``strain_sigma`` and a
JSON ``metadata`` string. Hardware or simulator data in that layout trains the same way;
:func:`generate_calibration_data` makes one from the forward model (beam.gripper_strains)
plus gaussian gauge noise.

A calibration-bench recording of one unit (gripper_sim.calibration_bench, or a real bench in
its layout) trains the network on that unit instead of on the beam model:
:func:`bench_training_data` turns it into a data set (tare and conventions there).

Usage: ``python -m gripper_estimation.train --generate 20000 --output model.npz``,
``python -m gripper_estimation.train --data calib.npz --output model.npz`` or
``python -m gripper_estimation.train --bench unit3_training.npz --output unit3_nn.npz``
(a bench recorded with ``python -m gripper_sim.calibration_bench --plan training ...``).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time
from dataclasses import dataclass

import numpy as np

from gripper_description.description import GripperDescription
from gripper_estimation.beam import BeamSections, finger2_force
from gripper_estimation.gauge_calibration import CalibrationRefused, fit_sensitivity
from gripper_estimation.inverse import (
    PARAMETER_NAMES,
    FaceExtent,
    contacts_to_parameters,
    model_strains,
)
from gripper_estimation.neural import (
    DEFAULT_MODEL_FILE,
    ModelFileError,
    fit_network,
    read_npz,
    write_npz,
)

# Default training noise: the simulator's 0.2 microstrain per sample averaged over the
# estimator's 10-sample filter window.
DEFAULT_TRAINING_SIGMA = 0.2e-6 / np.sqrt(10.0)


@dataclass
class CalibrationData:
    strain: np.ndarray
    theta: np.ndarray
    strain_sigma: float
    metadata: dict

    def save(self, path: str | pathlib.Path) -> pathlib.Path:
        path = pathlib.Path(path)
        write_npz(path, strain=self.strain, theta=self.theta,
                  strain_sigma=np.array(self.strain_sigma),
                  metadata=np.array(json.dumps(self.metadata)))
        return path

    @classmethod
    def load(cls, path: str | pathlib.Path) -> CalibrationData:
        path = pathlib.Path(path)
        data = read_npz(path, 'calibration data file')
        try:
            result = cls(data['strain'], data['theta'], float(data['strain_sigma']),
                         json.loads(str(data['metadata'])))
        except (KeyError, ValueError) as error:
            raise ModelFileError(f'calibration data file {path} is unreadable: {error}') from error
        if (
            result.strain.ndim != 2
            or result.strain.shape[1] != 8
            or result.theta.shape != (result.strain.shape[0], len(PARAMETER_NAMES))
        ):
            raise ModelFileError(
                f'calibration data file {path}: strain must be (N, 8) and '
                f'theta (N, {len(PARAMETER_NAMES)})'
            )
        return result


def sample_contacts(
    rng: np.random.Generator,
    count: int,
    face: FaceExtent,
    force_range_n: tuple[float, float] = (1.0, 25.0),
    tangential_max_n: float = 3.0,
    tangential_probability: float = 0.5,
    face_fraction: float = 1.0,
) -> np.ndarray:
    """Random theta (count, 7): F_z uniform, contacts uniform over ``face_fraction`` of each face,
    and with ``tangential_probability`` a tangential force uniform in +-tangential_max_n."""
    fz = rng.uniform(*force_range_n, count)
    tangential = rng.uniform(-tangential_max_n, tangential_max_n, (count, 2))
    tangential *= (rng.random(count) < tangential_probability)[:, None]
    half_x, half_y = 0.5 * face_fraction * face.width_m, 0.5 * face_fraction * face.length_m
    locations = [rng.uniform(-half_x, half_x, (count,)) for _ in range(2)]
    heights = [face.centre_y_m + rng.uniform(-half_y, half_y, (count,)) for _ in range(2)]
    return np.column_stack([tangential, fz, locations[0], heights[0], locations[1], heights[1]])


def generate_calibration_data(
    count: int,
    strain_sigma: float,
    seed: int = 0,
    description: GripperDescription | None = None,
    **sampling,
) -> CalibrationData:
    """Calibration data from the forward model (eqs 4.34-4.44) plus gaussian gauge noise."""
    description = description or GripperDescription.default()
    sections = BeamSections.from_params(description.beam)
    rng = np.random.default_rng(seed)
    theta = sample_contacts(rng, count, FaceExtent.from_params(description.beam), **sampling)
    strain = model_strains(sections, theta) + rng.normal(0.0, strain_sigma, (count, 8))
    return CalibrationData(
        strain,
        theta,
        float(strain_sigma),
        {
            'source': 'beam+noise',
            'seed': seed,
            'count': count,
            'strain_sigma': strain_sigma,
            **{k: str(v) for k, v in sampling.items()},
        },
    )


BENCH_ARRAYS = ('forces_n', 'locations_m', 'strains', 'noise_strain')
# How closely finger 2's recorded force must be finger2_force(finger 1's) for one theta to
# describe the load (the bench's object carries the same load to both fingers).
FORCE_AGREEMENT_N = 1e-6


def _bench_arrays(recording) -> tuple[dict[str, np.ndarray], str | None]:
    """The bench arrays (and the unit number if stored) of a recording: a path to its .npz,
    a mapping of arrays or an object with those attributes (calibration_bench.BenchRecording)."""
    if isinstance(recording, (str, pathlib.Path)):
        path = pathlib.Path(recording)
        data = read_npz(path, 'bench recording')
        missing = [name for name in BENCH_ARRAYS if name not in data]
        if missing:
            raise ModelFileError(f'bench recording {path} lacks {", ".join(missing)}')
        arrays = {name: data[name] for name in BENCH_ARRAYS}
        if 'unit' in data:
            arrays['unit'] = data['unit']
        return arrays, str(path)
    if isinstance(recording, dict):
        return dict(recording), None
    arrays = {name: getattr(recording, name) for name in BENCH_ARRAYS}
    if getattr(recording, 'unit', None) is not None:
        arrays['unit'] = recording.unit
    return arrays, None


def bench_training_data(recording, offsets=None) -> CalibrationData:
    """A calibration-bench recording of one unit as a data set of the network's layout.

    ``recording``: a path to a bench .npz (gripper_sim.calibration_bench), a mapping or an
    object with its arrays ``forces_n`` (n, 2, 3) each finger's own-frame load,
    ``locations_m`` (n, 2, 2), ``strains`` (n, 8) averaged readings and ``noise_strain``.

    Conventions. The bench records the simulator's truth: each finger's force in its own
    frame and its (d_x, d_y) in beam coordinates, d_y from that finger's lower front gauge
    (the touch point, not the pressure centre a tilted load moves) - the same coordinates as
    theta's locations, so they are copied, not shifted. Theta's force is finger 1's; finger
    2's own-frame force must be finger2_force of it, (F_x, -F_y, F_z) (SPEC §6's ruling), or
    one theta cannot describe the load and the recording is refused (ValueError).

    Tare. The network's input is the strain after tare: the estimator subtracts the zero
    offsets it measured with the fingers free (tare.ZeroTracker) before it calls the network,
    while a bench records raw readings, each unit's bridge zeros (5 uE apart, more than a
    20 N load's 18 uE of eq. 4.45) included. So the tare is subtracted here, in this order:

    1. ``offsets`` (8,) if given (e.g. a unit's zero measured some other way);
    2. else the mean of the recording's unloaded readings (zero force on both fingers;
       ``--unloaded`` of the bench, the training plan records 20 first): the zero exactly as
       the estimator measures it, readings with the fingers free, needing no model;
    3. else the offsets fitted with each gauge's sensitivity (gauge_calibration, its
       ``offset`` product): a recording without unloaded readings, e.g. the calibration
       plan's, still trains, but its zero then rests on the linear sensitivity form.

    The unloaded readings are preferred: they are what the estimator's own tare is, and they
    do not depend on a model form (a unit whose load the seven products miss would bias the
    fitted zero). On a simulated unit both agree with its true zero to 0.03 uE, the noise of
    20 averaged readings (0.08 uE / sqrt 20); the unloaded readings are not trained on (no
    contact, theta undefined).

    Every loaded reading must have both fingers in contact (the network's domain).
    ``strain_sigma`` is the recording's ``noise_strain``; the metadata say source ``bench``,
    the unit if the recording names it, the loads, the unloaded readings and the tare used.
    """
    arrays, path = _bench_arrays(recording)
    try:
        forces = np.asarray(arrays['forces_n'], dtype=float)
        locations = np.asarray(arrays['locations_m'], dtype=float)
        strains = np.asarray(arrays['strains'], dtype=float)
        noise = float(arrays['noise_strain'])
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f'bench recording {path or ""}: {error}') from error
    where = f'bench recording {path}' if path else 'bench recording'
    n = strains.shape[0] if strains.ndim == 2 else -1
    if forces.shape != (n, 2, 3) or locations.shape != (n, 2, 2) or strains.shape != (n, 8):
        raise ValueError(f'{where}: forces {forces.shape}, locations {locations.shape}, '
                         f'strains {strains.shape}; expected (n, 2, 3), (n, 2, 2), (n, 8)')
    if not (np.all(np.isfinite(forces)) and np.all(np.isfinite(locations))
            and np.all(np.isfinite(strains)) and np.isfinite(noise) and noise > 0.0):
        raise ValueError(f'{where}: non-finite values or noise_strain <= 0')
    unloaded = np.all(forces == 0.0, axis=(1, 2))
    loaded = ~unloaded
    if not np.any(loaded):
        raise ValueError(f'{where}: no loaded readings')
    both = np.all(forces[loaded, :, 2] > 0.0, axis=1)
    if not np.all(both):
        raise ValueError(f'{where}: {int(np.sum(~both))} readings do not have both fingers '
                         'in contact (the network is trained on grasps)')
    mismatch = np.abs(forces[loaded, 1] - finger2_force(forces[loaded, 0])).max()
    if mismatch > FORCE_AGREEMENT_N:
        raise ValueError(f"{where}: finger 2's force differs from (F_x, -F_y, F_z) of finger "
                         f"1's by up to {mismatch:.3g} N; theta has one force")
    if offsets is not None:
        tare = np.asarray(offsets, dtype=float).reshape(8)
        tare_source = 'given offsets'
    elif np.any(unloaded):
        tare = strains[unloaded].mean(axis=0)
        tare_source = f'mean of {int(np.sum(unloaded))} unloaded readings'
    else:
        try:
            fitted = fit_sensitivity(forces[loaded], locations[loaded], strains[loaded], noise,
                                     max_residual_factor=np.inf)
        except CalibrationRefused as error:
            raise ValueError(f'{where}: no unloaded readings and the zero cannot be fitted '
                             f'({error}); record unloaded readings (--unloaded)') from error
        tare = fitted.offsets
        tare_source = 'offsets fitted with the gauge sensitivity'
    theta = contacts_to_parameters(forces[loaded, 0], locations[loaded])
    metadata = {
        'source': 'bench',
        'loads': int(np.sum(loaded)),
        'unloaded': int(np.sum(unloaded)),
        'tare': tare_source,
        'tare_offsets_ue': [round(float(v) * 1e6, 4) for v in tare],
        'noise_strain': noise,
    }
    if 'unit' in arrays:
        metadata['unit'] = int(arrays['unit'])
    if path:
        metadata['file'] = path
    return CalibrationData(strains[loaded] - tare, theta, noise, metadata)


# Weight of F_z's term in the training loss of a bench network (the CLI's --fz-weight default
# for --bench). With equal weights the error of what the strains cannot tell apart (F_y and d_y
# along SPEC §6's null direction, ~0.5 N and ~3 mm RMS) dominates the loss and F_z, the
# holding force (the estimate wanted most precisely), is left underfit: 0.32-0.48 N RMS on a
# held-out bench where a linear map of the strains gets 0.14 N; weight 10 brings it to
# 0.15-0.16 N at the same location error (4000 loads, 16 hidden units, 2000 iterations,
# units 1-3).
BENCH_FZ_WEIGHT = 10.0


def force_z_weights(weight: float) -> np.ndarray:
    """Loss weights (7,) of theta's outputs: ``weight`` on F_z, 1 on the others."""
    weights = np.ones(len(PARAMETER_NAMES))
    weights[PARAMETER_NAMES.index('force_z_n')] = weight
    return weights


def train(data: CalibrationData, hidden_units: int = 24, max_iterations: int = 2000,
          seed: int = 0, output_weights=None):
    """Fit the network to a data set; returns (network, fit report). ``output_weights`` (7,):
    the loss weight of each output (neural.fit_network; None: equal, e.g.
    :func:`force_z_weights`)."""
    metadata = {
        'trained_on': data.metadata,
        'samples': int(data.strain.shape[0]),
        'strain_sigma': data.strain_sigma,
        'hidden_units': hidden_units,
        'inputs': 'strain of gauges 1-8 after tare',
        'trained_at': time.strftime('%Y-%m-%dT%H:%M:%S'),
    }
    if output_weights is not None:
        metadata['output_weights'] = [float(w) for w in np.asarray(output_weights).reshape(-1)]
    return fit_network(
        data.strain,
        data.theta,
        PARAMETER_NAMES,
        hidden_units=hidden_units,
        max_iterations=max_iterations,
        seed=seed,
        metadata=metadata,
        output_weights=output_weights,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description='Train the contact network on calibration data.')
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('--data', type=pathlib.Path, help='calibration .npz (strain, theta)')
    source.add_argument(
        '--generate',
        type=int,
        metavar='N',
        help='generate N samples from the beam model plus noise',
    )
    source.add_argument(
        '--bench',
        type=pathlib.Path,
        metavar='RECORDING',
        help='a calibration-bench recording of one unit (.npz of gripper_sim.calibration_bench)',
    )
    parser.add_argument(
        '--strain-sigma',
        type=float,
        default=DEFAULT_TRAINING_SIGMA,
        help='gauge noise of generated data (strain)',
    )
    parser.add_argument(
        '--save-data', type=pathlib.Path, help='also write the generated or bench data here'
    )
    parser.add_argument('--hidden', type=int, default=24, help='hidden units')
    parser.add_argument('--iterations', type=int, default=2000, help='L-BFGS iterations')
    parser.add_argument(
        '--fz-weight',
        type=float,
        metavar='W',
        help=f'loss weight of F_z against 1 for the other outputs (default {BENCH_FZ_WEIGHT:g} '
        'with --bench, else 1)',
    )
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument(
        '--output',
        type=pathlib.Path,
        help='network file (default: the shipped model; required with --bench, so one '
        "unit's network never replaces the shipped one unasked)",
    )
    args = parser.parse_args(argv)
    if args.output is None:
        if args.bench is not None:
            parser.error('--bench needs --output: a network of one unit is not the default model')
        args.output = DEFAULT_MODEL_FILE
    try:
        if args.data is not None:
            data = CalibrationData.load(args.data)
        else:
            if args.bench is not None:
                data = bench_training_data(args.bench)
            else:
                data = generate_calibration_data(args.generate, args.strain_sigma, seed=args.seed)
            if args.save_data:
                data.save(args.save_data)
    except ValueError as error:  # ModelFileError and a refused bench recording
        print(f'error: {error}', file=sys.stderr)
        return 2
    fz_weight = args.fz_weight
    if fz_weight is None:
        fz_weight = BENCH_FZ_WEIGHT if args.bench is not None else 1.0
    if not (np.isfinite(fz_weight) and fz_weight > 0.0):
        print(f'error: --fz-weight must be > 0, got {fz_weight}', file=sys.stderr)
        return 2
    weights = None if fz_weight == 1.0 else force_z_weights(fz_weight)
    started = time.perf_counter()
    network, report = train(data, args.hidden, args.iterations, args.seed, weights)
    path = network.save(args.output)
    print(
        f'trained {args.hidden} hidden units on {data.strain.shape[0]} samples in '
        f'{time.perf_counter() - started:.1f} s: loss {report["initial_loss"]:.3g} -> '
        f'{report["final_loss"]:.3g} ({report["iterations"]} iterations, F_z weight '
        f'{fz_weight:g}); wrote {path}'
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
