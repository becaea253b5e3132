"""Force benchmark (printed, not asserted): grasps at 5, 12 and 25 N.

Contact stiffness 1e5, 1e6 and 5e6 N/m; the centred bolted object and the loose off-centre
one (gripper_sim scenarios), both 3 cm wide, starting 6 mm open of it, default plant and
sensors, 500 Hz. The controller is told the expected width (SetForce.expected_width); the
"no width" rows are not told it and start 1 mm open of the object: they close at the search
speed derived for the target (gripper_control.modes.ControllerConfig.search_speed_for_m_per_s:
34, 87 and 183 um/s for 5, 12 and 25 N), so their settle time is mostly that 1 mm.
Figures from the simulator's ground truth holding force (mean of the two fingers' F_z):

- overshoot %: (peak - target) / target, 0 if the force never exceeds the target;
- settle s: from the command to the first time after which the force stays inside the goal
  band (target +/- max(3 %, 0.3 N)); "never" if it ends outside;
- error N: |final force - target| after 1 s of holding (or at the end of the run);
- crossings: how often the force crosses an edge of the goal band (1 = a clean entry).

Baseline: close at full speed (-24 V) until the same contact detection (2 N), then a plain
proportional force loop u = -Kp (F* - F) on the same filtered force, Kp = 0.5 V/N.

Run: (after make setup)
     .venv/bin/python bench/bench_force.py [--quick]
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np
from common import REPO  # noqa: F401 (puts tests/ on sys.path, for support.closed_loop)

from gripper_control.controller import holding_force_n
from gripper_control.modes import Mode
from gripper_description.description import GripperDescription
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from support.closed_loop import ClosedLoop

WIDTH_M = 0.03
START_M = 0.036
SEARCH_START_M = 0.031   # the no-width cases start 1 mm open of the object
OVERSHOOT_GOAL = 0.10
BASELINE_KP_V_PER_N = 0.5
CONTACT_N = 2.0


def goal_band_n(target_n: float) -> float:
    return max(0.03 * target_n, 0.3)


@dataclasses.dataclass
class BaselineResult:
    voltage_v: float
    state: None = None


class FullSpeedThenP:
    """Baseline: -U until contact, then u = -Kp (F* - F), clamped at U."""

    def __init__(self, description: GripperDescription, target_n: float) -> None:
        self.u_max = description.motor.max_voltage_v
        self.target_n = target_n
        self.contact = False
        self.filtered = None

    def step(self, m, dt_s: float) -> BaselineResult:
        forces = np.asarray(m.finger_forces_n)
        alpha = dt_s / (0.015 + dt_s)
        self.filtered = forces if self.filtered is None else \
            self.filtered + alpha * (forces - self.filtered)
        if not self.contact:
            self.contact = holding_force_n(self.filtered) > CONTACT_N
            if not self.contact:
                return BaselineResult(-self.u_max)
        u = -BASELINE_KP_V_PER_N * (self.target_n - holding_force_n(self.filtered))
        return BaselineResult(min(max(u, -self.u_max), self.u_max))


def make_sim(description, scenario: str, stiffness: float, seed: int = 0,
             start_m: float = START_M) -> Simulator:
    sc = load_scenario(scenario)
    sc = dataclasses.replace(sc, initial_opening_m=start_m, object=dataclasses.replace(
        sc.object, contact_stiffness_n_per_m=stiffness))
    return Simulator(description, sc, seed=seed)


def evaluate(force: np.ndarray, time_s: np.ndarray, target: float) -> dict:
    band = goal_band_n(target)
    final = float(force[-1])
    outside = np.abs(force - target) > band
    idx = np.flatnonzero(outside)
    if outside[-1]:
        settle = math.inf
    else:
        settle = float(time_s[idx[-1] + 1]) if idx.size else 0.0
    lower, upper = target - band, target + band
    crossings = int(np.count_nonzero(np.diff((force > lower).astype(int)) != 0)
                    + np.count_nonzero(np.diff((force > upper).astype(int)) != 0))
    return {'overshoot': max(0.0, (float(force.max()) - target) / target),
            'settle': settle, 'error': abs(final - target), 'crossings': crossings}


def run_controller(description, scenario, stiffness, target, width_m=WIDTH_M) -> dict:
    """The controller told the width (``width_m``), or not (None: it searches, from
    SEARCH_START_M: a search closes at tens of um/s)."""
    start_m = START_M if width_m is not None else SEARCH_START_M
    sim = make_sim(description, scenario, stiffness, start_m=start_m)
    loop = ClosedLoop(sim)
    for _ in range(5):
        loop.step()
    t0 = sim.time_s
    loop.trace = type(loop.trace)()
    assert loop.controller.set_force(target, expected_width_m=width_m).success
    search_s = 0.0
    if width_m is None:   # the search covers the START_M - WIDTH_M gap at its own speed
        speed = loop.controller.config.search_speed_for_m_per_s(
            target, loop.controller.model.reflected_mass_kg)
        search_s = (start_m - WIDTH_M) / speed
    loop.run(15.0 + 1.5 * search_s, until=lambda r: r.state.mode == Mode.HOLDING,
             settle_s=1.0)
    a = loop.trace.arrays()
    result = evaluate(a['force_n'].mean(axis=1), a['time_s'] - t0, target)
    result['mode'] = loop.last.state.mode.name
    return result


def run_baseline(description, scenario, stiffness, target) -> dict:
    sim = make_sim(description, scenario, stiffness)
    loop = ClosedLoop(sim, FullSpeedThenP(description, target))
    t0 = sim.time_s
    loop.run(4.0)
    a = loop.trace.arrays()
    result = evaluate(a['force_n'].mean(axis=1), a['time_s'] - t0, target)
    result['mode'] = '-'
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer cases')
    args = parser.parse_args()
    wall = time.time()
    description = GripperDescription.default()
    targets = (5.0, 25.0) if args.quick else (5.0, 12.0, 25.0)
    stiffnesses = (1e5, 5e6) if args.quick else (1e5, 1e6, 5e6)
    scenarios = ('centred', 'off_centre')
    print('goals: steady error <= max(3 %, 0.3 N); overshoot <= 10 %; at most one band '
          'crossing')
    header = (f'{"controller":12} {"scenario":10} {"k N/m":>7} {"F* N":>5} {"over %":>7} '
              f'{"settle s":>8} {"error N":>7} {"goal N":>6} {"cross":>5}  {"end mode":13} verdict')
    print(header)
    print('-' * len(header))
    def searching(description, scenario, stiffness, target):
        return run_controller(description, scenario, stiffness, target, width_m=None)
    for name, runner in (('controller', run_controller), ('no width', searching),
                         ('full+P', run_baseline)):
        for scenario in scenarios:
            for k in stiffnesses:
                for target in targets:
                    r = runner(description, scenario, k, target)
                    ok = (r['error'] <= goal_band_n(target) and r['overshoot'] <= OVERSHOOT_GOAL
                          and r['crossings'] <= 1)
                    settle = 'never' if math.isinf(r['settle']) else f'{r["settle"]:.2f}'
                    print(f'{name:12} {scenario:10} {k:7.0e} {target:5.0f} '
                          f'{100 * r["overshoot"]:7.1f} {settle:>8} {r["error"]:7.2f} '
                          f'{goal_band_n(target):6.2f} {r["crossings"]:5d}  {r["mode"]:13} '
                          f'{"meets" if ok else "MISSES"}')
    print(f'wall time {time.time() - wall:.1f} s')


if __name__ == '__main__':
    main()
