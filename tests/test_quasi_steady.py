"""Quasi-steady tier: strip forces against the published fits and closed forms, and wingbeat scaling laws."""

import dataclasses
import math

import numpy as np
import pytest

from fmav_mujoco.aero import quasi_steady as qs
from fmav_mujoco.control.trim import measure_wrench
from fmav_mujoco.kinematics import Harmonic
from fmav_mujoco.sim import Simulator

RHO = 1.225
C, DR, R0, X0 = 0.02, 0.004, 0.03, 0.25


def dickinson_1999(alpha_deg):
    """The published fits (Dickinson, Lehmann & Sane 1999), written out independently of the kernel."""
    cl = 0.225 + 1.58 * np.sin(np.radians(2.13 * alpha_deg - 7.20))
    cd = 1.92 - 1.55 * np.cos(np.radians(2.04 * alpha_deg - 9.82))
    return cl, cd


def strip_force(velocity_wing, omega=(0.0, 0.0, 0.0), hinge_acc=(0.0, 0.0, 0.0), twist=0.0, normal_rate=0.0):
    """Force (wing frame = world here) on one strip at radius R0 of a wing whose frame is the world frame."""
    nb = 2
    xpos = np.zeros((nb, 3))
    xmat = np.tile(np.eye(3).ravel(), (nb, 1))
    cvel = np.zeros((nb, 6))
    cvel[1, 0:3] = omega
    cvel[1, 3:6] = velocity_wing
    com = np.zeros((nb, 3))
    geom = np.zeros((1, 1, qs.GEOM_COLUMNS))
    g = geom[0, 0]
    g[qs.G_AXIS:qs.G_AXIS + 3] = (R0, 0.0, 0.0)
    g[qs.G_QC:qs.G_QC + 3] = (R0, (X0 - 0.25) * C, 0.0)
    g[qs.G_MID:qs.G_MID + 3] = (R0, (X0 - 0.5) * C, 0.0)
    g[qs.G_CHORD], g[qs.G_WIDTH], g[qs.G_X0] = C, DR, X0
    acc = np.zeros((1, 6))
    acc[0, 3:6] = hinge_acc
    flex = np.zeros((1, 1, 3))
    flex[0, 0, 0], flex[0, 0, 1] = twist, normal_rate
    strip_out = np.zeros((1, 1, qs.STRIP_COLUMNS))
    wing_out = np.zeros((1, qs.WING_COLUMNS))
    ok = qs.qs_wing_loads(xpos, xmat, cvel, com, np.array([1]), 1, np.zeros(3), geom, RHO, acc, flex, strip_out,
                          wing_out)
    assert ok
    np.testing.assert_allclose(wing_out[0, 0:3], strip_out[0, 0, 0:3])
    return wing_out[0, 0:3]


@pytest.mark.parametrize("alpha_deg", [5, 15, 30, 45, 60, 75, 89])
def test_translation_reproduces_dickinson_fits(alpha_deg):
    U = 3.0
    a = math.radians(alpha_deg)
    v = np.array([0.0, U * math.cos(a), -U * math.sin(a)])  # leading edge first, pressure face below
    f = strip_force(v)
    e_drag = -v / U
    e_lift = np.array([0.0, math.sin(a), math.cos(a)])
    q = 0.5 * RHO * U**2 * C * DR
    cl, cd = dickinson_1999(alpha_deg)
    assert f @ e_lift / q == pytest.approx(cl, rel=1e-12)
    assert f @ e_drag / q == pytest.approx(cd, rel=1e-12)
    assert f[0] == 0.0  # no spanwise force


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


def test_published_table_values_at_45_deg():
    f = strip_force(np.array([0.0, math.cos(math.pi / 4), -math.sin(math.pi / 4)]))
    q = 0.5 * RHO * C * DR
    lift = f @ np.array([0, math.sin(math.pi / 4), math.cos(math.pi / 4)]) / q
    drag = -f @ np.array([0, math.cos(math.pi / 4), -math.sin(math.pi / 4)]) / q
    assert (lift, drag) == (pytest.approx(1.80, abs=0.01), pytest.approx(1.70, abs=0.01))


def test_trailing_edge_first_mirrors_leading_edge_first():
    a = math.radians(30)
    le_first = strip_force(np.array([0.0, math.cos(a), -math.sin(a)]))
    te_first = strip_force(np.array([0.0, -math.cos(a), -math.sin(a)]))
    assert te_first[2] == pytest.approx(le_first[2])
    assert te_first[1] == pytest.approx(-le_first[1])


def test_rotational_circulation_sane_dickinson():
    U, omega = 2.0, 15.0
    a = math.radians(40)
    v = np.array([0.0, U * math.cos(a), -U * math.sin(a)])
    extra = strip_force(v, omega=(omega, 0, 0))[2] - strip_force(v)[2]
    rotational = math.pi * (0.75 - X0) * RHO * U * omega * C**2 * DR
    # the rotating normal also changes the added-mass momentum: rho pi c^2/4 U omega cos(alpha)
    added = RHO * math.pi * C**2 / 4 * U * omega * math.cos(a) * DR
    assert extra == pytest.approx(rotational + added, rel=1e-9)


def test_added_mass_of_a_plate_accelerated_normal_to_itself():
    acc = 40.0
    f = strip_force(np.zeros(3), hinge_acc=(0.0, 0.0, acc))
    assert f[2] == pytest.approx(-RHO * math.pi * C**2 / 4 * DR * acc, rel=1e-12)
    assert abs(f[1]) < 1e-18


def _mean_lift(vehicle, kinematics):
    sim = Simulator(vehicle, kinematics=kinematics, clamp_body=True)
    return measure_wrench(sim)[0][2]


def test_mean_lift_doubles_with_density(fmav):
    kin = fmav.default_kinematics
    base = _mean_lift(fmav, kin)
    dense = _mean_lift(dataclasses.replace(fmav, fluid_density=2 * fmav.fluid_density), kin)
    assert base > 0
    assert dense / base == pytest.approx(2.0, rel=0.02)


def test_mean_lift_scales_with_frequency_squared(fmav):
    lifts = {f: _mean_lift(fmav, Harmonic(frequency=f, stroke_amplitude_deg=120)) for f in (20.0, 25.0, 31.25)}
    for f, lift in lifts.items():
        assert lift / lifts[25.0] == pytest.approx((f / 25.0) ** 2, rel=0.02)
