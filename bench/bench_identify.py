"""Plant identification on simulated units the suite is not told (issue 19).

For each seeded unit (gripper_sim.units: c1 and c2 within +/-20 % of the description,
Coulomb friction 5-20 N, viscous 1000-4000 N s/m, backlash 20-100 um), in simulated time:

1. the identification: the controller runs the excitation plan on the unit with the fingers
   free (GripperController.identify, the path of `gripper identify`). The record, through
   the driver's calibration, is fitted (gripper_control.identification), and the identified
   c1, c2, friction voltage and backlash are printed against the unit's truth, with their
   standard deviations and the time the procedure took (plan plus fit, wall time of the fit);
2. positioning on the unit, closing moves of 0.5-7 cm from the open end. The time-optimal
   controller runs once on the description's nominal constants and once on the identified
   ones. Each settle time (within 0.1 mm from then on) is divided by T* of the true unit:
   the minimum time of eq. 3.17 with the unit's own c1 and effective c2 (support.minimum_time,
   not gripper_control). Overshoot is printed too.

    .venv/bin/python bench/bench_identify.py [--units 10] [--quick]
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import time

import common  # noqa: F401  (puts tests/ on the path)

from gripper_control.controller import GripperController
from gripper_control.modes import Mode
from gripper_control.time_optimal import PlantModel
from gripper_description.description import GripperDescription
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator
from gripper_sim.units import PlantUnit
from support.closed_loop import ClosedLoop, closing_move
from support.minimum_time import rest_to_rest

MOVES_M = (0.005, 0.01, 0.02, 0.05, 0.07)
SETTLE_BAND_M = 0.1e-3
GOALS = {'c1': 0.03, 'c2': 0.03, 'friction': 0.10, 'ratio': 1.10, 'procedure_s': 30.0}


def identify(description, unit: PlantUnit, seed: int):
    """The controller's identification on the unit from 4 cm: (result, plan seconds, fit
    seconds of wall time)."""
    scenario = dataclasses.replace(load_scenario('none'), initial_opening_m=0.04)
    sim = Simulator(unit.description, scenario, seed=seed, plant_config=unit.plant)
    loop = ClosedLoop(sim, GripperController(description), record=False)
    loop.run(0.5)
    controller = loop.controller
    reply = controller.identify()
    assert reply.success, reply.message
    start_s = sim.time_s
    loop.run(60.0, until=lambda r: r.state.mode != Mode.IDENTIFYING)
    plan_s = sim.time_s - start_s
    started = time.monotonic()
    result = controller.identification.fit(controller.model)
    return result, plan_s, time.monotonic() - started


def move_ratio(description, unit: PlantUnit, model: PlantModel, distance_m: float,
               seed: int) -> tuple[float, float]:
    truth = unit.truth()
    t_star, _ = rest_to_rest(truth.c1_m_per_v_s2, truth.c2_per_s,
                             description.motor.max_voltage_v, distance_m)
    sim = Simulator(unit.description, load_scenario('none'), seed=seed,
                    plant_config=unit.plant)
    move = closing_move(sim, GripperController(description, model=model), distance_m,
                        1.5 * t_star + 1.0)
    return move.settle_s(SETTLE_BAND_M) / t_star, move.overshoot_m()


def error(value: float, true: float) -> float:
    return value / true - 1.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--units', type=int, default=10)
    parser.add_argument('--quick', action='store_true', help='3 units, moves of 1 and 5 cm')
    args = parser.parse_args()
    units = 3 if args.quick else args.units
    moves = (0.01, 0.05) if args.quick else MOVES_M
    description = GripperDescription.default()
    nominal = PlantModel.from_description(description)
    print(f'identification on {units} units (seeds 0-{units - 1}); nominal c1 '
          f'{nominal.c1_m_per_v_s2 * 1e3:.3f} mm/(V s^2), c2 {nominal.c2_per_s:.2f} 1/s')
    worst = {'c1': 0.0, 'c2': 0.0, 'friction': 0.0, 'procedure_s': 0.0}
    ratios = {'nominal': [], 'identified': []}
    for seed in range(units):
        unit = PlantUnit.draw(description, seed)
        truth = unit.truth()
        fit, plan_s, fit_s = identify(description, unit, seed)
        e1 = error(fit.c1_m_per_v_s2.value, truth.c1_m_per_v_s2)
        e2 = error(fit.c2_per_s.value, truth.c2_per_s)
        ef = error(fit.friction_voltage_v.value, truth.friction_voltage_v)
        worst['c1'] = max(worst['c1'], abs(e1))
        worst['c2'] = max(worst['c2'], abs(e2))
        worst['friction'] = max(worst['friction'], abs(ef))
        worst['procedure_s'] = max(worst['procedure_s'], plan_s + fit_s)
        print(f'\nunit {seed}: c1 x{unit.c1_scale:.3f}, c2 x{unit.c2_scale:.3f} of nominal; '
              f'friction {unit.plant.coulomb_friction_n:.1f} N, viscous '
              f'{unit.plant.viscous_friction_n_s_per_m:.0f} N s/m, backlash '
              f'{unit.plant.backlash_m * 1e6:.0f} um')
        print(f'  c1 {fit.c1_m_per_v_s2.value * 1e3:.4f} +/- '
              f'{fit.c1_m_per_v_s2.stddev * 1e3:.4f} (true {truth.c1_m_per_v_s2 * 1e3:.4f}, '
              f'{e1:+.2%});  c2 {fit.c2_per_s.value:.3f} +/- {fit.c2_per_s.stddev:.3f} '
              f'(true {truth.c2_per_s:.3f}, {e2:+.2%})')
        print(f'  friction {fit.friction_voltage_v.value:.3f} +/- '
              f'{fit.friction_voltage_v.stddev:.3f} V (true {truth.friction_voltage_v:.3f}, '
              f'{ef:+.1%});  backlash {fit.backlash_m.value * 1e6:.1f} +/- '
              f'{fit.backlash_m.stddev * 1e6:.1f} um (true {truth.backlash_m * 1e6:.1f}); '
              f'procedure {plan_s:.1f} s + fit {fit_s:.1f} s')
        model = fit.model(nominal)
        for name, used in (('nominal', nominal), ('identified', model)):
            row = [move_ratio(description, unit, used, d, seed) for d in moves]
            ratios[name].extend(r for r, _ in row)
            print(f'  settle / T* ({name:10s}): ' + '  '.join(
                f'{d * 100:g} cm {r:.3f}' + (f' (overshoot {o * 1e3:.2f} mm)' if o > 1e-4
                                             else '')
                for d, (r, o) in zip(moves, row, strict=True)))
    print('\nsummary')
    for key in ('c1', 'c2', 'friction'):
        print(f'  worst |error| {key:9s} {worst[key]:.2%}  (goal {GOALS[key]:.0%}): '
              f'{"met" if worst[key] <= GOALS[key] else "NOT met"}')
    print(f'  longest procedure {worst["procedure_s"]:.1f} s (goal {GOALS["procedure_s"]:.0f} s)')
    for name, values in ratios.items():
        finite = [v for v in values if math.isfinite(v)]
        print(f'  settle / T* of the true unit, {name:10s}: worst {max(values):.3f}, mean '
              f'{sum(finite) / max(len(finite), 1):.3f} over {len(values)} moves '
              f'(goal <= {GOALS["ratio"]:.2f})')


if __name__ == '__main__':
    main()
