"""Command line: RMS errors of a network model file on a calibration data set.

ROS-free. ``python -m gripper_estimation.evaluate --model model.npz --data calib.npz`` (or
``--generate N`` for a fresh beam+noise set) prints the RMS error of every output in SI and,
for comparison, of the full model inverse (:func:`inverse.full_inverse`) on the same data.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

from gripper_description.description import GripperDescription
from gripper_estimation.beam import BeamSections
from gripper_estimation.inverse import PARAMETER_NAMES, FaceExtent, full_inverse
from gripper_estimation.neural import DEFAULT_MODEL_FILE, ModelFileError, OneHiddenLayerNetwork
from gripper_estimation.train import (
    DEFAULT_TRAINING_SIGMA,
    CalibrationData,
    generate_calibration_data,
)


def rms_errors(estimate, truth) -> np.ndarray:
    """RMS over samples of each column, ignoring non-finite estimates."""
    error = np.asarray(estimate, dtype=float) - np.asarray(truth, dtype=float)
    error = np.where(np.isfinite(error), error, np.nan)
    return np.sqrt(np.nanmean(error * error, axis=0))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description='Evaluate a contact network on a data set.')
    parser.add_argument('--model', type=pathlib.Path, default=DEFAULT_MODEL_FILE)
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('--data', type=pathlib.Path, help='calibration .npz (strain, theta)')
    source.add_argument('--generate', type=int, metavar='N', help='fresh beam+noise samples')
    parser.add_argument('--strain-sigma', type=float, default=DEFAULT_TRAINING_SIGMA)
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args(argv)
    try:
        network = OneHiddenLayerNetwork.load(args.model)
        data = (
            CalibrationData.load(args.data)
            if args.data is not None
            else generate_calibration_data(args.generate, args.strain_sigma, seed=args.seed)
        )
    except ModelFileError as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    description = GripperDescription.default()
    sections = BeamSections.from_params(description.beam)
    inverse = full_inverse(
        sections, data.strain, data.strain_sigma, FaceExtent.from_params(description.beam)
    ).theta
    nn_rms = rms_errors(network.predict(data.strain), data.theta)
    model_rms = rms_errors(inverse, data.theta)
    print(
        f'{data.strain.shape[0]} samples, strain sigma {data.strain_sigma:.3g}, model {args.model}'
    )
    print(f'{"output":<12}{"network RMS":>14}{"model inverse RMS":>20}')
    for name, nn_value, model_value in zip(PARAMETER_NAMES, nn_rms, model_rms, strict=True):
        unit, scale = ('mm', 1e3) if name.endswith('_m') else ('N', 1.0)
        print(f'{name:<12}{nn_value * scale:>11.3f} {unit:<2}{model_value * scale:>17.3f} {unit}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
