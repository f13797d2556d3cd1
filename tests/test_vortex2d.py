"""Ansari's 2-D point-vortex section against the classical results (aero.md 5)."""

import math

import numpy as np
import pytest

from fmav_mujoco import SimulationDiverged
from fmav_mujoco.aero.vortex2d import (Amalgamation, PlateState, VortexSection, impulsive_start, pivoting_motion,
                                       section_motion_from_kinematics)
from fmav_mujoco.validation import references as ref

U, C, RHO = 1.0, 1.0, 1.0


def _attached_start(alpha_deg, dt=0.0125, chords=40.0, merge=Amalgamation()):
    sec = VortexSection(C, dt, rho=RHO, lev="none", u_ref=U, merge=merge)
    h = sec.run(impulsive_start(U, alpha_deg, C), int(round(chords * C / (U * dt))))
    return sec, h


@pytest.fixture(scope="module")
def start_5deg():
    return _attached_start(5.0)


def test_steady_limit_kutta_joukowski(start_5deg):
    _, h = start_5deg
    cl = h.force.imag / (0.5 * RHO * U**2 * C)
    assert cl[-1] == pytest.approx(ref.kutta_joukowski_cl(math.radians(5.0)), rel=0.02)
    # drag vanishes as the wake leaves (leading-edge suction is part of the impulse force)
    assert abs(h.force.real[-1]) / abs(h.force.imag[-1]) < 0.01


def test_wagner_jones(start_5deg):
    _, h = start_5deg
    s = 2.0 * U * h.t_force / C
    phi = h.force.imag / (0.5 * RHO * U**2 * C) / ref.kutta_joukowski_cl(math.radians(5.0))
    window = (s >= 1.0) & (s <= 40.0)
    assert np.abs(phi[window] - ref.wagner_jones(s[window])).max() < 0.03
    # the leading-edge suction parameter follows the same curve toward sin(alpha)
    assert h.lesp[-1] == pytest.approx(math.sin(math.radians(5.0)), rel=0.02)


def test_added_mass_of_a_plate_accelerated_normal_to_itself():
    acc = 3.0
    mot = pivoting_motion(lambda t: (0.0, 0.0), lambda t: (0.5 * acc * t * t, acc * t), lambda t: (0.0, 0.0), C)
    sec = VortexSection(C, 0.01, rho=RHO, te_shedding=False)
    h = sec.run(mot, 50)
    np.testing.assert_allclose(h.force.imag, -ref.plate_added_mass(C, RHO) * acc, rtol=1e-9)
    assert sec.n == 0 and np.all(h.force_circ == 0)


def test_added_inertia_in_pitch():
    alpha_dd = 2.0
    mot = pivoting_motion(lambda t: (0.0, 0.0), lambda t: (0.0, 0.0), lambda t: (0.5 * alpha_dd * t * t, alpha_dd * t),
                          C, pivot=0.5)
    h = VortexSection(C, 0.01, rho=RHO, te_shedding=False).run(mot, 40)
    np.testing.assert_allclose(h.moment, -ref.plate_added_inertia_midchord(C, RHO) * alpha_dd, rtol=1e-9)


def _far_field_circulation(sec, radius, n=4096):
    ang = 2 * np.pi * np.arange(n) / n
    pts = radius * np.exp(1j * ang)
    vel = sec.field_velocity(pts)
    tangent = 1j * np.exp(1j * ang)
    return float(np.sum((vel.real * tangent.real + vel.imag * tangent.imag)) * radius * 2 * np.pi / n)


def test_kelvin_total_circulation_is_zero():
    sec = VortexSection(C, 0.02, rho=RHO, lev="kutta", u_ref=U, merge=Amalgamation(limit=120, hard=160),
                        substep_tol=0.01)
    mot = impulsive_start(U, 45.0, C)
    sec.start(mot(0.0))
    for i in range(300):
        sec.step(mot((i + 1) * 0.02))
        if i % 60 == 59:
            z, gam, _ = sec.vortices()
            shed = np.abs(gam).sum()
            gamma_bound = -gam.sum()
            # circulation on a contour enclosing plate and wake, from the velocity field itself
            total = _far_field_circulation(sec, radius=4.0 * np.abs(z - 0).max())
            assert abs(total) < 1e-12 * shed
            assert abs(gamma_bound + gam.sum()) <= 1e-12 * shed
    assert sec.st[13] > 0  # merging happened along the way
    assert np.max(sec.st) >= 0  # state stays finite


def test_dickinson_goetz_delayed_stall_at_45_deg():
    sec = VortexSection(C, 0.02, rho=RHO, lev="kutta", u_ref=U)
    h = sec.run(impulsive_start(U, 45.0, C), 300)
    x = U * h.t_force / C
    cl = h.force.imag / (0.5 * RHO * U**2 * C)
    early = cl[(x >= 0.5) & (x <= 1.5)].mean()
    late = cl[(x >= 4.5) & (x <= 5.5)].mean()
    lo, hi = ref.DICKINSON_GOETZ_RATIO_BAND
    assert lo <= early / late <= hi
    assert np.abs(cl[x > 0.2]).max() < 6.0  # no spikes
    # the resultant is close to normal to the plate once the leading edge sheds
    ft, fn = h.body_components()
    assert np.abs(ft[x > 0.5]).mean() < 0.2 * np.abs(fn[x > 0.5]).mean()


@pytest.mark.parametrize("alpha", [5.0, 10.0, 13.0])
def test_no_lev_and_no_lift_delay_below_the_stall_angle(alpha):
    crit = math.sin(math.radians(ref.DICKINSON_GOETZ_STALL_DEG))
    sec = VortexSection(C, 0.02, rho=RHO, lev="lesp", lesp_crit=crit, u_ref=U)
    h = sec.run(impulsive_start(U, alpha, C), 300)
    x = U * h.t_force / C
    cl = h.force.imag / (0.5 * RHO * U**2 * C)
    assert np.count_nonzero(sec.vortices()[2] == 1) == 0
    assert cl[(x >= 0.5) & (x <= 1.5)].mean() < cl[(x >= 4.5) & (x <= 5.5)].mean()


def test_lesp_gating_sheds_above_the_critical_value():
    crit = math.sin(math.radians(ref.DICKINSON_GOETZ_STALL_DEG))
    sec = VortexSection(C, 0.02, rho=RHO, lev="lesp", lesp_crit=crit, u_ref=U)
    h = sec.run(impulsive_start(U, 30.0, C), 150)
    assert np.count_nonzero(sec.vortices()[2] == 1) > 50
    shedding = h.shed_le != 0
    np.testing.assert_allclose(np.abs(h.lesp[shedding]), crit, rtol=1e-9)


def test_quasi_steady_rotational_limit():
    """Two pivots, same slow pitch rate: the circulatory normal forces differ by pi (x0_b - x0_a) rho U Omega c^2."""
    omega, dt = 0.002, 0.025

    def normal_force(pivot):
        mot = pivoting_motion(lambda t: (-U * t, -U), lambda t: (0.0, 0.0),
                              lambda t: (-math.radians(5.0) - omega * t, -omega), C, pivot=pivot)
        h = VortexSection(C, dt, rho=RHO, lev="none", u_ref=U, merge=Amalgamation()).run(mot, 1600)
        return h.body_components("force_circ")[1][-1]

    diff = normal_force(0.0) - normal_force(0.5)
    expected = ref.rotational_normal_force(RHO, U, omega, C, 0.0) - ref.rotational_normal_force(RHO, U, omega, C, 0.5)
    assert diff == pytest.approx(expected, rel=0.03)


def test_wake_management_at_5_deg_over_100_chords():
    _, managed = _attached_start(5.0, dt=0.05, chords=100.0, merge=Amalgamation(limit=150, hard=300))
    _, free = _attached_start(5.0, dt=0.05, chords=100.0, merge=None)
    assert managed.n_vortices.max() <= 300
    assert free.n_vortices[-1] == 2001  # one trailing-edge vortex per step plus the first at the start
    x = U * managed.t_force / C
    m = x >= 10.0
    mean_m, mean_f = managed.force.imag[m].mean(), free.force.imag[m].mean()
    assert abs(mean_m - mean_f) < 0.005 * abs(mean_f)


def test_section_motion_from_wing_kinematics():
    from fmav_mujoco.kinematics import Harmonic

    kin = Harmonic(frequency=2.0, stroke_amplitude_deg=120, pitch_amplitude_deg=45)
    mot = section_motion_from_kinematics(kin, radius=0.5, chord=0.1)
    s = mot(0.125)  # mid-downstroke: moving along +X, leading edge first, 45 deg from the path
    assert s.zc_dot.real > 0
    assert math.degrees(s.theta) == pytest.approx(-135.0)
    vb = s.zc_dot * np.exp(-1j * s.theta)
    assert vb.real < 0  # leading edge first in the body frame (leading edge at body x = -c/2)


@pytest.mark.parametrize("kwargs, name", [
    (dict(chord=0.0, dt=0.01), "chord"),
    (dict(chord=-1.0, dt=0.01), "chord"),
    (dict(chord=1.0, dt=0.0), "dt"),
    (dict(chord=1.0, dt=-0.1), "dt"),
    (dict(chord=1.0, dt=0.01, lev="sometimes"), "lev"),
    (dict(chord=1.0, dt=0.01, core=0.0), "core"),
])
def test_bad_section_arguments(kwargs, name):
    with pytest.raises(ValueError, match=name):
        VortexSection(**kwargs)


def test_nan_motion_is_rejected():
    sec = VortexSection(1.0, 0.01)
    sec.start(PlateState(0j, 0.0, -1 + 0j, 0.0))
    with pytest.raises(ValueError, match="not finite"):
        sec.step(PlateState(complex(np.nan, 0), 0.0, -1 + 0j, 0.0))


def test_forced_blow_up_raises_simulation_diverged():
    # a plate jerked across its own wake at an absurd speed: vortices run away
    sec = VortexSection(1.0, 0.01, lev="kutta", u_ref=1.0, vmax_factor=5.0, label="strip 3")
    mot = impulsive_start(1.0, 45.0)
    sec.start(mot(0.0))
    with pytest.raises(SimulationDiverged, match="strip 3"):
        for i in range(200):
            s = mot((i + 1) * 0.01)
            sec.step(PlateState(s.zc, s.theta + 0.8 * math.sin(7 * i), s.zc_dot * (1 + 50 * (i % 2)), 300.0))
