"""Scenarios by name and YAML; the contact geometry of bolted and loose objects."""
from __future__ import annotations

import pytest

from gripper_description.description import GripperDescription
from gripper_sim.scenario import ObjectSpec, Scenario, list_scenarios, load_scenario
from gripper_sim.simulator import Simulator

SHIPPED = ['centred', 'edge_contact', 'none', 'off_centre', 'one_finger', 'tilted']


@pytest.fixture(scope='module')
def description() -> GripperDescription:
    return GripperDescription.default()


def test_shipped_scenarios_are_listed():
    assert set(SHIPPED) <= set(list_scenarios())


@pytest.mark.parametrize('name', SHIPPED)
def test_load_by_name(name):
    scenario = load_scenario(name)
    assert scenario.name == name
    assert (scenario.object is None) == (name == 'none')


def test_default_is_centred_bolted_3cm(description):
    sim = Simulator(description)
    assert sim.scenario.name == 'centred'
    assert sim.scenario.object == ObjectSpec(width_m=0.03, bolted=True)
    assert sim.truth.opening_m == description.stroke.max_opening_m


def test_load_from_yaml_file(tmp_path):
    path = tmp_path / 'wide.yaml'
    path.write_text('description: a wide loose box\nobject:\n  width_m: 0.05\n  bolted: false\n'
                    '  contact_offset_m: [[0.001, -0.002], [0.0, 0.0]]\n'
                    'initial_opening_m: 0.06\n')
    scenario = load_scenario(path)
    assert scenario.name == 'wide'
    assert scenario.object.width_m == 0.05 and not scenario.object.bolted
    assert scenario.object.contact_offset_m == ((0.001, -0.002), (0.0, 0.0))
    assert load_scenario(str(path)) == scenario


@pytest.mark.parametrize('text, reason', [
    ('object:\n  contact_stiffness_n_per_m: 1.0e+9\n', 'above its maximum'),
    ('object:\n  width_m: -0.01\n', 'below its minimum'),
    ('object:\n  widht_m: 0.01\n', 'unknown object keys'),
    ('colour: red\n', 'unknown scenario keys'),
])
def test_bad_yaml_is_refused_with_a_reason(tmp_path, text, reason):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ValueError, match=reason):
        load_scenario(path)


def test_unknown_name_lists_the_shipped_ones():
    with pytest.raises(ValueError, match='centred'):
        load_scenario('no_such_scenario')


def close(sim: Simulator, voltage_v: float = -6.0, duration_s: float = 4.0,
          start_m: float = 0.034) -> None:
    """From ``start_m``, close (about 2 mm/s at -6 V) and settle."""
    sim.reset(start_m)
    sim.advance(voltage_v, duration_s)


def test_bolted_grasp_stops_the_opening(description):
    sim = Simulator(description, load_scenario('centred'))
    close(sim)
    truth = sim.truth
    assert truth.in_contact == (True, True)
    # The opening stops at the object, short only by the compliance: p_i = F_i / k.
    stiffness = load_scenario('centred').object.contact_stiffness_n_per_m
    assert truth.opening_m == pytest.approx(0.03 - 2.0 * truth.force_n[0, 2] / stiffness)
    opening_m = truth.opening_m
    sim.advance(-6.0, 2.0)
    assert sim.truth.opening_m == opening_m
    assert truth.force_n[0, 2] == pytest.approx(truth.force_n[1, 2])


def test_bolted_off_centre_touches_one_finger_only(description):
    sim = Simulator(description, load_scenario('one_finger'))
    close(sim, start_m=0.045)
    truth = sim.truth
    assert truth.in_contact == (False, True)
    assert 0.039 < truth.opening_m < 0.04     # finger 2 touched at 4 cm, then compliance only
    assert truth.force_n[0].tolist() == [0.0, 0.0, 0.0]
    # Q = (F1 + F2) / 2 on the opening: a lone finger carries twice the motor force.
    assert truth.force_n[1, 2] == pytest.approx(-2.0 * truth.motor_force_n, rel=0.1)


def test_loose_object_is_pushed_until_both_touch(description):
    sim = Simulator(description, load_scenario('off_centre'), ideal=True)
    sim.reset(0.045)
    sim.advance(-6.0, 3.5)   # finger 2 has touched (at 4 cm) and pushes
    truth = sim.truth
    assert truth.in_contact == (False, True)
    assert 0.0 < truth.object_centre_m < 0.005
    assert truth.force_n[1, 2] == pytest.approx(load_scenario('off_centre').object.sliding_force_n)
    sim.advance(-6.0, 6.0)
    truth = sim.truth
    assert truth.in_contact == (True, True)
    assert truth.object_centre_m == pytest.approx(0.0, abs=1e-6)
    stiffness = load_scenario('off_centre').object.contact_stiffness_n_per_m
    assert truth.opening_m == pytest.approx(0.03 - truth.force_n[:, 2].sum() / stiffness)
    assert abs(truth.force_n[0, 2] - truth.force_n[1, 2]) <= 1.0 + 1e-9


def test_tilted_tangential_forces_in_finger_frames(description):
    sim = Simulator(description, load_scenario('tilted'))
    close(sim)
    force = sim.truth.force_n
    ratios = load_scenario('tilted').object.tangential_per_normal
    rx, ry = ratios
    assert force[0, :2].tolist() == pytest.approx([rx * force[0, 2], ry * force[0, 2]])
    # Finger 2 sees (F_x, -F_y, F_z).
    assert force[1, :2].tolist() == pytest.approx([rx * force[1, 2], -ry * force[1, 2]])


def test_edge_contact_location(description):
    sim = Simulator(description, load_scenario('edge_contact'))
    close(sim)
    location = sim.truth.location_m
    assert location[0].tolist() == pytest.approx([0.004, description.beam.face_centre_y_m + 0.012])


def test_no_object_no_contact(description):
    sim = Simulator(description, load_scenario('none'))
    close(sim, -24.0, 6.0)
    truth = sim.truth
    assert truth.in_contact == (False, False)
    assert truth.opening_m == description.stroke.min_opening_m
    assert not truth.strain.any()


def test_set_scenario_at_run_time(description):
    sim = Simulator(description, load_scenario('none'))
    sim.reset(0.031)
    sim.set_scenario(Scenario('box', object=ObjectSpec(width_m=0.03)))
    sim.advance(-3.0, 3.0)
    assert sim.truth.in_contact == (True, True)
