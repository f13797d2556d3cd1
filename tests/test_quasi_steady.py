"""Quasi-steady tier: strip forces against the published fits and closed forms, and wingbeat scaling laws."""

import math

import numpy as np
import pytest

from fmav_mujoco.validation import checks

#: the kernel on one strip of a wing whose frame is the world frame (chord 2 cm, width 4 mm, radius 3 cm)
strip_force = checks.qs_strip_force


@pytest.mark.parametrize("alpha_deg", checks.QS_FIT_ANGLES)
def test_translation_reproduces_dickinson_fits(alpha_deg):
    r = checks.qs_dickinson_fit(alpha_deg)  # C_L and C_D of the published fits, rel 1e-12
    assert r.passed, r
    assert r.data["force"][0] == 0.0  # no spanwise force


def test_elastic_twist_and_bending_rate_change_the_section_flow():
    """A section twisted by tau sees the flow as an untwisted one whose velocity is turned by -tau; a
    section bending at wdot sees its normal velocity raised by wdot."""
    U, a, tau = 2.0, math.radians(30), math.radians(8)
    v = np.array([0.0, U * math.cos(a), -U * math.sin(a)])
    twisted = strip_force(v, twist=tau)
    turn = np.array([[1, 0, 0], [0, math.cos(tau), math.sin(tau)], [0, -math.sin(tau), math.cos(tau)]])
    untwisted = strip_force(turn @ v)  # velocity in the twisted section axes
    np.testing.assert_allclose(twisted, turn.T @ untwisted, rtol=1e-12, atol=1e-15)
    bending = strip_force(v, normal_rate=0.3)
    np.testing.assert_allclose(bending, strip_force(v + np.array([0.0, 0.0, 0.3])), rtol=1e-12)


@pytest.mark.parametrize("coefficient", ["lift", "drag"])
def test_published_table_values_at_45_deg(coefficient):
    r = checks.qs_table_45(coefficient)  # 1.80 / 1.70 within 0.01
    assert r.passed, r


def test_trailing_edge_first_mirrors_leading_edge_first():
    a = math.radians(30)
    le_first = strip_force(np.array([0.0, math.cos(a), -math.sin(a)]))
    te_first = strip_force(np.array([0.0, -math.cos(a), -math.sin(a)]))
    assert te_first[2] == pytest.approx(le_first[2])
    assert te_first[1] == pytest.approx(-le_first[1])


def test_rotational_circulation_sane_dickinson():
    r = checks.qs_rotational()  # pi (3/4 - x0) rho U Omega c^2 plus the added-mass term, rel 1e-9
    assert r.passed, r


def test_added_mass_of_a_plate_accelerated_normal_to_itself():
    r = checks.qs_added_mass()  # rho pi c^2/4 x acceleration x width, rel 1e-12
    assert r.passed, r
    assert abs(r.data["force"][1]) < 1e-18


def test_mean_lift_doubles_with_density():
    r = checks.qs_density_scaling()  # within 2 %
    assert r.passed, r
    assert r.data["base"] > 0


@pytest.mark.parametrize("frequency", checks.QS_FREQUENCIES)
def test_mean_lift_scales_with_frequency_squared(frequency):
    r = checks.qs_frequency_scaling(frequency)  # (f / 25 Hz)^2 within 2 %
    assert r.passed, r
