"""Plausibility in the grasp check (issue 14): an estimate with a contact off the face or a
tangential force beyond the friction cone is never PROPER, and the detail says by how much."""
from __future__ import annotations

import numpy as np

from gripper_estimation.grasp import FingerContactView, GraspClass, GraspConfig, classify_grasp


def view(force=(0.0, 0.0, 10.0), location=(0.0, 0.0), significant=False):
    return FingerContactView(True, np.array(force), np.array(location), True, True,
                             tangential_significant=significant)


def test_beyond_the_friction_cone_is_never_proper_even_if_insignificant(face):
    # 6 N tangential on 10 N normal: outside mu = 0.5, though the estimator's test (noise)
    # called it insignificant: the object cannot carry it; something the model lacks is read.
    fingers = (view(force=(0.0, 6.0, 10.0)), view(force=(0.0, -6.0, 10.0)))
    grasp, detail = classify_grasp(fingers, face, GraspConfig(), 10.0)
    assert grasp == GraspClass.IMPROPER
    assert 'finger 1 tangential force 6.0 N beyond its friction cone (0.5 x 10.0 N) by 1.0 N' \
        in detail, detail
    assert 'finger 2' in detail


def test_inside_the_cone_and_insignificant_stays_proper(face):
    fingers = (view(force=(0.0, 0.4, 10.0)), view(force=(0.0, -0.4, 10.0)))
    assert classify_grasp(fingers, face, GraspConfig(), 10.0)[0] == GraspClass.PROPER


def test_a_contact_off_the_face_says_by_how_much(face):
    beyond = (0.0, face.length_m / 2 + 0.004)      # 4 mm past the top edge
    grasp, detail = classify_grasp((view(location=beyond), view()), face, GraspConfig(), 10.0)
    assert grasp == GraspClass.IMPROPER and 'finger 1 contact 4 mm beyond the top edge' in detail
