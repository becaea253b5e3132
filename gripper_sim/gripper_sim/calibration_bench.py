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
``gripper calibrate`` (gripper_estimation.gauge_calibration.fit_sensitivity).
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass

import numpy as np

from gripper_description.description import GripperDescription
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
    (d_x, d_y - centre) from each face centre."""

    force_z_n: float
    tangential_n: tuple[float, float]
    offsets_m: tuple[tuple[float, float], tuple[float, float]]


def bench_plan(loads: int, rng: np.random.Generator) -> list[BenchLoad]:
    """``loads`` loads that excite every product of the sensitivity model: F_z 4-25 N, points
    over the middle of each face, tangential loads of both signs up to 1 N."""
    plan = []
    for _ in range(loads):
        offsets = tuple(tuple(rng.uniform((-3e-3, -8e-3), (3e-3, 8e-3))) for _ in range(2))
        plan.append(BenchLoad(float(rng.uniform(4.0, 25.0)),
                              tuple(rng.uniform(-1.0, 1.0, 2)), offsets))
    return plan


@dataclass(frozen=True)
class BenchRecording:
    forces_n: np.ndarray
    locations_m: np.ndarray
    strains: np.ndarray
    noise_strain: float

    def save(self, path) -> None:
        np.savez(path, forces_n=self.forces_n, locations_m=self.locations_m,
                 strains=self.strains, noise_strain=self.noise_strain)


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
    parser.add_argument('--out', required=True, help='output .npz')
    args = parser.parse_args(argv)
    if args.unit < 0 or args.loads < 1 or args.samples < 1:
        parser.error('--unit >= 0, --loads >= 1 and --samples >= 1')
    description = GripperDescription.default()
    unit = GaugeUnit.numbered(description.beam, args.unit)
    plan = bench_plan(args.loads, np.random.default_rng(args.seed))
    recording = record(description, unit, plan, samples_per_load=args.samples, seed=args.seed)
    recording.save(args.out)
    print(f'{len(plan)} loads on unit {args.unit} -> {args.out} (noise of a reading '
          f'{recording.noise_strain * 1e6:.3f} uE)')


if __name__ == '__main__':
    sys.exit(main())
