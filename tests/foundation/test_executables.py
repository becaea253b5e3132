"""Each executable starts, declares its parameters from the description, and exits on SIGINT."""
from __future__ import annotations

import signal

import pytest

from support.processes import wait_until
from support.suite import start_refused

pytestmark = pytest.mark.system

NODES = [('driver', '/gripper_driver'), ('controller', '/gripper_controller'),
         ('estimator', '/contact_estimator')]


@pytest.mark.parametrize('executable,node', NODES)
def test_node_declares_description_and_exits_cleanly(ros, launch, executable, node):
    process = launch(executable)
    ros.wait_for_node(node, process=process)
    from rcl_interfaces.srv import DescribeParameters
    reply = ros.call(DescribeParameters, f'{node}/describe_parameters',
                     DescribeParameters.Request(names=['motor.max_voltage_v',
                                                       'beam.youngs_modulus_pa']))
    voltage, modulus = reply.descriptors
    assert voltage.floating_point_range[0].to_value == pytest.approx(24.0)
    assert voltage.read_only and 'U' in voltage.description
    assert modulus.floating_point_range[0].from_value > 0.0
    process.send(signal.SIGINT)
    assert process.wait(15.0) == 0


@pytest.mark.parametrize('executable', ['driver', 'controller', 'estimator'])
def test_bad_parameter_is_refused_at_start_up_naming_the_bound(launch, executable):
    process = start_refused(launch, executable, 'motor.max_voltage_v:=30.0')
    assert process.process.returncode == 2
    log = process.log()
    assert 'motor.max_voltage_v' in log and '24.0' in log


def test_virtual_device_exits_cleanly(launch):
    """SIGINT once it serves its pty: exit 0. (Judged on a device that serves: a SIGINT one
    second after the start once met it still building the plant's matrices, under one busy
    core; it now takes that as a stop too.)"""
    process = launch('virtual_device')
    wait_until(lambda: 'serving' in process.log() or not process.alive(), 30.0,
               'virtual_device serving')
    assert process.alive(), process.log()
    process.send(signal.SIGINT)
    assert process.wait(15.0) == 0, process.log()
    assert 'Traceback' not in process.log()


@pytest.mark.parametrize('executable', ['driver', 'controller', 'estimator'])
def test_an_unknown_executor_is_refused_at_start_up(launch, executable):
    """GRIPPER_EXECUTOR names the executor (gripper_common.node_runner); a typo is refused,
    naming the choices, before the node joins the graph."""
    process = launch(executable, env={'GRIPPER_EXECUTOR': 'evnets'})
    assert process.wait(30.0) == 2, process.log()
    log = process.log()
    assert "GRIPPER_EXECUTOR='evnets'" in log and "'events', 'single'" in log, log


def _blocked_signals(pid: int) -> int:
    """The signal mask of ``pid`` (/proc/PID/status SigBlk), 0 once it is gone."""
    try:
        with open(f'/proc/{pid}/status') as status:
            return next(int(line.split()[1], 16) for line in status
                        if line.startswith('SigBlk:'))
    except (OSError, StopIteration):
        return 0


@pytest.mark.parametrize('executable', ['driver', 'controller', 'estimator'])
def test_a_stop_during_the_imports_is_a_clean_stop(launch, executable):
    """SIGINT while the node still imports (its entry holds the signal from its first line,
    gripper_common.stop_signals.run_held): exit 0 without a traceback, not a
    KeyboardInterrupt out of an import."""
    process = launch(executable)
    sigint_bit = 1 << (signal.SIGINT - 1)
    wait_until(lambda: _blocked_signals(process.pid) & sigint_bit or not process.alive(), 10.0,
               f'{executable} holding SIGINT')
    process.send(signal.SIGINT)
    assert process.wait(30.0) == 0, process.log()
    assert 'Traceback' not in process.log(), process.log()
