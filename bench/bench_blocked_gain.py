"""The blocked force per volt from a voltage ramp on a rigid object (printed, not asserted).

For motors whose torque constant is 0.85, 1.0 and 1.15 of the description's (so is their
blocked force per volt G_b, eq. 2.15 at s = 0) with 5-20 N of Coulomb friction, three seeds
each: gripper_control.blocked_gain's run on the simulator (support/blocked_run.py, the gauges
through the driver's calibration), from 0.1 mm before the centred 3 cm object (1e6 N/m). It
prints the fitted G_b and friction voltage against the motor's truth, the time from the run's
start and the fit's residual. The baseline, in the same loop: the description's 18.07 N/V,
which the force regulator reads today, against the same truth.

Run: (after make setup)
     .venv/bin/python bench/bench_blocked_gain.py
"""
from __future__ import annotations

from common import REPO  # noqa: F401 (puts tests/ on sys.path, for support.blocked_run)

from gripper_control.blocked_gain import BlockedGainPlan, BlockedGainRun
from gripper_description.description import GripperDescription
from support.blocked_run import PERIOD_S, run_on, unit_with_torque

CASES = ((0.85, 20.0), (1.0, 10.0), (1.15, 5.0))   # torque constant scale, friction N
SEEDS = (1, 2, 3)


def main() -> None:
    description = GripperDescription.default()
    nominal = description.blocked_force_n_per_v
    worst_fit, worst_nominal = 0.0, 0.0
    print(f'description G_b {nominal:.3f} N/V')
    for scale, friction_n in CASES:
        unit = unit_with_torque(description, scale)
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


if __name__ == '__main__':
    main()
