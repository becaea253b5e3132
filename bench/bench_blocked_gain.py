"""The blocked force per volt from a voltage ramp on a rigid object (printed, not asserted).

1. The ramp alone. For motors whose torque constant is 0.85, 1.0 and 1.15 of the
   description's (so is their blocked force per volt G_b, eq. 2.15 at s = 0) with 5-20 N of
   Coulomb friction, three seeds each: gripper_control.blocked_gain's run on the simulator
   (support/blocked_run.py, the gauges through the driver's calibration), from 0.1 mm before
   the centred 3 cm object (1e6 N/m). It prints the fitted G_b and friction voltage against
   the motor's truth, the time from the run's start and the fit's residual. The baseline, in
   the same loop: the description's 18.07 N/V, which the force regulator reads unless told,
   against the same truth.

2. The controller's path (GripperController.identify_blocked, what `gripper identify --blocked`
   runs) on the seeded units of gripper_sim.units (their G_b within +/-15 % of the
   description's, with their own c1, c2, friction and backlash), from a 5 N hold on the same
   object: the fitted G_b against the unit's, with the fit's standard deviation, and the
   ramp's duration.

3. What it changes: grasps at 5, 10 and 25 N with the expected width, from 3.6 cm, by a
   controller (a) as shipped: the description's constants and potentiometer line; (b) as the
   free identification's params file leaves it: the unit's c1, c2 and line (the truth, which
   bench_identify.py finds within 0.7 %) and the description's G_b; (c) the same with the
   identified G_b. Printed: the time to HOLDING, the true force held and its peak on the way.

Run: (after make setup)
     .venv/bin/python bench/bench_blocked_gain.py [--units 10]
"""
from __future__ import annotations

import argparse
import dataclasses

from common import REPO  # noqa: F401 (puts tests/ on sys.path, for support.blocked_run)

from gripper_control.blocked_gain import BlockedGainPlan, BlockedGainRun
from gripper_control.modes import Mode
from gripper_control.time_optimal import PlantModel
from gripper_description.description import GripperDescription
from gripper_sim.units import PlantUnit, scaled
from support import closed_loop
from support.blocked_run import PERIOD_S, run_on
from support.closed_loop import ClosedLoop

CASES = ((0.85, 20.0), (1.0, 10.0), (1.15, 5.0))   # torque constant scale, friction N
SEEDS = (1, 2, 3)
GRASP_FORCES_N = (5.0, 10.0, 25.0)
START_M, WIDTH_M = 0.036, 0.03


def unit_loop(description, seed: int, model: PlantModel, line=None) -> ClosedLoop:
    """Unit ``seed`` before the centred object under a controller on ``model``, the driver
    reading the potentiometer through ``line`` (default the description's)."""
    return closed_loop.unit_loop(description, seed, START_M, 'centred', model=model,
                                 line=line)[1]


def grasp(loop: ClosedLoop, force_n: float) -> tuple[float, float, float]:
    """set_force with the expected width: (s to HOLDING, true force held, true peak)."""
    sim = loop.sim
    assert loop.controller.set_force(force_n, expected_width_m=WIDTH_M).success
    start_s, peak = sim.time_s, [0.0]

    def held(result) -> bool:
        peak[0] = max(peak[0], float(sim.truth.force_n[:, 2].max()))
        return result.state.mode == Mode.HOLDING
    loop.run(60.0, until=held)
    return sim.time_s - start_s, float(sim.truth.force_n[:, 2].max()), peak[0]


def ramp_alone(description) -> None:
    nominal = description.blocked_force_n_per_v
    worst_fit, worst_nominal = 0.0, 0.0
    print(f'description G_b {nominal:.3f} N/V')
    for scale, friction_n in CASES:
        unit = scaled(description, scale, scale, scale)   # the torque constant alone
        true_gain = unit.blocked_force_n_per_v
        true_friction_v = friction_n / true_gain
        for seed in SEEDS:
            # the free identification's friction voltage starts the plan: here the truth,
            # 10 % high
            run = BlockedGainRun(BlockedGainPlan.above_friction(1.1 * true_friction_v))
            voltages = run_on(description, unit, friction_n, run, seed=seed)
            fit = run.fit()
            error = fit.gain_n_per_v.value / true_gain - 1.0
            nominal_error = nominal / true_gain - 1.0
            worst_fit = max(worst_fit, abs(error))
            worst_nominal = max(worst_nominal, abs(nominal_error))
            print(f'k_i x{scale:.2f}, {friction_n:4.1f} N, seed {seed}: G_b '
                  f'{fit.gain_n_per_v.value:.3f} (true {true_gain:.3f}, {error:+.2%}; the '
                  f'description {nominal_error:+.1%}); friction voltage '
                  f'{fit.friction_voltage_v.value:.3f} V (true {true_friction_v:.3f}); '
                  f'{len(voltages) * PERIOD_S:.1f} s, {fit.samples} samples, residual '
                  f'{fit.residual_rms_n:.2f} N rms')
    print(f'worst |error| of G_b: fitted {worst_fit:.2%}, the description {worst_nominal:.1%}')


def on_units(description, units: int) -> None:
    nominal_model = PlantModel.from_description(description)
    worst = {'fit': 0.0, 'nominal': 0.0, 'ramp_s': 0.0}
    cases = ('as shipped', 'description G_b', 'identified G_b')
    times = {name: [] for name in cases}
    peaks = {name: 0.0 for name in cases}
    for seed in range(units):
        unit = PlantUnit.draw(description, seed)
        truth = unit.truth()
        true_model = dataclasses.replace(nominal_model, c1_m_per_v_s2=truth.c1_m_per_v_s2,
                                         c2_per_s=truth.c2_per_s)
        loop = unit_loop(description, seed, true_model, truth.potentiometer)
        grasp(loop, 5.0)
        controller = loop.controller
        assert controller.identify_blocked().success
        start_s = loop.sim.time_s
        loop.run(30.0, until=lambda r: r.state.mode != Mode.IDENTIFYING)
        ramp_s = loop.sim.time_s - start_s
        fit = controller.blocked_identification.fit()
        gain, true_gain = fit.gain_n_per_v, truth.blocked_force_n_per_v
        error, nominal_error = gain.value / true_gain - 1.0, nominal_model.blocked_force_n_per_v \
            / true_gain - 1.0
        worst['fit'] = max(worst['fit'], abs(error))
        worst['nominal'] = max(worst['nominal'], abs(nominal_error))
        worst['ramp_s'] = max(worst['ramp_s'], ramp_s)
        print(f'\nunit {seed}: G_b x{unit.blocked_gain_scale:.3f}; identified {gain.value:.3f} '
              f'+/- {gain.stddev:.3f} N/V (true {true_gain:.3f}, {error:+.2%}; the description '
              f'{nominal_error:+.1%}); ramp {ramp_s:.1f} s, {fit.samples} samples')
        models = {'as shipped': nominal_model, 'description G_b': true_model,
                  'identified G_b': dataclasses.replace(true_model,
                                                        blocked_force_n_per_v=gain.value)}
        for name, model in models.items():
            line = None if name == 'as shipped' else truth.potentiometer
            cells = []
            for force_n in GRASP_FORCES_N:
                took_s, held_n, peak_n = grasp(unit_loop(description, seed, model, line),
                                               force_n)
                times[name].append(took_s)
                peaks[name] = max(peaks[name], peak_n / force_n)
                cells.append(f'{force_n:4.0f} N: {took_s:5.2f} s, held {held_n:5.2f}, peak '
                             f'{peak_n:5.2f}')
            print(f'  {name:15s}: ' + ' | '.join(cells))
    print('\nsummary')
    print(f'  worst |error| of G_b: identified {worst["fit"]:.2%}, the description '
          f'{worst["nominal"]:.1%}; longest ramp {worst["ramp_s"]:.1f} s')
    for name, spent in times.items():
        print(f'  {name:15s}: time to HOLDING mean {sum(spent) / len(spent):.2f} s, longest '
              f'{max(spent):.2f} s over {len(spent)} grasps; worst peak / target '
              f'{peaks[name]:.2f}')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--units', type=int, default=10)
    args = parser.parse_args()
    description = GripperDescription.default()
    print('1. the ramp alone')
    ramp_alone(description)
    print(f'\n2-3. identify_blocked on {args.units} units, then grasps')
    on_units(description, args.units)


if __name__ == '__main__':
    main()
