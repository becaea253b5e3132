"""Plant identification on simulated units the suite is not told (issue 19).

For each seeded unit (gripper_sim.units: c1 and c2 within +/-20 % of the description,
Coulomb friction 5-20 N, viscous 1000-4000 N s/m, backlash 20-100 um, end stops read 4-16 and
1007-1019 counts), in simulated time:

1. the identification: the controller runs the excitation plan on the unit with the fingers
   free, then the end-stop check (GripperController.identify, the path of `gripper identify`),
   reading the unit through the description's nominal potentiometer line as the driver does.
   The record is fitted (gripper_control.identification): the identified c1, c2, friction
   voltage and backlash are printed against the unit's truth with their standard deviations,
   then the potentiometer line through the stops against the unit's, the sweep's gain ratio
   (measured / the unit's linear model) and the time the procedure took (the end-stop search
   simulated, the fit beside it in wall time);
2. positioning on the unit, closing moves of 0.5-7 cm from the open end. The time-optimal
   controller runs once as shipped (the description's constants and potentiometer line) and
   once as the params file leaves it (identified c1, c2; the checked line). Each settle time
   (within 0.1 mm from then on) is divided by T* of the true unit: the minimum time of eq.
   3.17 with the unit's own c1 and effective c2 (support.minimum_time, not gripper_control).
   The settle is judged where the controller believes the target is (the true opening its
   line reads as the target), so that it measures the motion; how far that is from the
   asked opening (the line's error) is printed as "placed", with any overshoot.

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
    """The controller's identification on the unit from 4 cm: (result, seconds the procedure
    took, wall seconds of the fit). The fit starts when the plan ends and runs while the end
    stops are searched (as in gripper_control.identification_endpoint): the procedure ends
    at the later of the search's end (simulated) and the plan's end plus the fit (wall)."""
    scenario = dataclasses.replace(load_scenario('none'), initial_opening_m=0.04)
    sim = Simulator(unit.description, scenario, seed=seed, plant_config=unit.plant)
    loop = ClosedLoop(sim, GripperController(description), record=False,
                      description=description)
    loop.run(0.5)
    controller = loop.controller
    reply = controller.identify()
    assert reply.success, reply.message
    start_s = sim.time_s
    run = controller.identification
    loop.run(20.0, until=lambda r: run.plan_done)
    plan_s = sim.time_s - start_s
    started = time.monotonic()
    plan_fit = run.fit_plan(controller.model)
    fit_s = time.monotonic() - started
    loop.run(60.0, until=lambda r: r.state.mode != Mode.IDENTIFYING)
    procedure_s = max(sim.time_s - start_s, plan_s + fit_s)
    return plan_fit.through(run.check), procedure_s, fit_s


def move_ratio(description, unit: PlantUnit, model: PlantModel, distance_m: float,
               seed: int) -> tuple[float, float, float]:
    """(settle / T*, overshoot m, placement error m) of one closing move by a controller on
    ``description`` and ``model`` (module docstring, 2)."""
    truth = unit.truth()
    t_star, _ = rest_to_rest(truth.c1_m_per_v_s2, truth.c2_per_s,
                             description.motor.max_voltage_v, distance_m)
    sim = Simulator(unit.description, load_scenario('none'), seed=seed,
                    plant_config=unit.plant)
    move = closing_move(sim, GripperController(description, model=model), distance_m,
                        1.5 * t_star + 1.0, description=description)
    # the true opening that this line reads as the target
    believed = dataclasses.replace(move, target_m=truth.potentiometer.opening_m(
        description.potentiometer.counts(move.target_m)))
    return (believed.settle_s(SETTLE_BAND_M) / t_star, believed.overshoot_m(),
            believed.target_m - move.target_m)


def error(value: float, true: float) -> float:
    return value / true - 1.0


def print_potentiometer(check, true_line, worst: dict) -> None:
    """The line through the stops against the unit's, at both ends of the stroke."""
    if not check.complete:
        print(f'  potentiometer: {check.summary()}')
        return
    per_count, per_count_sd, offset, offset_sd = check.line()
    ends = [stop.opening_m for stop in (check.closed, check.open)]
    line_error = max(abs(check.checked_line().opening_m(true_line.counts(x)) - x) for x in ends)
    worst['line_m'] = max(worst['line_m'], line_error)
    print(f'  potentiometer: {per_count * 1e6:.4f} +/- {per_count_sd * 1e6:.4f} um/count '
          f'(true {true_line.metres_per_count * 1e6:.4f}), offset {offset * 1e3:.4f} +/- '
          f'{offset_sd * 1e3:.4f} mm (true {true_line.offset_m * 1e3:.4f}); worst error over '
          f'the stroke {line_error * 1e6:.1f} um; nominal line off by '
          f'{check.nominal_error_m(check.closed) * 1e3:+.2f} / '
          f'{check.nominal_error_m(check.open) * 1e3:+.2f} mm at the stops')


def print_sweep(sweep, truth) -> None:
    """Measured and identified-model gain over the unit's linear c1 / (s (s + c2))."""
    def linear(f_hz: float) -> float:
        w = 2 * math.pi * f_hz
        return truth.c1_m_per_v_s2 / (w * math.hypot(w, truth.c2_per_s))
    print('  sweep gain / the unit\'s linear model: ' + '  '.join(
        f'{p.frequency_hz:g} Hz {p.gain_m_per_v / linear(p.frequency_hz):.3f} (model '
        f'{p.model_gain_m_per_v / linear(p.frequency_hz):.3f})' for p in sweep))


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
    worst = {'c1': 0.0, 'c2': 0.0, 'friction': 0.0, 'procedure_s': 0.0, 'line_m': 0.0}
    ratios = {'nominal': [], 'identified': []}
    placed = {'nominal': 0.0, 'identified': 0.0}
    for seed in range(units):
        unit = PlantUnit.draw(description, seed)
        truth = unit.truth()
        fit, procedure_s, fit_s = identify(description, unit, seed)
        e1 = error(fit.c1_m_per_v_s2.value, truth.c1_m_per_v_s2)
        e2 = error(fit.c2_per_s.value, truth.c2_per_s)
        ef = error(fit.friction_voltage_v.value, truth.friction_voltage_v)
        worst['c1'] = max(worst['c1'], abs(e1))
        worst['c2'] = max(worst['c2'], abs(e2))
        worst['friction'] = max(worst['friction'], abs(ef))
        worst['procedure_s'] = max(worst['procedure_s'], procedure_s)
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
              f'procedure {procedure_s:.1f} s (fit {fit_s:.1f} s of it, beside the stops)')
        print_potentiometer(fit.potentiometer, truth.potentiometer, worst)
        print_sweep(fit.sweep, truth)
        checked = dataclasses.replace(description, potentiometer=fit.potentiometer
                                      .checked_line())
        for name, suite, used in (('nominal', description, nominal),
                                  ('identified', checked, fit.model(nominal))):
            row = [move_ratio(suite, unit, used, d, seed) for d in moves]
            ratios[name].extend(r for r, _, _ in row)
            placed[name] = max(placed[name], *(abs(e) for _, _, e in row))
            print(f'  settle / T* ({name:10s}): ' + '  '.join(
                f'{d * 100:g} cm {r:.3f}' + (f' (overshoot {o * 1e3:.2f} mm)' if o > 1e-4
                                             else '')
                for d, (r, o, _) in zip(moves, row, strict=True)))
            print(f'  {"placed":>24s}: ' + '  '.join(
                f'{d * 100:g} cm {e * 1e3:+.3f} mm' for d, (_, _, e) in
                zip(moves, row, strict=True)))
    print('\nsummary')
    for key in ('c1', 'c2', 'friction'):
        print(f'  worst |error| {key:9s} {worst[key]:.2%}  (goal {GOALS[key]:.0%}): '
              f'{"met" if worst[key] <= GOALS[key] else "NOT met"}')
    print(f'  longest procedure {worst["procedure_s"]:.1f} s (goal {GOALS["procedure_s"]:.0f} s)')
    print(f'  worst checked potentiometer line error over the stroke '
          f'{worst["line_m"] * 1e6:.1f} um')
    for name, values in ratios.items():
        finite = [v for v in values if math.isfinite(v)]
        never = len(values) - len(finite)
        print(f'  settle / T* of the true unit, {name:10s}: worst {max(finite):.3f}, mean '
              f'{sum(finite) / max(len(finite), 1):.3f} over {len(finite)} moves '
              f'(goal <= {GOALS["ratio"]:.2f}); worst placement {placed[name] * 1e3:.3f} mm'
              + (f'; {never} moves never settle (the target its line reads lies beyond the '
                 'closed stop)' if never else ''))


if __name__ == '__main__':
    main()
