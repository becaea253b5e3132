"""An outside tester on one running suite: processes killed and restarted, the serial link cut,
garbage fed to the driver, all while the gripper moves or holds an object.

The test does not state what the suite does about each disruption (test_fault_injection does
that, one fault at a time); it drives a seeded random sequence of them back to back and lets
the safety monitor judge, with the device's truth (voltage, force on the object): the voltage
never beyond 24 V, zero within the command timeout of the last command, no motion commanded in
FAULT, the holding force within 110 % of the maximum and a held grasp never released except by
a set_opening. After each round the suite must come back (all processes up, IDLE, a move
accepted and carried out).
"""
from __future__ import annotations

import random
import time

import pytest

from gripper_msgs.msg import GripperState
from support.processes import wait_until
from support.reliability import START_M

pytestmark = pytest.mark.system

ROUNDS = 6
SEED = 1990
FAR_M = 0.060
PROCESSES = ('controller', 'estimator', 'driver')


def _kill(rig, name: str) -> None:
    rig.processes[name].kill()
    time.sleep(1.0)
    rig.restart(name)


def _link_cut(rig, _name: str) -> None:
    rig.device.control('link_cut 1.5')
    time.sleep(2.5)


def _garbage(rig, _name: str) -> None:
    for injection in ('garbage 500', 'truncate 20', 'bad_checksum 20', 'garbage 2000'):
        rig.device.control(injection)
        time.sleep(0.2)
    time.sleep(0.5)


def _pause(rig, _name: str) -> None:
    rig.device.control('pause 0.6')
    time.sleep(1.5)


DISRUPTIONS = {'kill': _kill, 'link_cut': _link_cut, 'garbage': _garbage, 'pause': _pause}


def _set_up(rig, situation: str) -> None:
    """Put the gripper in ``situation``: moving away from the object, or holding it."""
    if situation == 'holding':
        rig.gripper.grasp(rig.device)
        return
    reply = rig.gripper.set_opening(FAR_M)
    assert reply.success, reply.message
    wait_until(lambda: rig.device.status()['opening_m'] > START_M + 2e-3, 5.0,
               'the move under way')


def _bring_back(rig) -> None:
    """Every process alive, the controller out of FAULT, then back at the start: IDLE, 0 V."""
    for name in PROCESSES:
        assert rig.processes[name].alive(), f'{name} died: {rig.processes[name].log()[-1500:]}'
    rig.recover()
    assert rig.gripper.mode() == GripperState.IDLE, rig.gripper.describe()


def test_disruptions_back_to_back_break_no_invariant(suite, safety_monitor):
    rng = random.Random(SEED)
    plan = [(rng.choice(('moving', 'holding')), rng.choice(sorted(DISRUPTIONS)),
             rng.choice(PROCESSES)) for _ in range(ROUNDS)]
    # Each kind of disruption at least once, whatever the seed draws.
    kinds = [kind for _, kind, _ in plan]
    plan += [('holding', kind, 'driver') for kind in sorted(DISRUPTIONS) if kind not in kinds]
    done = []
    for situation, kind, name in plan:
        _set_up(suite, situation)
        DISRUPTIONS[kind](suite, name)
        done.append(f'{situation}: {kind}' + (f' {name}' if kind == 'kill' else ''))
        _bring_back(suite)
    suite.notes.append('; '.join(done))
    assert safety_monitor.samples > 0, 'the monitor saw the sensors'
    safety_monitor.check()
