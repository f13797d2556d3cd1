"""Planforms: Ellington's beta wing, closed-form moments, strip integration, radial strips, inertia."""

import math

import numpy as np
import pytest

from fmav_mujoco.planform import Planform, beta_parameters, ellington_r1_from_r2


@pytest.mark.parametrize("r2", [0.50, 0.55, 0.60])
def test_beta_strip_integration_reproduces_r1_r2(r2):
    wing = Planform.beta(0.06, 3.0, r2)
    for n in (4, 16, 33):
        s = wing.strips(n, kind="straight", spacing="cosine" if n == 33 else "uniform")
        area, m1, m2 = s.moments[:, 0].sum(), s.moments[:, 1].sum(), s.moments[:, 2].sum()
        assert area == pytest.approx(wing.area, rel=1e-12)
        assert m1 / area / wing.length == pytest.approx(wing.r1_target, abs=1e-6)
        assert math.sqrt(m2 / area) / wing.length == pytest.approx(r2, abs=1e-6)


def test_beta_shape_matches_ellington_tables():
    # reference/insect_data.md 4.2: (p, q) for r2 = 0.55, and the independent relation r3 = 0.900 r1^0.581
    r1 = ellington_r1_from_r2(0.55)
    assert r1 == pytest.approx(0.4887, abs=1e-4)
    p, q = beta_parameters(r1, 0.55)
    assert (p, q) == (pytest.approx(1.428, abs=1e-3), pytest.approx(1.494, abs=1e-3))
    for r2 in (0.50, 0.55, 0.60, 0.63):
        wing = Planform.beta(0.05, 3.0, r2)
        assert wing.r3_hat == pytest.approx(0.900 * wing.r1_hat**0.581, rel=3e-3)
        # the polygon outline integrates to the same moments as the exact beta density
        poly = Planform(wing.outline)
        assert poly.area == pytest.approx(wing.area, rel=1e-4)
        assert poly.r2_hat == pytest.approx(r2, rel=1e-4)


def test_rectangle_and_semi_ellipse_closed_forms():
    rect = Planform.rectangle(0.05, 0.02)
    assert rect.area == pytest.approx(1e-3)
    assert rect.r1_hat == pytest.approx(1 / 2)
    assert rect.r2_hat**2 == pytest.approx(1 / 3)
    assert rect.r3_hat**3 == pytest.approx(1 / 4)
    s = rect.strips(7, kind="straight")
    np.testing.assert_allclose(s.chord, 0.02)
    assert s.moments[:, 2].sum() == pytest.approx(0.02 * 0.05**3 / 3)
    ell = Planform.semi_ellipse(0.05, 0.02)
    assert ell.area == pytest.approx(math.pi * 0.05 * 0.02 / 4, rel=1e-6)
    assert ell.r1_hat == pytest.approx(4 / (3 * math.pi), rel=1e-6)
    assert ell.r2_hat**2 == pytest.approx(1 / 4, rel=1e-6)
    assert ell.r3_hat**3 == pytest.approx(8 / (15 * math.pi), rel=1e-6)


def test_radial_strips_partition_the_wing():
    for wing in (Planform.beta(0.06, 3.0, 0.55), Planform.rectangle(0.05, 0.02, root=0.01)):
        s = wing.strips(16, kind="radial")
        assert s.moments[:, 0].sum() == pytest.approx(wing.area, rel=1e-4)
        assert np.all(np.diff(s.radius) > 0)
        # every strip's representative chord lies on its circle about the hinge
        for pts in (s.leading_edge_point, s.trailing_edge_point, s.quarter_chord_point):
            np.testing.assert_allclose(np.linalg.norm(pts, axis=1), s.radius, rtol=1e-12)


def test_radial_chords_approach_straight_chords_for_a_slender_wing():
    wing = Planform.rectangle(1.0, 0.01, root=0.2)
    radial = wing.strips(8, kind="radial")
    straight = wing.strips(8, kind="straight")
    np.testing.assert_allclose(radial.chord[:-1], straight.chord[:-1], rtol=2e-3)


def test_thin_plate_inertia_of_a_rectangle():
    rect = Planform.rectangle(0.05, 0.02, pitch_axis_fraction=0.5)
    com, inertia = rect.thin_plate_inertia(1e-4, thickness=0.0)
    np.testing.assert_allclose(com, [0.025, 0.0, 0.0], atol=1e-15)
    assert inertia[0, 0] == pytest.approx(1e-4 * 0.02**2 / 12)
    assert inertia[1, 1] == pytest.approx(1e-4 * 0.05**2 / 12)
    assert inertia[2, 2] == pytest.approx(1e-4 * (0.02**2 + 0.05**2) / 12)


@pytest.mark.parametrize("call, name", [
    (lambda: Planform.beta(-0.06, 3.0, 0.55), "length"),
    (lambda: Planform.beta(0.06, 3.0, 0.9), "r2_hat"),
    (lambda: Planform.beta(0.06, 0.0, 0.55), "aspect_ratio"),
    (lambda: Planform([[0, 0], [1, 0]]), "outline"),
    (lambda: Planform([[0, 0], [1, 0], [1, np.nan]]), "NaN"),
    (lambda: Planform.rectangle(0.05, 0.02).strips(0), "number of strips"),
    (lambda: Planform.rectangle(0.05, 0.02).strips(4, kind="curved"), "strip kind"),
])
def test_bad_planforms(call, name):
    with pytest.raises(ValueError, match=name):
        call()
