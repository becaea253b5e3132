"""Positioning benchmark (printed, not asserted): time-optimal controller vs a tuned PID.

Moves of 0.5, 1, 2, 5 and 7 cm (closing from the open end stop, nothing between the fingers)
on the ideal plant (the report's model), the default plant (friction, backlash), both with
the default sensors (potentiometer noise 0.5 count, 500 Hz), and the default plant with 20 ms
from a sample to the controller and 30 % of the samples lost (the voltage then stays as last
commanded). Per move, from the simulator's ground truth: settle time / T* (SPEC §4), overshoot,
final error, the sign changes of the voltage (|V| < 0.05 V is no sign) and where braking
began (the first sample at braking voltage: its distance to the target, beside the
minimum-time switching distance d_brake(w) from the speed the fingers then had).

Settle time: the first time after which the true opening stays within SETTLE_BAND_M (0.1 mm)
of the target.

Baseline: a PID on the measured opening (derivative on the driver's filtered rate), clamped at
the same 24 V, tuned by a grid search on the default plant for the minimum mean settle time
over the 1 and 5 cm moves, among gains without overshoot (> 0.1 mm) on either.

Run: (after make setup)
     .venv/bin/python bench/bench_positioning.py [--quick]
"""
from __future__ import annotations

import argparse
import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
from common import REPO  # noqa: F401 (puts tests/ on sys.path, for support.closed_loop)

from gripper_control.controller import GripperController
from gripper_control.time_optimal import PlantModel, braking_distance_m, minimum_time_s
from gripper_description.description import GripperDescription
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from support.closed_loop import closing_move

SETTLE_BAND_M = 0.1e-3
TOLERANCE_M = 0.5e-3
GOALS = {'ideal': 1.03, 'default': 1.10}
OVERSHOOT_GOAL_M = 0.1e-3
SWITCH_GOAL_M = 0.05e-3


@dataclass
class PidResult:
    voltage_v: float
    state: None = None


class Pid:
    """u = Kp e + Ki int e - Kd rate, clamped at +/- U (anti-windup: no integration when
    saturated)."""

    def __init__(self, kp_v_per_m: float, kd_v_s_per_m: float, ki_v_per_m_s: float,
                 max_voltage_v: float) -> None:
        self.kp, self.kd, self.ki = kp_v_per_m, kd_v_s_per_m, ki_v_per_m_s
        self.u_max = max_voltage_v
        self.target_m = None
        self.integral = 0.0

    def set_opening(self, opening_m: float) -> None:
        self.target_m = opening_m
        self.integral = 0.0

    def step(self, m, dt_s: float) -> PidResult:
        if self.target_m is None:
            return PidResult(0.0)
        error = self.target_m - m.opening_m
        u = self.kp * error + self.ki * self.integral - self.kd * m.opening_rate_m_per_s
        if abs(u) < self.u_max:
            self.integral += error * dt_s
        return PidResult(min(max(u, -self.u_max), self.u_max))


def run_move(controller_factory, distance_m: float, ideal: bool, seed: int = 0,
             delay_samples: int = 0, loss_probability: float = 0.0) -> dict:
    description = GripperDescription.default()
    t_star = minimum_time_s(distance_m, description)
    sim = Simulator(description, load_scenario('none'), ideal=ideal, seed=seed)
    move = closing_move(sim, controller_factory(description), distance_m, 1.4 * t_star + 0.6,
                        delay_samples=delay_samples, loss_probability=loss_probability,
                        loss_seed=seed)
    settle = move.settle_s(SETTLE_BAND_M)
    switch, speed = move.first_braking()
    optimum = braking_distance_m(PlantModel.from_description(description), speed) \
        if math.isfinite(speed) else math.nan
    return {'t_star': t_star, 'settle': settle, 'ratio': settle / t_star,
            'overshoot': move.overshoot_m(), 'final': move.final_error_m(),
            'changes': move.sign_changes(), 'switch': switch, 'optimum': optimum}


def meets(plant: str, r: dict) -> bool:
    """The issue's goals for a move on ``plant`` (ideal, default, or latency and loss)."""
    if plant == 'ideal':
        return (r['ratio'] <= GOALS['ideal'] and r['changes'] == 1
                and abs(r['switch'] - r['optimum']) <= SWITCH_GOAL_M
                and r['overshoot'] <= OVERSHOOT_GOAL_M)
    if plant == 'default':
        return (r['ratio'] <= GOALS['default'] and r['changes'] <= 2
                and r['overshoot'] <= OVERSHOOT_GOAL_M)
    return r['final'] <= TOLERANCE_M


def time_optimal(description):
    return GripperController(description)


def tune_pid(quick: bool) -> tuple[float, float, float]:
    kps = np.geomspace(2e3, 2e5, 6 if quick else 11)
    kds = [0.0, 100.0, 300.0, 1000.0, 3000.0] if quick else \
        [0.0, 50.0, 100.0, 200.0, 400.0, 800.0, 1600.0, 3200.0]
    kis = [0.0]
    best = None
    for kp, kd, ki in itertools.product(kps, kds, kis):
        results = [run_move(lambda d, kp=kp, kd=kd, ki=ki: Pid(kp, kd, ki,
                                                               d.motor.max_voltage_v),
                            dist, ideal=False) for dist in (0.01, 0.05)]
        if any(r['overshoot'] > OVERSHOOT_GOAL_M or not math.isfinite(r['settle'])
               for r in results):
            continue
        score = float(np.mean([r['ratio'] for r in results]))
        if best is None or score < best[0]:
            best = (score, kp, kd, ki)
    if best is None:
        raise RuntimeError('no PID gain in the grid moves without overshoot')
    return best[1], best[2], best[3]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer moves, coarser PID grid')
    parser.add_argument('--switch-seeds', type=int, default=5,
                        help='seeds of the ideal-plant switch-point summary (0: none)')
    args = parser.parse_args()
    wall = time.time()
    distances = (0.005, 0.02, 0.07) if args.quick else (0.005, 0.01, 0.02, 0.05, 0.07)
    kp, kd, ki = tune_pid(args.quick)
    print(f'PID baseline tuned by grid search on the default plant (1 and 5 cm moves, no '
          f'overshoot): Kp={kp:.4g} V/m, Kd={kd:.4g} V s/m, Ki={ki:.4g} V/(m s)')
    controllers = {
        'time-optimal': time_optimal,
        'PID': lambda d: Pid(kp, kd, ki, d.motor.max_voltage_v),
    }
    print(f'settle: the opening within {SETTLE_BAND_M * 1e3:.1f} mm of the target from then '
          f'on; goals: settle <= {GOALS["ideal"]} T* (ideal), <= {GOALS["default"]} T* '
          f'(default); overshoot <= {OVERSHOOT_GOAL_M * 1e3:.1f} mm; sign changes of the '
          f'voltage 1 (ideal), <= 2 (default); switch (first braking sample) within 0.05 mm of '
          f'the minimum-time distance from the speed then (ideal); final error <= '
          f'{TOLERANCE_M * 1e3:.1f} mm')
    header = (f'{"plant":18} {"controller":13} {"move cm":>7} {"T* s":>6} {"settle s":>8} '
              f'{"/T*":>6} {"over mm":>8} {"final mm":>8} {"changes":>7} {"switch mm":>9} '
              f'{"opt mm":>6}  verdict')
    print(header)
    print('-' * len(header))
    plants = (('ideal', {'ideal': True}), ('default', {'ideal': False}),
              ('20 ms, 30 % lost', {'ideal': False, 'delay_samples': 10,
                                    'loss_probability': 0.3}))
    for plant, options in plants:
        for name, factory in controllers.items():
            for dist in distances:
                r = run_move(factory, dist, **options)
                ok = meets(plant, r)
                print(f'{plant:18} {name:13} {dist * 100:7.1f} {r["t_star"]:6.2f} '
                      f'{r["settle"]:8.3f} {r["ratio"]:6.3f} {r["overshoot"] * 1e3:8.3f} '
                      f'{r["final"] * 1e3:8.3f} {r["changes"]:7d} {r["switch"] * 1e3:9.3f} '
                      f'{r["optimum"] * 1e3:6.3f}  {"meets" if ok else "MISSES"}')
    if args.switch_seeds > 0:
        switch_summary(distances, args.switch_seeds)
    print(f'wall time {time.time() - wall:.1f} s')


def switch_summary(distances, seeds: int) -> None:
    """Where the time-optimal controller begins to brake on the ideal plant, against the
    minimum-time distance, over ``seeds`` seeds of the sensors' noise."""
    errors = []
    for seed in range(seeds):
        for dist in distances:
            r = run_move(time_optimal, dist, ideal=True, seed=seed)
            errors.append(r['switch'] - r['optimum'])
    errors_mm = 1e3 * np.asarray(errors)
    print(f'switch - minimum-time distance, ideal plant, {len(errors)} moves (seeds 0-'
          f'{seeds - 1}): mean {np.mean(errors_mm):+.3f} mm, worst {np.max(np.abs(errors_mm)):.3f}'
          f' mm, {int(np.sum(np.abs(errors_mm) > SWITCH_GOAL_M * 1e3))} beyond '
          f'{SWITCH_GOAL_M * 1e3:.2f} mm')


if __name__ == '__main__':
    main()
