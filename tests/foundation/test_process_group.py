"""gripper up's ProcessGroup stops the nodes together, then what serves them (stop_last)."""
from __future__ import annotations

import pathlib
import sys

import pytest

from gripper_bringup.process_group import ProcessGroup, ProcessSpec, SuiteOptions, suite_processes

# Logs "<name> interrupted <t>" on SIGINT, takes 0.3 s to tear down, logs "<name> exited <t>".
PROGRAM = '''
import signal, sys, time
name, log = sys.argv[1], sys.argv[2]
def note(what):
    with open(log, 'a') as f:
        f.write(f'{name} {what} {time.time()}\\n')
signal.signal(signal.SIGINT, lambda *a: (note('interrupted'), time.sleep(0.3),
                                         note('exited'), sys.exit(0)))
open(sys.argv[3], 'w').close()
while True:
    time.sleep(0.01)
'''


def test_nodes_are_stopped_together_and_the_device_after_them(tmp_path: pathlib.Path):
    log = tmp_path / 'events.log'

    def spec(name: str, stop_last: bool = False) -> ProcessSpec:
        ready = str(tmp_path / f'{name}.ready')
        return ProcessSpec(name, [sys.executable, '-c', PROGRAM, name, str(log), ready],
                           ready_file=ready, stop_last=stop_last)

    group = ProcessGroup([spec('device', stop_last=True), spec('driver'), spec('estimator'),
                          spec('controller')], log=lambda text: None)
    group.start_all()
    group.stop_all()
    events = {}
    for line in log.read_text().splitlines():
        name, what, stamp = line.split()
        events[(name, what)] = float(stamp)
    nodes = ('driver', 'estimator', 'controller')
    # each takes 0.3 s: one at a time would be 0.9 s for the nodes alone
    assert max(events[(n, 'interrupted')] for n in nodes) < \
        min(events[(n, 'exited')] for n in nodes), 'the nodes were interrupted together'
    assert events[('device', 'interrupted')] >= max(events[(n, 'exited')] for n in nodes)
    assert all(process.poll() == 0 for process in group.processes.values())


def test_composed_suite_is_one_process_with_the_drivers_parameters(tmp_path: pathlib.Path):
    separate = suite_processes(SuiteOptions(rate_hz=1000.0), str(tmp_path))
    composed = suite_processes(SuiteOptions(rate_hz=1000.0, composed=True), str(tmp_path))
    assert [s.name for s in separate] == ['virtual_device', 'driver', 'estimator', 'controller']
    assert [s.name for s in composed] == ['virtual_device', 'composed']
    driver, one = separate[1].argv, composed[1].argv
    assert pathlib.Path(one[0]).name == 'composed'
    # the same ROS arguments as the driver's: namespace, backend, port, rate
    assert one[1:] == driver[1:]
    assert 'serial.port:=' + str(tmp_path / 'gripper_tty') in one
    assert 'rate_hz:=1000.0' in one


def test_a_plant_unit_goes_to_the_virtual_device_only(tmp_path: pathlib.Path):
    device = suite_processes(SuiteOptions(plant_unit=3), str(tmp_path))[0]
    assert device.name == 'virtual_device'
    assert device.argv[device.argv.index('--plant-unit') + 1] == '3'
    plain = suite_processes(SuiteOptions(), str(tmp_path))[0]
    assert '--plant-unit' not in plain.argv
    with pytest.raises(ValueError, match='virtual backend'):
        suite_processes(SuiteOptions(backend='sim', plant_unit=3), str(tmp_path))
