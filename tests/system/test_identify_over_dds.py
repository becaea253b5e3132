"""`gripper identify` on a simulated unit the suite is not told (issue 19), over the serial path.

virtual_device runs plant unit 3 of gripper_sim.units (its own c1, c2, friction and backlash,
fingers free at 4 cm) behind the pty, with the serial driver, the estimator and the controller as
processes on the description's nominal constants. `gripper identify --out FILE` runs the
excitation, prints the fit and writes the params file. The test alone knows the unit's truth.
"""
from __future__ import annotations

import re
import subprocess

import pytest

from gripper_description.description import GripperDescription
from gripper_msgs.msg import GripperState
from gripper_sim.units import PlantUnit
from support.processes import executable
from support.reliability import watched_serial_suite

pytestmark = pytest.mark.system

UNIT = 3


def test_identify_finds_the_units_constants_and_writes_them(ros, launch, safety_monitor,
                                                           tmp_path):
    _, _, gripper = watched_serial_suite(ros, launch, safety_monitor, '--scenario', 'none',
                                         '--initial-opening', '0.04', '--plant-unit',
                                         str(UNIT))
    out = tmp_path / 'unit.yaml'
    result = subprocess.run([executable('gripper'), '--namespace', '/', 'identify', '--out',
                             str(out)], capture_output=True, text=True, timeout=90)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'applied: yes' in result.stdout, result.stdout
    truth = PlantUnit.draw(GripperDescription.default(), UNIT).truth()
    text = out.read_text()
    c1 = float(re.search(r'plant\.c1_m_per_v_s2: (\S+)', text).group(1))
    c2 = float(re.search(r'plant\.c2_per_s: (\S+)', text).group(1))
    assert c1 == pytest.approx(truth.c1_m_per_v_s2, rel=0.03), result.stdout
    assert c2 == pytest.approx(truth.c2_per_s, rel=0.03), result.stdout
    gripper.wait_mode(GripperState.IDLE, timeout_s=5.0)
    assert gripper.set_opening(0.07).success
    gripper.state.wait_for(lambda m: m.at_target and abs(m.opening - 0.07) < 5e-4, 20.0,
                           'at 7 cm on the identified model')
    refused = subprocess.run([executable('gripper'), '--namespace', '/', 'identify'],
                             capture_output=True, text=True, timeout=30)
    # 7 cm: the excitation's 6 mm of opening would run into the 7.44 cm end stop
    assert refused.returncode == 1 and 'too_little_stroke' in refused.stderr, refused.stderr
