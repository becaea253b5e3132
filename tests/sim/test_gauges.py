"""The simulator's gauges (gripper_sim.gauges): the report's equations in the exact case, with
SPEC §6's sign ruling, and a real unit's imperfections otherwise.

The expected strains are written out here by hand from SPEC §6, not through any model of the
project: the gauges are the outside world, and this is what pins them to the report.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gripper_description.description import GripperDescription
from gripper_sim.gauges import GaugeImperfections, GaugeUnit

BEAM = GripperDescription.default().beam
A_M, B_M = BEAM.width_m, BEAM.depth_m
E_PA, G_PA = BEAM.youngs_modulus_pa, BEAM.shear_modulus_pa
S = B_M * A_M ** 2 * E_PA / 6.0          # bending, N m
A = A_M * B_M * E_PA                     # axial, N
T = 0.235 * B_M * A_M ** 2 * G_PA        # torsion, N m
Q = 2.0 * A_M * B_M * G_PA / 3.0         # shear, N
D12, D13, D14 = BEAM.gauge_spacing_12_m, BEAM.gauge_spacing_13_m, BEAM.gauge_spacing_14_m
DZ = BEAM.contact_plane_offset_m


def spec_strains(force_finger1_n, locations_m) -> np.ndarray:
    """SPEC §6, eqs 4.34-4.44, with the ruling: finger 1's F for both fingers, s = +1, -1."""
    fx, fy, fz = force_finger1_n
    strains = []
    for (dx, dy), s in zip(locations_m, (1.0, -1.0), strict=True):
        c = 1.0 / A + DZ / S
        torsion = s * (fx / Q + (fz * dx + fx * DZ) / T)
        strains += [fz * dy / S + s * fy * c,
                    fz * (dy + D12) / S + s * fy * c,
                    0.5 * (fz * (dy + D13) / S + s * fy * c - torsion),
                    s * (fx * (dy + D14) / S + fy / A)]
    return np.array(strains)


def own_frames(force_finger1_n) -> np.ndarray:
    fx, fy, fz = force_finger1_n
    return np.array([[fx, fy, fz], [fx, -fy, fz]])


def test_worked_check_of_the_ruling():
    """SPEC §6: F_y = +2 N, F_z = 10 N, centred, F_x = 0: + on gauges 1, 2, - on 5, 6."""
    centred = [(0.0, BEAM.face_centre_y_m)] * 2
    strain = GaugeUnit.exact(BEAM).strains(own_frames((0.0, 2.0, 10.0)), centred)
    tangential = 2.0 * (1.0 / A + DZ / S)
    assert strain[0] - strain[4] == pytest.approx(2.0 * tangential, rel=1e-12)
    assert strain[1] - strain[5] == pytest.approx(2.0 * tangential, rel=1e-12)
    assert strain[0] == pytest.approx(10.0 * BEAM.face_centre_y_m / S + tangential, rel=1e-12)
    assert strain[3] == pytest.approx(2.0 / A, rel=1e-12)      # side, finger 1: + F_y / A
    assert strain[7] == pytest.approx(-2.0 / A, rel=1e-12)     # side, finger 2: - F_y / A


def test_exact_unit_is_the_report_term_for_term():
    rng = np.random.default_rng(3)
    unit = GaugeUnit.exact(BEAM)
    for _ in range(100):
        force = rng.normal(0.0, [2.0, 2.0, 10.0])
        locations = rng.normal([0.0, BEAM.face_centre_y_m], 4e-3, (2, 2))
        np.testing.assert_allclose(unit.strains(own_frames(force), locations),
                                   spec_strains(force, locations), rtol=0, atol=1e-15)


def test_units_differ_as_real_fingers_do_and_repeat_per_seed():
    first = GaugeUnit.draw(BEAM, GaugeImperfections(), np.random.default_rng(7))
    again = GaugeUnit.draw(BEAM, GaugeImperfections(), np.random.default_rng(7))
    other = GaugeUnit.draw(BEAM, GaugeImperfections(), np.random.default_rng(8))
    load = own_frames((0.5, -0.3, 12.0)), [(1e-3, 0.024), (-1e-3, 0.026)]
    np.testing.assert_array_equal(first.strains(*load), again.strains(*load))
    assert not np.allclose(first.strains(*load), other.strains(*load))
    unloaded = first.strains(np.zeros((2, 3)), [(0.0, 0.025)] * 2)
    assert np.all(np.abs(unloaded) < 30e-6) and np.any(np.abs(unloaded) > 0.5e-6), \
        'a zero offset of a few microstrain per bridge'
    # The holding force a real unit's front gauges give (eq. 4.45 read by hand) is near the
    # true one: the unit differs by tolerances, not by a different physics.
    strain = first.strains(*load) - unloaded
    for finger in range(2):
        lower, upper = strain[4 * finger], strain[4 * finger + 1]
        assert S * (upper - lower) / D12 == pytest.approx(12.0, rel=0.08)


def test_the_45_degree_gauge_reads_the_poisson_strain_on_a_real_unit():
    spread = dataclasses.replace(GaugeImperfections.none(), real_poisson=True)
    real = GaugeUnit.draw(BEAM, spread, np.random.default_rng(0))
    exact = GaugeUnit.exact(BEAM)
    load = own_frames((0.0, 0.0, 10.0)), [(0.0, 0.025)] * 2
    ratio = real.strains(*load)[2] / exact.strains(*load)[2]
    assert ratio == pytest.approx(1.0 - BEAM.poisson_ratio, rel=1e-9)


def test_a_tangential_load_moves_the_pressure_centre_towards_itself():
    unit = GaugeUnit.draw(BEAM, GaugeImperfections(), np.random.default_rng(1))
    touch = np.array([0.0, 0.025])
    assert np.allclose(unit.pressure_centre_m((0.0, 0.0, 10.0), touch), touch)
    moved = unit.pressure_centre_m((0.0, 1.0, 10.0), touch) - touch
    assert moved[0] == 0.0 and 0.0 < moved[1] <= unit.patch_radius_m
    limit = unit.pressure_centre_m((0.0, 50.0, 10.0), touch) - touch
    assert math.isclose(limit[1], unit.patch_radius_m)
