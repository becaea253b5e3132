"""Run :class:`gripper_control.blocked_gain.BlockedGainRun` on a simulated motor (tests, bench).

The simulator runs a description whose motor torque constant differs from the suite's
(``gripper_sim.units.scaled(description, s, s, s)``: its blocked force per volt, eq. 2.15 at
s = 0, c1 and c2 scaled with it) with its own Coulomb friction; the run reads
the holding force as the controller does: the gauges through the driver's calibration and
eq. 4.45 on the suite's description.
"""
from __future__ import annotations

import dataclasses

from gripper_control.controller import holding_force_n, measurement_from_sample
from gripper_driver.calibration import Calibration
from gripper_estimation.beam import BeamSections
from gripper_sim.plant import PlantConfig
from gripper_sim.scenario import load_scenario
from gripper_sim.simulator import Simulator

PERIOD_S = 0.002


def run_on(description, unit, friction_n: float, run, *, scenario: str = 'centred',
           start_m: float = 0.0301, seed: int = 1) -> list[float]:
    """Drive the simulated ``unit`` with the run's voltages until it ends; the voltages."""
    sim = Simulator(unit, dataclasses.replace(load_scenario(scenario),
                                              initial_opening_m=start_m),
                    seed=seed, plant_config=PlantConfig(coulomb_friction_n=friction_n))
    calibration = Calibration(description.potentiometer, description.bridge)
    sections = BeamSections.from_params(description.beam)
    voltages = []
    while sim.time_s < 30.0:
        measurement = measurement_from_sample(calibration.apply(sim.sample()), sections)
        voltage = run.voltage(measurement.stamp_s, holding_force_n(measurement.finger_forces_n))
        if voltage is None:
            return voltages
        voltages.append(voltage)
        sim.advance(voltage, PERIOD_S)
    raise AssertionError('the run did not end')
