"""Backend ``sim`` of gripper_driver: the simulator in-process, stepped in real time.

Registered through the ``gripper_driver.backends`` entry point, so the driver never imports
the simulator. Each ``poll(now)`` advances the simulator to ``now`` with the voltage last
applied held (zero-order hold, as a D/A converter holds it) and takes one sample. Like
``virtual_device`` (and a real board), the simulated board zeroes the motor ``sim.watchdog_s``
after the last voltage the driver applied, or when the voltage's lease (what was left of the
driver's command timeout) runs out: a driver process stalled for longer (a loaded machine)
does not keep the motor powered for the whole stall.
"""
from __future__ import annotations

from gripper_description.description import ParameterSpec
from gripper_driver.backend import Backend, BackendError, LinkState, TruthSnapshot
from gripper_driver.calibration import RawSample
from gripper_sim.gauges import GaugeUnit
from gripper_sim.scenario import list_scenarios, load_scenario
from gripper_sim.sensors import SensorConfig
from gripper_sim.simulator import Simulator

# Longest gap simulated in one poll: after a longer stall of the process, the simulator jumps
# (with the voltage held) rather than spending the next cycle catching up.
MAX_CATCH_UP_S = 0.5


class SimBackend(Backend):
    HAS_GROUND_TRUTH = True
    PARAMETERS = [
        ParameterSpec('sim.scenario', 'centred', 'simulated object: a scenario name of '
                      'gripper_sim (centred, off_centre, one_finger, tilted, edge_contact, none) '
                      'or a YAML file'),
        ParameterSpec('sim.seed', 0, 'random seed of the sensor noise', 0, 2 ** 31 - 1),
        ParameterSpec('sim.ideal', False, 'ideal plant: no friction, no backlash'),
        ParameterSpec('sim.unit', -1, 'simulated unit: its gauges\' imperfections (zero '
                      'offsets, placement, gauge factors, ...) are drawn from this number; '
                      '-1: the exact gauge model of SPEC §6', -1, 2 ** 31 - 1),
        ParameterSpec('sim.initial_opening_m', -1.0, 'opening at start, m (negative: the '
                      'scenario\'s)', -1.0, 0.2),
        ParameterSpec('sim.watchdog_s', 0.25, 'the simulated board zeroes the motor this long '
                      'after the last voltage applied, s (as virtual_device --watchdog-s; 0: '
                      'off)', 0.0, 10.0),
    ]

    def __init__(self, description, rate_hz, parameters) -> None:
        super().__init__(description, rate_hz, parameters)
        self.simulator: Simulator | None = None
        self._voltage_v = 0.0
        self._last_poll_s: float | None = None
        self._powered_until_s: float | None = None   # the board watchdog's deadline

    def open(self) -> None:
        name = self.parameters['sim.scenario']
        try:
            scenario = load_scenario(name)
        except (OSError, ValueError, KeyError) as error:
            raise BackendError(f'sim.scenario {name!r}: {error}; built-in scenarios: '
                               f'{list_scenarios()}') from error
        self.simulator = Simulator(
            self.description, scenario, seed=self.parameters['sim.seed'],
            ideal=self.parameters['sim.ideal'],
            gauges=GaugeUnit.numbered(self.description.beam, self.parameters['sim.unit']),
            sensor_config=SensorConfig.report_era() if self.parameters['sim.unit'] >= 0 else None)
        initial = self.parameters['sim.initial_opening_m']
        if initial >= 0.0:
            self.simulator.reset(initial)
        self._last_poll_s = None

    def close(self) -> None:
        self._voltage_v = 0.0

    def poll(self, now_s: float) -> list[RawSample]:
        simulator = self.simulator
        if simulator is None:
            return []
        if self._last_poll_s is not None:
            elapsed = min(max(0.0, now_s - self._last_poll_s), MAX_CATCH_UP_S)
            powered = elapsed if self._powered_until_s is None else \
                self._powered_until_s - self._last_poll_s
            self._voltage_v = simulator.advance_powered(self._voltage_v, elapsed, powered)
        self._last_poll_s = now_s
        return [simulator.sample(now_s)]

    def apply_voltage(self, voltage_v: float, lease_s: float | None = None) -> None:
        """Hold ``voltage_v`` until the lease or the board's watchdog runs out."""
        self._voltage_v = voltage_v
        watchdog_s = self.parameters['sim.watchdog_s']
        limits = [limit for limit in (lease_s, watchdog_s if watchdog_s > 0.0 else None)
                  if limit is not None]
        if limits and self._last_poll_s is not None:
            self._powered_until_s = self._last_poll_s + min(limits)

    def link_state(self) -> LinkState:
        return LinkState(connected=self.simulator is not None,
                         detail='in-process simulator' if self.simulator else 'not opened')

    def ground_truth(self) -> TruthSnapshot | None:
        if self.simulator is None:
            return None
        truth = self.simulator.truth
        return TruthSnapshot(
            opening_m=truth.opening_m, opening_rate_m_per_s=truth.velocity_m_per_s,
            current_a=truth.current_a, voltage_v=truth.voltage_v,
            in_contact=tuple(bool(c) for c in truth.in_contact),
            force_n=tuple(tuple(map(float, f)) for f in truth.force_n),
            location_m=tuple(tuple(map(float, loc)) for loc in truth.location_m),
            strain=tuple(map(float, truth.strain)), scenario=self.simulator.scenario.name)
