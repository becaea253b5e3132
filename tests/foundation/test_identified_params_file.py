"""`gripper identify --out` (gripper_bringup.identify_command.params_yaml): what each kind of
result writes, and that a second identification adds to the file instead of replacing it."""
from __future__ import annotations

import math

import pytest
import yaml

from gripper_bringup.identify_command import ALL_NODES, CONTROLLER, params_yaml
from gripper_msgs.msg import IdentifiedPlant

NAN = math.nan


def free_result(**fields) -> IdentifiedPlant:
    values = dict(success=True, c1=4.1e-3, c2=11.2, friction_voltage=0.6, backlash=5e-5,
                  potentiometer_checked=True, metres_per_count=7.1e-5,
                  potentiometer_offset=3.7e-3, blocked_force_per_volt=NAN)
    values.update(fields)
    return IdentifiedPlant(**values)


def blocked_result(gain: float = 15.6) -> IdentifiedPlant:
    return IdentifiedPlant(success=True, blocked=True, c1=NAN, c2=NAN, friction_voltage=NAN,
                           backlash=NAN, blocked_force_per_volt=gain)


def parameters(text: str, pattern: str) -> dict:
    return yaml.safe_load(text)[pattern]['ros__parameters']


def test_a_free_result_writes_c1_c2_and_the_checked_line():
    text = params_yaml(free_result())
    assert parameters(text, CONTROLLER) == {'plant.c1_m_per_v_s2': 4.1e-3,
                                            'plant.c2_per_s': 11.2}
    assert parameters(text, ALL_NODES) == {'potentiometer.metres_per_count': 7.1e-5,
                                           'potentiometer.offset_m': 3.7e-3}
    # unchecked: c1 is per metre of the line the suite read with, which goes with it
    unchecked = params_yaml(free_result(potentiometer_checked=False,
                                        nominal_metres_per_count=6.9e-5,
                                        nominal_potentiometer_offset=3.8e-3), text)
    assert parameters(unchecked, ALL_NODES) == {'potentiometer.metres_per_count': 6.9e-5,
                                                'potentiometer.offset_m': 3.8e-3}


def test_a_blocked_result_adds_to_a_free_one_and_back():
    both = params_yaml(blocked_result(), params_yaml(free_result()))
    assert parameters(both, CONTROLLER) == {'plant.c1_m_per_v_s2': 4.1e-3,
                                            'plant.c2_per_s': 11.2,
                                            'plant.blocked_force_n_per_v': 15.6}
    assert parameters(both, ALL_NODES)['potentiometer.offset_m'] == 3.7e-3
    again = params_yaml(free_result(c1=4.3e-3), both)
    assert parameters(again, CONTROLLER) == {'plant.c1_m_per_v_s2': 4.3e-3,
                                             'plant.c2_per_s': 11.2,
                                             'plant.blocked_force_n_per_v': 15.6}
    only = yaml.safe_load(params_yaml(blocked_result()))
    assert only == {CONTROLLER: {'ros__parameters': {'plant.blocked_force_n_per_v': 15.6}}}


@pytest.mark.parametrize('existing', ['- a\n- list\n', f'{CONTROLLER}: 3\n',
                                      f'{CONTROLLER}:\n  ros__parameters: [1, 2]\n'])
def test_an_existing_file_that_is_no_params_file_is_refused(existing):
    with pytest.raises(ValueError, match='no .*mapping'):
        params_yaml(blocked_result(), existing)


def test_empty_sections_of_an_existing_file_are_filled():
    for existing in (f'{CONTROLLER}:\n', f'{CONTROLLER}:\n  ros__parameters:\n'):
        text = params_yaml(blocked_result(), existing)
        assert parameters(text, CONTROLLER) == {'plant.blocked_force_n_per_v': 15.6}
