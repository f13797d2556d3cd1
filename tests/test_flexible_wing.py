"""The flexible wing in the loop: stiff limit equals the rigid wing; the default FMAV hovers flexibly."""

import numpy as np
import pytest

from fmav_mujoco import Simulator
from fmav_mujoco.control.trim import measure_wrench
from fmav_mujoco.hover import fly_hover
from fmav_mujoco.structure.wing import FlexibleWings


def test_stiff_flexible_wing_matches_the_rigid_wing(fmav):
    kin = fmav.default_kinematics
    rigid = measure_wrench(Simulator(fmav, clamp_body=True, kinematics=kin), wingbeats=2)[0]
    stiff = Simulator(fmav, clamp_body=True, kinematics=kin, structure=FlexibleWings(fmav.structure.scaled(1000.0)))
    flexed = measure_wrench(stiff, wingbeats=2, settle=2)[0]
    assert flexed[2] == pytest.approx(rigid[2], rel=0.01)
    assert np.abs(stiff.structure.tip_deflection()).max() < 1e-5


def test_default_wing_deflects_and_its_loads_split(fmav):
    sim = Simulator(fmav, clamp_body=True, structure="flexible")
    sim.step(4 * sim.steps_per_wingbeat)
    tip = sim.structure.tip_deflection()
    assert 1e-4 < np.abs(tip).max() < 0.1 * fmav.planform.length
    assert tip[0] == pytest.approx(-tip[1], rel=1e-6)  # mirror-image wings (mirror-image frames)
    f1, f2, a = sim.structure.rms[0]
    assert f1 > 0 and f2 > 0 and a > 0
    # the aerodynamic part of the split is the strips' wing-normal load distributed to the lumps; a strip
    # inboard of the first lump shares its load with the clamp in proportion to its distance
    fz = sim.loads.strip_array[0, :, 8]
    r, x1 = sim.strips.radius, sim.structure.beam.x[0]
    clamp = np.sum(np.where(r < x1, (1 - r / x1) * fz, 0.0))
    assert sim.structure.split[0, 2] + clamp == pytest.approx(fz.sum(), rel=1e-9)


def test_flexible_hover_two_seconds(fmav):
    res = fly_hover(fmav, duration=2.0, structure="flexible")
    sim = res.sim
    assert np.all(np.isfinite(sim.data.qpos)) and sim.warnings() == {}
    assert res.max_deviation < fmav.planform.length
    assert res.mean_lift_over_weight == pytest.approx(1.0, abs=0.02)
    assert np.all(np.isfinite(sim.structure.d))


def test_unknown_structure_is_refused(fmav):
    with pytest.raises(ValueError, match="structure"):
        Simulator(fmav, structure="elastic")


def test_analytic_mode_reproduces_the_predictive_split(fmav):
    """Deflections recorded from the predictive beam model, fed back as 'measured' tables, give the same
    F1, F2 and A (the seed's analytic mode checked against its predictive mode)."""
    from fmav_mujoco.structure.wing import PrescribedDeflection

    n = fmav.structure.lumps
    pred = Simulator(fmav, clamp_body=True, structure="flexible")
    spw = pred.steps_per_wingbeat
    pred.step(5 * spw)  # transients have decayed (first mode ~205 Hz, 3 % damping)
    t, bend, tw, split_p = [], [], [], []
    for _ in range(spw):
        pred.step()
        t.append(pred.time)
        bend.append(pred.structure.d[0, :n].copy())
        tw.append(pred.structure.d[0, n:].copy())
        split_p.append(pred.structure.split[0].copy())
    period = spw * pred.dt
    ana = Simulator(fmav, clamp_body=True,
                    structure=PrescribedDeflection(fmav.structure, t, bend, tw, n_harmonics=80, period=period))
    ana.step(5 * spw)
    split_a = []
    for _ in range(spw):
        ana.step()
        split_a.append(ana.structure.split[0].copy())
    split_p, split_a = np.array(split_p), np.array(split_a)
    # F1 differs only through the servo tracking, which the slightly different aero loads perturb
    for k, tol in ((0, 0.01), (1, 0.05), (2, 0.02)):
        err = np.sqrt(np.mean((split_a[:, k] - split_p[:, k]) ** 2)) / np.sqrt(np.mean(split_p[:, k] ** 2))
        assert err < tol, (k, err)


def test_prescribed_deflection_rejects_bad_tables(fmav):
    from fmav_mujoco.structure.wing import PrescribedDeflection

    t = np.linspace(0, 0.04, 50, endpoint=False)
    with pytest.raises(ValueError, match="shape"):
        PrescribedDeflection(fmav.structure, t, np.zeros((50, 3)))
    bad = t.copy()
    bad[10] = bad[9]
    with pytest.raises(ValueError, match="increasing"):
        PrescribedDeflection(fmav.structure, bad, np.zeros((50, fmav.structure.lumps)))


def test_spinning_wing_settles_on_the_stiffened_static_deflection(fmav):
    """The numba structure step with a steady spin s about the wing normal and a uniform normal load
    settles on (K~ + K_G(s^2)) w = F, the rotating-beam statics (structure.md 5.3)."""
    from fmav_mujoco.structure.inertial import rotating_stiffness
    from fmav_mujoco.structure.integrators import GeneralizedAlpha, modal_damping
    from fmav_mujoco.structure.wing import WingStructure, structure_step, wing_beam

    props = WingStructure(ei_root=3e-3, gj_root=6e-4, ei_decay=2.0, gj_decay=2.0, damping=0.5)
    b = wing_beam(fmav.planform, fmav.wing_mass, props)
    n = b.n
    M, K = b.coupled_matrices()
    C = modal_damping(M, K, 0.5)
    h = 2e-4
    g = GeneralizedAlpha(M, K, C, h=h, rho_inf=0.9)
    E = np.linalg.inv((1 - g.am) * M + (1 - g.af) * g.gamma * h * C + (1 - g.af) * g.beta * h * h * K)
    spin = 400.0  # rad/s about the wing normal
    xmat = np.eye(3).reshape(1, 9).repeat(2, axis=0)
    cvel = np.zeros((2, 6))
    cvel[1, 2] = spin
    strips = np.zeros((1, n, 14))
    strips[0, :, 8] = 1e-3  # N on each "strip", placed at the lumps themselves
    to_lumps = np.eye(n)
    d, v, a, fp = np.zeros((1, 2 * n)), np.zeros((1, 2 * n)), np.zeros((1, 2 * n)), np.zeros((1, 2 * n))
    flex, split, work = np.zeros((1, n, 3)), np.zeros((1, 3)), np.zeros((4, 2 * n))
    for _ in range(20000):
        structure_step(xmat, cvel, np.array([1]), np.zeros((1, 6)), strips, b.masses, b.x, b.e, to_lumps,
                       np.eye(n), M, C, K, E, np.array([g.h, g.beta, g.gamma, g.am, g.af]),
                       b.centrifugal_tension(1.0), b.element_lengths, d, v, a, fp, flex, split, work)
    expected = np.linalg.solve(b.K_tilde + rotating_stiffness(b, (0.0, 0.0, spin)), np.full(n, 1e-3))
    np.testing.assert_allclose(d[0, :n], expected, rtol=1e-3)
    plain = np.linalg.solve(b.K_tilde, np.full(n, 1e-3))
    assert abs(expected[-1]) < 0.99 * abs(plain[-1])  # the spin really stiffens it


def test_vortex_tier_in_the_aeroelastic_loop(fmav):
    """The elastic twist and bending rate feed the vortex tier's strips too: a 1000x stiffer wing gives
    the rigid wing's first-wingbeat lift, the default wing deflects and changes it."""
    n = Simulator(fmav, clamp_body=True).steps_per_wingbeat

    def first_wingbeat_lift(structure):
        sim = Simulator(fmav, aero="vortex", clamp_body=True, structure=structure)
        fz = 0.0
        for _ in range(n):
            sim.step()
            fz += sim.loads.wing_array[:, 2].sum()
        return fz / n, sim

    rigid, _ = first_wingbeat_lift(None)
    stiff, _ = first_wingbeat_lift(FlexibleWings(fmav.structure.scaled(1000.0)))
    soft, sim = first_wingbeat_lift("flexible")
    assert stiff == pytest.approx(rigid, rel=0.005)
    assert np.abs(sim.strip_flex[:, :, 0]).max() > 1e-3  # rad of elastic twist
    assert abs(soft / rigid - 1.0) > 0.01
