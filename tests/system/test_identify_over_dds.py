"""`gripper identify` on a simulated unit the suite is not told (issue 19), over the serial path.

virtual_device runs plant unit 3 of gripper_sim.units (its own c1, c2, friction and backlash,
fingers free at 4 cm) behind the pty, with the serial driver, the estimator and the controller as
processes on the description's nominal constants. `gripper identify --out FILE` runs the
excitation and the end-stop check, prints the fit and writes the params file; the suite started
again with that file reads this unit's openings through its checked potentiometer line. The
test alone knows the unit's truth. Ctrl-C on the command stops the excitation where it is.
"""
from __future__ import annotations

import re
import signal
import subprocess

import pytest
from rcl_interfaces.srv import GetParameters

from gripper_description.description import GripperDescription
from gripper_msgs.msg import GripperState, SensorReadings
from gripper_sim.units import PlantUnit
from support.processes import executable, wait_until
from support.reliability import Gripper, start_serial_suite, watched_serial_suite

pytestmark = pytest.mark.system

UNIT = 3
STILL_OPENING_ERROR_M = 1e-4   # a checked line reads a count's 70 um, the nominal one 0.65 mm off


def _value(text: str, name: str) -> float:
    return float(re.search(rf'{re.escape(name)}: (\S+)', text).group(1))


def _reading_error_m(ros, device) -> float:
    """The driver's opening minus the device's true one, fingers still (a fresh sample)."""
    sensors = ros.subscribe(SensorReadings, '/sensors', maxlen=20)
    try:
        sample = sensors.wait_for(lambda m: True, 5.0, 'a sensor sample')
        return sample.opening - device.status()['opening_m']
    finally:
        ros.drop(sensors.subscription)


def test_identify_finds_the_units_constants_and_writes_them(ros, launch, safety_monitor,
                                                           tmp_path):
    device, processes, gripper = watched_serial_suite(
        ros, launch, safety_monitor, '--scenario', 'none', '--initial-opening', '0.04',
        '--plant-unit', str(UNIT))
    out = tmp_path / 'unit.yaml'
    result = subprocess.run([executable('gripper'), '--namespace', '/', 'identify', '--out',
                             str(out)], capture_output=True, text=True, timeout=90)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'applied: yes' in result.stdout, result.stdout
    truth = PlantUnit.draw(GripperDescription.default(), UNIT).truth()
    text = out.read_text()
    c1, c2 = _value(text, 'plant.c1_m_per_v_s2'), _value(text, 'plant.c2_per_s')
    assert c1 == pytest.approx(truth.c1_m_per_v_s2, rel=0.03), result.stdout
    assert c2 == pytest.approx(truth.c2_per_s, rel=0.03), result.stdout
    assert 'closed stop reads' in result.stdout and 'open stop reads' in result.stdout, \
        result.stdout
    assert 'sweep' in result.stdout, result.stdout
    metres_per_count = _value(text, 'potentiometer.metres_per_count')
    offset_m = _value(text, 'potentiometer.offset_m')
    assert metres_per_count == pytest.approx(truth.potentiometer.metres_per_count, rel=2e-3)
    assert offset_m == pytest.approx(truth.potentiometer.offset_m, abs=5e-5)
    gripper.wait_mode(GripperState.IDLE, timeout_s=5.0)
    assert gripper.set_opening(0.07).success
    gripper.state.wait_for(lambda m: m.at_target and abs(m.opening - 0.07) < 5e-4, 20.0,
                           'at 7 cm on the identified model')
    refused = subprocess.run([executable('gripper'), '--namespace', '/', 'identify'],
                             capture_output=True, text=True, timeout=30)
    # 7 cm: the excitation's 6 mm of opening would run into the 7.44 cm end stop
    assert refused.returncode == 1 and 'too_little_stroke' in refused.stderr, refused.stderr

    # the same unit, the suite started again on the params file
    nominal_error_m = _reading_error_m(ros, device)
    assert abs(nominal_error_m) > 3 * STILL_OPENING_ERROR_M, nominal_error_m
    for process in processes.values():
        assert process.stop() == 0, process.log()[-2000:]
    start_serial_suite(ros, launch, device, params_file=str(out))
    Gripper(ros).wait_idle_with_data()
    reply = ros.call(GetParameters, '/gripper_controller/get_parameters', GetParameters.Request(
        names=['plant.c1_m_per_v_s2', 'potentiometer.metres_per_count']))
    assert [v.double_value for v in reply.values] == pytest.approx([c1, metres_per_count])
    checked_error_m = _reading_error_m(ros, device)
    assert abs(checked_error_m) < STILL_OPENING_ERROR_M, (nominal_error_m, checked_error_m)


def test_ctrl_c_on_identify_stops_the_excitation(ros, launch, safety_monitor, tmp_path):
    device, _, gripper = watched_serial_suite(
        ros, launch, safety_monitor, '--scenario', 'none', '--initial-opening', '0.04',
        '--plant-unit', str(UNIT))
    out = tmp_path / 'unit.yaml'
    command = subprocess.Popen([executable('gripper'), '--namespace', '/', 'identify', '--out',
                                str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    try:
        gripper.wait_mode(GripperState.IDENTIFYING, timeout_s=20.0)
        wait_until(lambda: device.status()['voltage_v'] != 0.0, 5.0, 'the excitation driving')
        command.send_signal(signal.SIGINT)
        stdout, stderr = command.communicate(timeout=20)
    finally:
        command.kill()
    assert command.returncode == 1, stdout + stderr
    assert 'interrupted' in stderr and 'nothing fitted' in stderr, stdout + stderr
    assert not out.exists(), 'an interrupted identification writes no file'
    gripper.wait_mode(GripperState.IDLE, timeout_s=5.0)
    wait_until(lambda: device.status()['voltage_v'] == 0.0, 3.0, 'the device at 0 V')
    opening_m = device.status()['opening_m']
    assert abs(opening_m - 0.04) < 0.01, 'stopped in the swing, not at an end stop'
