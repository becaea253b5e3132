"""`gripper identify --blocked` on a simulated unit the suite is not told (issue 19), over the
serial path: the blocked force per volt (eq. 2.15 at s = 0) from a hold on the rigid object.

virtual_device runs plant unit 5 of gripper_sim.units (its motor's blocked force per volt 14 %
below the description's) with the centred 3 cm object behind the pty; the serial driver, the
estimator and the controller run on the description's constants. After a 5 N grasp the command
ramps the held force up by 20 N, prints the fit and adds it to a params file that already
holds a free identification's c1 and c2; the controller started again on that file says it
controls with the identified value. The test alone knows the unit's truth.
"""
from __future__ import annotations

import subprocess

import pytest
import yaml

from gripper_description.description import GripperDescription
from gripper_msgs.msg import GripperState
from gripper_sim.units import PlantUnit
from support.processes import executable
from support.reliability import Gripper, ros_now, watched_serial_suite
from support.suite import launch_controller, ready_all

pytestmark = pytest.mark.system

UNIT = 5
CONTROLLER = '/**/gripper_controller'


def _gripper(*args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([executable('gripper'), '--namespace', '/', *args],
                          capture_output=True, text=True, timeout=timeout_s)


def test_identify_blocked_finds_the_units_gain_and_keeps_the_file(ros, launch, safety_monitor,
                                                                 tmp_path):
    truth = PlantUnit.draw(GripperDescription.default(), UNIT).truth()
    nominal = GripperDescription.default().blocked_force_n_per_v
    assert abs(truth.blocked_force_n_per_v / nominal - 1.0) > 0.1
    device, processes, gripper = watched_serial_suite(
        ros, launch, safety_monitor, '--scenario', 'centred', '--initial-opening', '0.036',
        '--plant-unit', str(UNIT))
    refused = _gripper('identify', '--blocked', timeout_s=30.0)
    assert refused.returncode == 1 and 'not_in_contact' in refused.stderr, refused.stderr

    after = ros_now(ros)
    assert gripper.set_force(force=5.0, width=0.03).success
    gripper.wait_mode(GripperState.HOLDING, timeout_s=30.0, after=after)
    held_n = device.status()['finger_force_n']
    out = tmp_path / 'unit.yaml'
    earlier = {CONTROLLER: {'ros__parameters': {'plant.c1_m_per_v_s2': truth.c1_m_per_v_s2,
                                                'plant.c2_per_s': truth.c2_per_s}}}
    out.write_text(yaml.safe_dump(earlier))
    result = _gripper('identify', '--blocked', '--out', str(out))
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'applied: yes' in result.stdout and 'G_b' in result.stdout, result.stdout
    written = yaml.safe_load(out.read_text())[CONTROLLER]['ros__parameters']
    assert written['plant.blocked_force_n_per_v'] == pytest.approx(
        truth.blocked_force_n_per_v, rel=0.03), result.stdout
    assert written['plant.c1_m_per_v_s2'] == truth.c1_m_per_v_s2, 'the free result is kept'
    # the ramp's force stays held at 0 V; another ramp from it would pass the limit
    gripper.wait_mode(GripperState.IDLE, timeout_s=5.0)
    assert device.status()['finger_force_n'] == pytest.approx(held_n + 20.0, abs=4.0)
    again = _gripper('identify', '--blocked', timeout_s=30.0)
    assert again.returncode == 1 and 'force_out_of_range' in again.stderr, again.stderr

    # the controller started again on the file controls with the identified gain
    assert processes['controller'].stop() == 0, processes['controller'].log()[-2000:]
    restarted = ready_all({'controller': launch_controller(ros, launch, '',
                                                           params_file=str(out))})
    Gripper(ros).wait_idle_with_data()
    log = restarted['controller'].log()
    assert f'blocked force per volt {written["plant.blocked_force_n_per_v"]:.3f} N/V' in log, \
        log[-2000:]
    assert 'identified: plant.c1_m_per_v_s2, plant.c2_per_s, plant.blocked_force_n_per_v' \
        in log, log[-2000:]
