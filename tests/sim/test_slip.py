"""An outside load along the faces and Coulomb friction at each contact (gripper_sim.slip).

A grasp held by the self-locking screw (0 V) under a load along y: the faces carry it, shared
by the normal forces, while it stays inside mu (N_1 + N_2); past that the object slides, its
contact points move along both faces, each face rubs with the kinetic friction, and it is
lost off the faces; a firmer grip stops the slide. Judged on the simulator's truth and on
the strains the gauges see.
"""
from __future__ import annotations

import numpy as np
import pytest

from gripper_description.description import GripperDescription
from gripper_sim.scenario import ObjectSpec, Scenario, scenario_from_mapping
from gripper_sim.simulator import Simulator
from gripper_sim.slip import GRAVITY_M_PER_S2, KINETIC_FRACTION, FaceLoad

SAMPLE_S = 0.002
HOLD_N = 5.0
MU = 0.4


@pytest.fixture(scope='module')
def description() -> GripperDescription:
    return GripperDescription.default()


def held(description, load: FaceLoad, *, mu: float = MU, hold_n: float = HOLD_N,
         mass_kg: float = 0.1) -> Simulator:
    """The centred 3 cm object held at ``hold_n`` per finger by the screw, under ``load``."""
    spec = ObjectSpec(width_m=0.03, friction_coefficient=mu, mass_kg=mass_kg, face_load=load)
    opening_m = spec.width_m - 2.0 * hold_n / spec.contact_stiffness_n_per_m
    return Simulator(description, Scenario('pulled', object=spec, initial_opening_m=opening_m),
                     ideal=True)


def run(sim: Simulator, duration_s: float, voltage_v: float = 0.0) -> list:
    """Advance at the sample period; the truth and the slider's state after each sample."""
    out = []
    for _ in range(round(duration_s / SAMPLE_S)):
        sim.advance(voltage_v, SAMPLE_S)
        slider = sim.contact.slider
        out.append((sim.truth, slider.load_n, slider.slide_m, slider.speed_m_per_s,
                    slider.lost))
    return out


def test_the_faces_carry_a_load_inside_the_friction_cone(description):
    sim = held(description, FaceLoad('ramp', force_n=3.0, rate_n_per_s=6.0))
    unloaded = sim.truth.strain
    rows = run(sim, 1.0)
    truth, load, slide, speed, lost = rows[-1]
    assert load == pytest.approx(3.0)
    assert slide == 0.0 and speed == 0.0 and not lost
    # the same global F_y on both fingers: + in each finger's own frame, half the load each
    np.testing.assert_allclose(truth.force_n[:, 1], [1.5, 1.5], atol=1e-9)
    np.testing.assert_allclose(truth.force_n[:, 2], [HOLD_N, HOLD_N], rtol=1e-3)
    # the side gauges (4 and 8) see F_y / A
    assert abs(truth.strain[3] - unloaded[3]) > 1e-7
    assert abs(truth.strain[7] - unloaded[7]) > 1e-7


def test_past_the_limit_the_object_slides_and_is_lost(description):
    sim = held(description, FaceLoad('ramp', force_n=8.0, rate_n_per_s=2.0, start_s=0.2))
    rows = run(sim, 4.0)
    limit_n = MU * 2.0 * HOLD_N
    first_slide = next(i for i, row in enumerate(rows) if row[2] != 0.0)
    assert rows[first_slide][1] == pytest.approx(limit_n, abs=2.0 * SAMPLE_S * 2.0)
    assert all(row[2] == 0.0 for row in rows[:first_slide])
    sliding = rows[first_slide + 5]
    truth = sliding[0]
    np.testing.assert_allclose(truth.force_n[:, 1], KINETIC_FRACTION * MU * HOLD_N, rtol=1e-3)
    # the contacts move along both faces with the object
    start_y = rows[0][0].location_m[:, 1]
    np.testing.assert_allclose(truth.location_m[:, 1] - start_y, sliding[2], atol=1e-12)
    truth, _, slide, _, lost = rows[-1]
    assert lost and slide > 0.01
    assert truth.in_contact == (False, False)
    np.testing.assert_allclose(truth.force_n, 0.0)


def test_a_firmer_grip_stops_the_slide(description):
    sim = held(description, FaceLoad('jerk', force_n=4.5, start_s=0.1))
    rows = run(sim, 0.104)
    assert rows[-1][3] > 0.0, 'the jerk did not start a slide'
    sim.plant.reset(0.03 - 2.0 * 15.0 / 1.0e6)      # the fingers now press 15 N each
    rows = run(sim, 0.5)
    truth, _, slide, speed, lost = rows[-1]
    assert speed == 0.0 and not lost
    assert 0.0 < slide < 1e-3
    np.testing.assert_allclose(truth.force_n[:, 1], [2.25, 2.25], atol=1e-9)


def test_the_weight_hangs_on_the_faces(description):
    sim = held(description, FaceLoad('weight'), mass_kg=0.2)
    truth = run(sim, 0.1)[-1][0]
    np.testing.assert_allclose(truth.force_n[:, 1], 0.1 * GRAVITY_M_PER_S2, rtol=1e-9)


@pytest.mark.parametrize('face_load, reason', [
    ({'kind': 'shake'}, 'expected one of'),
    ({'kind': 'ramp', 'force_n': float('nan')}, 'finite'),
    ({'kind': 'ramp', 'rate_n_per_s': 0.0}, 'must be > 0'),
    ({'kind': 'jerk', 'start_s': -1.0}, '>= 0'),
    ({'kind': 'ramp', 'force': 3.0}, 'unexpected keyword'),
])
def test_a_bad_face_load_is_refused_with_its_reason(face_load, reason):
    with pytest.raises((ValueError, TypeError), match=reason):
        scenario_from_mapping({'object': {'face_load': face_load}})


@pytest.mark.parametrize('field, value', [('friction_coefficient', 0.0),
                                          ('friction_coefficient', float('inf')),
                                          ('mass_kg', -0.1)])
def test_bad_friction_or_mass_is_refused(field, value):
    with pytest.raises(ValueError, match=field):
        ObjectSpec(**{field: value})


def test_the_object_waits_on_its_support_until_grasped(description):
    """Before both fingers touch, the load does not act (the object rests on a table or a
    fixture); released after a grasp, it falls out."""
    spec = ObjectSpec(width_m=0.03, friction_coefficient=MU, face_load=FaceLoad('weight'))
    sim = Simulator(description, Scenario('weight', object=spec, initial_opening_m=0.05),
                    ideal=True)
    rows = run(sim, 0.2)
    assert not rows[-1][4] and rows[-1][2] == 0.0, 'fell before it was grasped'
    sim.plant.reset(0.03 - 2.0 * HOLD_N / spec.contact_stiffness_n_per_m)
    assert not run(sim, 0.2)[-1][4], 'fell out of a grasp that holds 4 N'
    sim.plant.reset(0.05)                               # released
    assert run(sim, 0.5)[-1][4], 'a released object stays'
