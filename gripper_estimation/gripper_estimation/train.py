"""Calibration data sets and the command line that trains the contact network.

ROS-free. A data set is an .npz of strains with ground truth, both fingers in contact:
``strain`` (N, 8), ``theta`` (N, 7) in the order of :data:`inverse.PARAMETER_NAMES`
(F_x, F_y, F_z in finger 1's frame, then d_x, d_y of each finger), ``strain_sigma`` and a
JSON ``metadata`` string. Hardware or simulator data in that layout trains the same way;
:func:`generate_calibration_data` makes one from the forward model (beam.gripper_strains)
plus gaussian gauge noise.

Usage: ``python -m gripper_estimation.train --generate 20000 --output model.npz`` or
``python -m gripper_estimation.train --data calib.npz --output model.npz``.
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
from gripper_estimation.beam import BeamSections
from gripper_estimation.inverse import PARAMETER_NAMES, FaceExtent, model_strains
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


def train(data: CalibrationData, hidden_units: int = 24, max_iterations: int = 2000, seed: int = 0):
    """Fit the network to a data set; returns (network, fit report)."""
    metadata = {
        'trained_on': data.metadata,
        'samples': int(data.strain.shape[0]),
        'strain_sigma': data.strain_sigma,
        'hidden_units': hidden_units,
        'inputs': 'strain of gauges 1-8 after tare',
        'trained_at': time.strftime('%Y-%m-%dT%H:%M:%S'),
    }
    return fit_network(
        data.strain,
        data.theta,
        PARAMETER_NAMES,
        hidden_units=hidden_units,
        max_iterations=max_iterations,
        seed=seed,
        metadata=metadata,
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
    parser.add_argument(
        '--strain-sigma',
        type=float,
        default=DEFAULT_TRAINING_SIGMA,
        help='gauge noise of generated data (strain)',
    )
    parser.add_argument('--save-data', type=pathlib.Path, help='also write the generated data here')
    parser.add_argument('--hidden', type=int, default=24, help='hidden units')
    parser.add_argument('--iterations', type=int, default=2000, help='L-BFGS iterations')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--output', type=pathlib.Path, default=DEFAULT_MODEL_FILE)
    args = parser.parse_args(argv)
    try:
        if args.data is not None:
            data = CalibrationData.load(args.data)
        else:
            data = generate_calibration_data(args.generate, args.strain_sigma, seed=args.seed)
            if args.save_data:
                data.save(args.save_data)
    except ModelFileError as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    started = time.perf_counter()
    network, report = train(data, args.hidden, args.iterations, args.seed)
    path = network.save(args.output)
    print(
        f'trained {args.hidden} hidden units on {data.strain.shape[0]} samples in '
        f'{time.perf_counter() - started:.1f} s: loss {report["initial_loss"]:.3g} -> '
        f'{report["final_loss"]:.3g} ({report["iterations"]} iterations); wrote {path}'
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
