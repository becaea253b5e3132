"""The driver, estimator and controller as nodes of one process (``composed``, issue #16).

The composition must be the suite a user knows: the three node names on the graph, a move
over ``set_opening`` reaching its target on the device's own truth, a grasp whose contact the
estimator reports, and a stop by signal that leaves the motor at 0 V (the driver, built
first, is torn down last) with exit code 0.
"""
from __future__ import annotations

import math
import signal

import pytest

from gripper_msgs.msg import ContactEstimate, GripperState
from gripper_msgs.srv import SetForce, SetOpening
from support.suite import VirtualDevice, start_composed

pytestmark = pytest.mark.system
NAMESPACE = '/one'
EXIT_TIMEOUT_S = 20.0


def test_composed_suite_moves_grasps_and_stops_at_zero_volts(ros, launch):
    device = VirtualDevice(launch, '--scenario', 'centred', '--initial-opening', '0.05',
                           '--rate-hz', '500')
    processes = start_composed(ros, launch, 'backend:=serial', f'serial.port:={device.link}',
                               'rate_hz:=500.0', namespace=NAMESPACE)
    composed = processes['composed']
    names = {f'{ns.rstrip("/")}/{name}' for name, ns in ros.node.get_node_names_and_namespaces()}
    assert {f'{NAMESPACE}/gripper_driver', f'{NAMESPACE}/contact_estimator',
            f'{NAMESPACE}/gripper_controller'} <= names, sorted(names)
    state = ros.subscribe(GripperState, f'{NAMESPACE}/state', 10)
    contact = ros.subscribe(ContactEstimate, f'{NAMESPACE}/contact', 10)
    state.wait_for(lambda m: m.mode == GripperState.IDLE and math.isfinite(m.opening), 20.0,
                   'the controller idle with sensor data')

    reply = ros.call(SetOpening, f'{NAMESPACE}/set_opening', SetOpening.Request(opening=0.04))
    assert reply.success, reply.message
    state.wait_for(lambda m: m.mode == GripperState.POSITIONING and m.at_target, 20.0,
                   'the move to 40 mm at its target')
    assert device.status()['opening_m'] == pytest.approx(0.04, abs=2e-4), device.status()

    reply = ros.call(SetForce, f'{NAMESPACE}/set_force',
                     SetForce.Request(force=8.0, level=SetForce.Request.CUSTOM,
                                      expected_width=0.03))
    assert reply.success, reply.message
    state.wait_for(lambda m: m.mode == GripperState.HOLDING, 30.0, 'the grasp held')
    estimate = contact.wait_for(lambda m: m.valid and m.holding_force > 4.0, 10.0,
                                'a contact estimate of the grasp')
    assert estimate.holding_force == pytest.approx(8.0, rel=0.25), estimate

    composed.send(signal.SIGINT)
    code = composed.wait(EXIT_TIMEOUT_S)
    log = composed.log()
    assert code == 0, f'composed exited with {code}:\n{log[-3000:]}'
    assert 'Traceback' not in log, log[-3000:]
    status = device.status()
    assert status['last_command_v'] == 0.0, status
    assert status['voltage_v'] == 0.0, status
