"""Re-run the estimator offline over a recording: ``python -m gripper_estimation.replay run.mcap``.

Reads the ``sensors`` messages of an MCAP file written by ``gripper record`` (or ``ros2 bag``
with the MCAP storage), feeds them to :class:`ContactEstimator` with the chosen method, and
prints the estimates next to the ``contact`` messages recorded online (when present), so a
method or a threshold can be tried on real data without the gripper.
"""
from __future__ import annotations

import argparse
import math
import pathlib
import sys

import numpy as np

from gripper_common.stamps import header_stamp_s
from gripper_estimation.estimator import ContactEstimator, ContactEstimatorConfig
from gripper_estimation.grasp import GraspClass


def read_topic_messages(path: pathlib.Path, suffixes: tuple[str, ...]):
    """(topic, log_time_ns, decoded message) of the channels whose topic ends with a suffix."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            if channel.topic.endswith(suffixes):
                yield channel.topic, message.log_time, decoded


def replay(path: pathlib.Path, method: str, every: int, out=print) -> dict[str, float]:
    estimator = ContactEstimator(ContactEstimatorConfig(method=method))
    recorded_force: float | None = None
    differences: list[float] = []
    count = 0
    for topic, _, message in read_topic_messages(path, ('/sensors', '/contact')):
        if topic.endswith('/contact'):
            if message.valid:
                recorded_force = message.holding_force
            continue
        stamp = header_stamp_s(message)
        result = estimator.update(stamp, np.asarray(message.strain, dtype=float),
                                  message.opening)
        count += 1
        if result.valid and recorded_force is not None and math.isfinite(result.holding_force_n):
            differences.append(result.holding_force_n - recorded_force)
        if count % every == 0:
            verdict = GraspClass(int(result.grasp)).name if result.valid else 'INVALID'
            online = '' if recorded_force is None else f'  (online {recorded_force:6.2f} N)'
            out(f'{stamp:.3f} {verdict:10s} F={result.holding_force_n:6.2f} N{online}  '
                f'{result.grasp_detail if result.valid else result.invalid_reason}')
    summary = {'samples': count,
               'mean_difference_n': float(np.mean(differences)) if differences else math.nan,
               'rms_difference_n': float(np.sqrt(np.mean(np.square(differences))))
               if differences else math.nan}
    out(f'{count} sensor samples replayed with method {method}; holding force minus the '
        f'online estimate: mean {summary["mean_difference_n"]:.3f} N, RMS '
        f'{summary["rms_difference_n"]:.3f} N')
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('file', type=pathlib.Path)
    parser.add_argument('--method', default='model', choices=['model', 'decoupled', 'nn'])
    parser.add_argument('--every', type=int, default=100, help='print one estimate in N')
    args = parser.parse_args(argv)
    if not args.file.is_file():
        parser.error(f'{args.file} does not exist')
    replay(args.file, args.method, max(1, args.every))
    return 0


if __name__ == '__main__':
    sys.exit(main())
