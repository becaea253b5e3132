"""The report's calibration bench (Fig. 4) in simulation: known loads at known points on a
simulated unit's fingers, each recorded as the average of its readings. ROS-free.

A real bench hangs weights at marked spots; here each load is an object of the scenario
model (gripper_sim.scenario) held at the opening that gives the wanted F_z, with its contact
points and tangential load, on the unit's gauges (gripper_sim.gauges) and sensors (noise,
drift, slow release, A/D: gripper_sim.sensors), read back into strain by the driver's own
calibration (eq. 5.48). What is recorded as "known" is what a bench knows: the load it put
there (the simulator's truth), not the strains it should give.

    python -m gripper_sim.calibration_bench --unit 3 --out unit3_bench.npz

writes ``forces_n`` (n, 2, 3, each finger's own frame), ``locations_m`` (n, 2, 2),
``strains`` (n, 8) and ``noise_strain`` (the noise of one averaged reading), the input of
``gripper calibrate`` (gripper_estimation.gauge_calibration.fit_sensitivity), and ``unit``.

Two plans. The calibration plan (:func:`bench_plan`, the default) excites the products of the
sensitivity model: F_z 4-25 N, tangential loads up to 1 N, points over the middle of each face.
The training plan (:func:`training_plan`, ``--plan training``) covers what the estimator meets,
the domain the contact network is trained on (gripper_estimation.train.sample_contacts): F_z
1-25 N, tangential loads up to 3 N on half the loads, points over the whole face, and unloaded
readings first (the unit's zero, the tare the estimator subtracts)::

    python -m gripper_sim.calibration_bench --unit 3 --plan training --loads 4000 --out t.npz

Either plan's F_z range, tangential maximum and share, face fraction and number of unloaded
readings can be set (``--force-range``, ``--tangential-max``, ``--tangential-probability``,
``--face-fraction``, ``--unloaded``). An unloaded reading is a load of F_z = 0: the object
touches both faces with no force, so the gauges read their zero.
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, replace

import numpy as np

from gripper_description.description import BeamParams, GripperDescription
from gripper_driver.calibration import Calibration
from gripper_sim.gauges import GaugeUnit
from gripper_sim.scenario import ObjectSpec, Scenario
from gripper_sim.sensors import SensorConfig
from gripper_sim.simulator import Simulator

OBJECT_WIDTH_M = 0.03
STIFFNESS_N_PER_M = 1.0e6
SETTLE_S = 0.3            # the gauges' slow release and the contact settle before a reading


@dataclass(frozen=True)
class BenchLoad:
    """One load: finger 1's F_z and tangential (F_x, F_y), the two contact points as offsets
    (d_x, d_y - centre) from each face centre. F_z = 0 is an unloaded reading."""

    force_z_n: float
    tangential_n: tuple[float, float]
    offsets_m: tuple[tuple[float, float], tuple[float, float]]


UNLOADED = BenchLoad(0.0, (0.0, 0.0), ((0.0, 0.0), (0.0, 0.0)))
# The calibration plan's points: +-3 mm across and +-8 mm along the middle of each face.
MIDDLE_OFFSETS_M = (3e-3, 8e-3)


def bench_plan(loads: int, rng: np.random.Generator, *,
               force_range_n: tuple[float, float] = (4.0, 25.0),
               tangential_max_n: float = 1.0, tangential_probability: float = 1.0,
               offset_half_m: tuple[float, float] = MIDDLE_OFFSETS_M,
               unloaded: int = 0) -> list[BenchLoad]:
    """``loads`` loads that excite every product of the sensitivity model. By default: F_z
    4-25 N, points over the middle of each face (offsets within +-``offset_half_m``),
    tangential loads of both signs up to 1 N on every load.

    Options: F_z uniform in ``force_range_n``; (F_x, F_y) each uniform in
    +-``tangential_max_n`` on a share ``tangential_probability`` of the loads (zero on the
    others); offsets (d_x, d_y - centre) uniform in +-``offset_half_m``; ``unloaded``
    unloaded readings (:data:`UNLOADED`) before the loads. With the defaults the plan draws
    exactly as it always has (the same loads for the same rng); the unloaded readings draw
    nothing, so they leave the loads after them unchanged.
    """
    low, high = (float(v) for v in force_range_n)
    if not (0.0 < low <= high):
        raise ValueError(f'force_range_n must be 0 < low <= high, got {force_range_n}')
    if not tangential_max_n >= 0.0:
        raise ValueError(f'tangential_max_n must be >= 0, got {tangential_max_n}')
    if not 0.0 <= tangential_probability <= 1.0:
        raise ValueError(f'tangential_probability must be in [0, 1], got {tangential_probability}')
    if unloaded < 0:
        raise ValueError(f'unloaded must be >= 0, got {unloaded}')
    half = np.array(offset_half_m, dtype=float)
    if half.shape != (2,) or np.any(half < 0.0):
        raise ValueError(f'offset_half_m must be two values >= 0, got {offset_half_m}')
    plan = [UNLOADED] * unloaded
    for _ in range(loads):
        offsets = tuple(tuple(rng.uniform(-half, half)) for _ in range(2))
        force_z = float(rng.uniform(low, high))
        tangential = tuple(rng.uniform(-tangential_max_n, tangential_max_n, 2))
        if tangential_probability < 1.0 and rng.random() >= tangential_probability:
            tangential = (0.0, 0.0)
        plan.append(BenchLoad(force_z, tangential, offsets))
    return plan


def face_offsets_m(beam: BeamParams, face_fraction: float) -> tuple[float, float]:
    """Half ranges of the offsets (d_x, d_y - centre) that cover ``face_fraction`` of each
    face's width and length (1: the whole face)."""
    if not 0.0 <= face_fraction <= 1.0:
        raise ValueError(f'face_fraction must be in [0, 1], got {face_fraction}')
    return 0.5 * face_fraction * beam.face_width_m, 0.5 * face_fraction * beam.face_length_m


def training_plan(loads: int, rng: np.random.Generator, beam: BeamParams, *,
                  force_range_n: tuple[float, float] = (1.0, 25.0),
                  tangential_max_n: float = 3.0, tangential_probability: float = 0.5,
                  face_fraction: float = 1.0, unloaded: int = 20) -> list[BenchLoad]:
    """A bench that covers what the estimator meets, the contact network's training domain
    (the defaults of gripper_estimation.train.sample_contacts): F_z 1-25 N, tangential loads
    up to 3 N on half the loads, points over the whole face; ``unloaded`` unloaded readings
    first, the unit's zero (the tare the network's inputs are taken after)."""
    return bench_plan(loads, rng, force_range_n=force_range_n,
                      tangential_max_n=tangential_max_n,
                      tangential_probability=tangential_probability,
                      offset_half_m=face_offsets_m(beam, face_fraction), unloaded=unloaded)


@dataclass(frozen=True)
class BenchRecording:
    forces_n: np.ndarray
    locations_m: np.ndarray
    strains: np.ndarray
    noise_strain: float
    unit: int | None = None     # the simulated unit's number, when known

    def save(self, path) -> None:
        extra = {} if self.unit is None else {'unit': self.unit}
        np.savez(path, forces_n=self.forces_n, locations_m=self.locations_m,
                 strains=self.strains, noise_strain=self.noise_strain, **extra)


def record(description: GripperDescription, gauges: GaugeUnit, plan: list[BenchLoad], *,
           samples_per_load: int = 100, sensor_config: SensorConfig | None = None,
           seed: int = 0) -> BenchRecording:
    """Put each load of ``plan`` on the unit and average ``samples_per_load`` readings."""
    sensor_config = sensor_config or SensorConfig.report_era()
    calibration = Calibration(description.potentiometer, description.bridge)
    period_s = 1.0 / 500.0
    forces, locations, strains = [], [], []
    for index, load in enumerate(plan):
        spec = ObjectSpec(width_m=OBJECT_WIDTH_M, contact_stiffness_n_per_m=STIFFNESS_N_PER_M,
                          contact_offset_m=load.offsets_m, tangential_force_n=load.tangential_n)
        opening_m = OBJECT_WIDTH_M - 2.0 * load.force_z_n / STIFFNESS_N_PER_M
        sim = Simulator(description, Scenario('bench', object=spec, initial_opening_m=opening_m),
                        seed=seed * 100_003 + index, sensor_config=sensor_config, gauges=gauges)
        sim.advance(0.0, SETTLE_S)
        readings = []
        for _ in range(samples_per_load):
            sim.advance(0.0, period_s)
            readings.append(calibration.apply(sim.sample()).strain)
        truth = sim.truth
        forces.append(truth.force_n.copy())
        locations.append(truth.location_m.copy())
        strains.append(np.mean(readings, axis=0))
    noise = sensor_config.strain_noise / math.sqrt(samples_per_load)
    return BenchRecording(np.array(forces), np.array(locations), np.array(strains),
                          max(noise, 1e-9))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--unit', type=int, required=True, help='simulated unit number (>= 0)')
    parser.add_argument('--loads', type=int, default=60, help='number of loads (default 60)')
    parser.add_argument('--samples', type=int, default=100, help='readings averaged per load')
    parser.add_argument('--seed', type=int, default=0, help='seed of the plan and the noise')
    parser.add_argument('--plan', choices=('calibration', 'training'), default='calibration',
                        help='calibration (default: F_z 4-25 N, tangential up to 1 N, middle '
                        'of the face) or training (F_z 1-25 N, tangential up to 3 N on half '
                        'the loads, whole face, 20 unloaded readings)')
    parser.add_argument('--force-range', type=float, nargs=2, metavar=('MIN', 'MAX'),
                        help="F_z range, N (default: the plan's)")
    parser.add_argument('--tangential-max', type=float, metavar='N',
                        help="largest |F_x|, |F_y|, N (default: the plan's)")
    parser.add_argument('--tangential-probability', type=float, metavar='P',
                        help="share of the loads with a tangential load (default: the plan's)")
    parser.add_argument('--face-fraction', type=float, metavar='F',
                        help='offsets over this fraction of each face (1: the whole face; '
                        "default: the plan's)")
    parser.add_argument('--unloaded', type=int, metavar='N',
                        help="unloaded readings recorded first (default: the plan's)")
    parser.add_argument('--out', required=True, help='output .npz')
    args = parser.parse_args(argv)
    if args.unit < 0 or args.loads < 1 or args.samples < 1:
        parser.error('--unit >= 0, --loads >= 1 and --samples >= 1')
    description = GripperDescription.default()
    given = {'force_range_n': None if args.force_range is None else tuple(args.force_range),
             'tangential_max_n': args.tangential_max,
             'tangential_probability': args.tangential_probability,
             'face_fraction': args.face_fraction, 'unloaded': args.unloaded}
    options = {name: value for name, value in given.items() if value is not None}
    rng = np.random.default_rng(args.seed)
    try:
        if args.plan == 'training':
            plan = training_plan(args.loads, rng, description.beam, **options)
        else:
            if 'face_fraction' in options:
                options['offset_half_m'] = face_offsets_m(description.beam,
                                                          options.pop('face_fraction'))
            plan = bench_plan(args.loads, rng, **options)
    except ValueError as error:
        parser.error(str(error))
    unit = GaugeUnit.numbered(description.beam, args.unit)
    recording = replace(record(description, unit, plan, samples_per_load=args.samples,
                               seed=args.seed), unit=args.unit)
    recording.save(args.out)
    print(f'{len(plan)} loads on unit {args.unit} -> {args.out} (noise of a reading '
          f'{recording.noise_strain * 1e6:.3f} uE)')


if __name__ == '__main__':
    sys.exit(main())
