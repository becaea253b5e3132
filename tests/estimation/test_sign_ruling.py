"""The sign ruling of SPEC §6, pinned by its worked check computed by hand (issue 14, item 1).

The formulas take ONE force F = (F_x, F_y, F_z), the force on finger 1 in finger 1's frame;
finger 2's formulas take the same F with s = -1, and finger 2's own-frame force is
(F_x, -F_y, F_z). The expected strains here are plain arithmetic on the report's constants
(Table 3 via the gripper description), written out term by term, not the project's model.
"""

import math

import numpy as np
import pytest

from gripper_description.description import GripperDescription
from gripper_estimation.beam import BeamSections, gripper_strains
from gripper_estimation.estimator import ContactEstimator, ContactEstimatorConfig
from gripper_estimation.grasp import GraspClass
from gripper_estimation.inverse import ContactSolver, FaceExtent, full_inverse

BEAM = GripperDescription.default().beam
WIDTH, DEPTH = BEAM.width_m, BEAM.depth_m  # a, b
E, G = BEAM.youngs_modulus_pa, BEAM.shear_modulus_pa
D12, D13, D14 = BEAM.gauge_spacing_12_m, BEAM.gauge_spacing_13_m, BEAM.gauge_spacing_14_m
DZ = BEAM.contact_plane_offset_m
CENTRE_Y = BEAM.face_centre_y_m  # d_y of a centred contact

S = DEPTH * WIDTH**2 * E / 6.0  # b a^2 E / 6
A = WIDTH * DEPTH * E  # a b E
T = 0.235 * DEPTH * WIDTH**2 * G
Q = 2.0 * WIDTH * DEPTH * G / 3.0
C = 1.0 / A + DZ / S  # the coefficient of F_y on the front gauges


def hand_strains(fx: float, fy: float, fz: float) -> list[float]:
    """Gauges 1-8 for F = (fx, fy, fz) at centred contacts (d_x = 0, d_y = CENTRE_Y), SPEC §6."""
    dy = CENTRE_Y
    torsion = fx / Q + fx * DZ / T  # F_x / Q + (F_z d_x + F_x d_z) / T with d_x = 0
    return [
        # finger 1, s = +1
        fz * dy / S + fy * C,
        fz * (dy + D12) / S + fy * C,
        0.5 * (fz * (dy + D13) / S + fy * C - torsion),
        fx * (dy + D14) / S + fy / A,
        # finger 2, s = -1, the same F_x, F_y, F_z
        fz * dy / S - fy * C,
        fz * (dy + D12) / S - fy * C,
        0.5 * (fz * (dy + D13) / S - fy * C + torsion),
        -(fx * (dy + D14) / S + fy / A),
    ]


WORKED = (0.0, 2.0, 10.0)  # SPEC §6: F_y = +2 N, F_z = 10 N, centred contacts, F_x = 0
TILTED = (1.0, 2.0, 10.0)  # the same with F_x != 0
CENTRED = [(0.0, CENTRE_Y), (0.0, CENTRE_Y)]


def own_frames(force):
    """Each finger's force in its own frame: finger 2 sees (F_x, -F_y, F_z)."""
    fx, fy, fz = force
    return [(fx, fy, fz), (fx, -fy, fz)]


@pytest.fixture(scope='module')
def sections():
    return BeamSections.from_params(BEAM)


def test_hand_constants_are_the_models(sections):
    assert S == pytest.approx(28007.8125) and A == pytest.approx(1.344375e7)
    assert sections.bending_n_m == pytest.approx(S, rel=1e-12)
    assert sections.axial_n == pytest.approx(A, rel=1e-12)


def test_worked_check_by_hand():
    """The numbers themselves (microstrain), and SPEC's eps1 - eps5 = 2 * 2 N * (1/A + d_z/S)."""
    eps = np.array(hand_strains(*WORKED))
    expected_ue = [10.8601, 17.2868, 7.03673, 0.148768, 6.99210, 13.4189, 5.10274, -0.148768]
    np.testing.assert_allclose(eps * 1e6, expected_ue, rtol=2e-5)
    assert eps[0] - eps[4] == pytest.approx(2.0 * 2.0 * (1.0 / A + DZ / S), rel=1e-12)
    untilted = np.array(hand_strains(0.0, 0.0, 10.0))
    # The F_y term enters gauges 1, 2 with + sign and 5, 6 with - sign.
    np.testing.assert_allclose((eps - untilted)[[0, 1]], [2.0 * C] * 2, rtol=1e-12)
    np.testing.assert_allclose((eps - untilted)[[4, 5]], [-2.0 * C] * 2, rtol=1e-12)


@pytest.mark.parametrize('force', [WORKED, TILTED, (1.0, -2.0, 10.0)])
def test_forward_model_follows_the_ruling(sections, force):
    """gripper_strains takes each finger's own-frame force; finger 2's (F_x, -F_y, F_z)."""
    strain = gripper_strains(sections, own_frames(force), CENTRED)
    np.testing.assert_allclose(strain, hand_strains(*force), rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize('force', [WORKED, TILTED])
def test_inverse_gives_back_finger_1s_force(sections, force):
    strain = np.array(hand_strains(*force))
    face = FaceExtent.from_params(BEAM)
    estimate = full_inverse(sections, strain, 1e-8, face)
    np.testing.assert_allclose(estimate.force_n, force, atol=1e-6)
    np.testing.assert_allclose(estimate.locations_m, CENTRED, atol=1e-9)
    config = ContactEstimatorConfig()
    sigma = config.strain_sigma / math.sqrt(config.location_filter_samples)  # the long window
    solution = ContactSolver(sections, sigma, config.tangential_prior_sigma_n,
                             config.tangential_significance_k).solve(strain.tolist())
    assert solution.significant, solution.significance
    np.testing.assert_allclose(solution.theta[:3], force, atol=1e-6)


@pytest.mark.parametrize('force', [WORKED, TILTED])
def test_estimator_reports_each_finger_in_its_frame_and_not_proper(force):
    """ContactEstimator, method model: F_y = +2 N on finger 1, -2 N on finger 2 (own frame)."""
    estimator = ContactEstimator(ContactEstimatorConfig(method='model'))
    strain = np.array(hand_strains(*force))
    result = None
    for k in range(300):  # noiseless: fills the long window (250 samples)
        result = estimator.update(0.002 * k, strain, 0.04)
    assert result.valid, result.invalid_reason
    first, second = result.fingers
    assert first.tangential_valid and second.tangential_valid
    np.testing.assert_allclose(first.force_n, force, atol=1e-6)
    np.testing.assert_allclose(second.force_n, (force[0], -force[1], force[2]), atol=1e-6)
    tangential_n = math.hypot(force[0], force[1])
    limit_n = max(0.1 * force[2], 1.0)  # grasp.GraspConfig defaults
    assert tangential_n > limit_n
    assert result.grasp != GraspClass.PROPER
    assert 'tilted' in result.grasp_detail, result.grasp_detail


def test_same_direction_drag_is_fitted_and_only_the_face_flags_it(sections):
    """SPEC §6: a 2 N drag (the same F_y in both own frames) at centred contacts, F_z = 10 N,
    reads as F_y ~ -5 N with contacts at d_y = 43.9 and 17.0 mm and zero residual."""
    strain = gripper_strains(sections, [(0.0, 2.0, 10.0), (0.0, 2.0, 10.0)], CENTRED)
    face = FaceExtent.from_params(BEAM)
    estimate = full_inverse(sections, strain, 1e-8, face)
    assert estimate.normalised_residual < 1e-12
    fy, dy1, dy2 = estimate.force_n[1], estimate.theta[4], estimate.theta[6]
    assert abs(fy) == pytest.approx(4.97, abs=0.01)
    assert sorted([dy1 * 1e3, dy2 * 1e3]) == pytest.approx([16.96, 43.87], abs=0.01)
    assert (fy < 0.0) == (dy1 > dy2)  # the two exact roots are mirror images
    beyond_m = max(face.distance_outside_y_m(dy1), face.distance_outside_y_m(dy2))
    assert beyond_m == pytest.approx(0.0039, abs=1e-4)
