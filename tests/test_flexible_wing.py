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
    sim = Simulator(fmav, clamp_body=True, structure=FlexibleWings(fmav.structure, added_mass=True))
    sim.step(4 * sim.steps_per_wingbeat)
    tip = sim.structure.tip_deflection()
    assert 1e-4 < np.abs(tip).max() < 0.1 * fmav.planform.length
    assert tip[0] == pytest.approx(-tip[1], rel=1e-6)  # mirror-image wings (mirror-image frames)
    f1, f2, a = sim.structure.rms[0]
    assert f1 > 0 and f2 > 0 and a > 0
    # the aerodynamic part of the split is the strips' wing-normal load (including the fluid's added mass on
    # the elastic motion, -rho pi c^2/4 dr (w'' + y_mid twist'') per strip) distributed to the lumps; a strip
    # inboard of the first lump shares its load with the clamp in proportion to its distance
    st = sim.structure
    fz = sim.loads.strip_array[0, :, 8]
    r, x1 = sim.strips.radius, st.beam.x[0]
    clamp = np.sum(np.where(r < x1, (1 - r / x1) * fz, 0.0))
    assert st.split[0, 2] + clamp == pytest.approx(fz.sum(), rel=1e-9)
    # the lumps' share of that added mass is -M_a a (implicit coupling: the end-of-step acceleration)
    assert st.added_mass_load[0] == pytest.approx(-(st.Ma @ st.a[0])[:st.beam.n].sum(), rel=1e-9)
    assert abs(st.added_mass_load[0]) > 1e-4 * np.abs(fz).sum()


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


def test_prescribed_deflection_does_not_kick_the_body_on_its_first_step(fmav):
    """The fitted deflection starts with elastic momentum of its own: the first step only records it;
    handing over its change from the reset's zero would give one step's impulse (measured before the
    fix: 38 mN on the first step of this case)."""
    from fmav_mujoco.structure.wing import PrescribedDeflection

    n = fmav.structure.lumps
    t = np.linspace(0.0, 0.04, 80, endpoint=False)
    shape = (np.arange(1, n + 1) / n) ** 2
    bend = 2e-3 * np.sin(2 * np.pi * 25.0 * t)[:, None] * shape  # moving fastest at t = 0
    struct = PrescribedDeflection(fmav.structure, t, bend, n_harmonics=5, period=0.04)
    sim = Simulator(fmav, clamp_body=True, aero="none", structure=struct)
    elastic = []
    for _ in range(sim.steps_per_wingbeat // 4):
        sim.step()
        elastic.append(np.linalg.norm(struct.hinge_wrench[:, 0:3] - sim.loads.wing_array[:, 0:3], axis=1).max())
    elastic = np.array(elastic)
    assert elastic[0] < 1e-12 and elastic[1:].max() > 0.0
    assert elastic[1] < 2.0 * elastic[2:].max()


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
    from fmav_mujoco.structure.wing import WingStructure, lump_table, structure_step, wing_beam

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
    flex, split, added, work = np.zeros((1, n, 3)), np.zeros((1, 3)), np.zeros(1), np.zeros((8, 2 * n))
    mom, hinge, iters = np.zeros((1, 6)), np.zeros((1, 6)), np.zeros(1, dtype=np.int64)
    args = (np.zeros((2, 3)), xmat, cvel, np.array([1]), np.zeros((1, 6)), strips,
            np.zeros((1, 12)), lump_table(b), np.zeros((n, 3)), to_lumps, np.eye(n), M, C, K, np.zeros_like(M), E,
            np.zeros_like(M),
            np.array([g.h, g.beta, g.gamma, g.am, g.af]), 0,
            np.array([1e-10, 100.0, 0.1, 0.45, 0.01, 1.0]), 1.0, d, v, a, fp, mom, flex, split, added, hinge, iters,
            work)
    for _ in range(20000):
        assert structure_step(*args) == 0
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
    # the vortex tier's first-wingbeat lift moves by a few 1e-3 under perturbations as small as the stiff
    # wing's 1e-5 rad of twist (measured -0.4 % without, -0.7 % with the elastic root reaction; the
    # quasi-steady tier agrees to 3e-5 either way)
    assert stiff == pytest.approx(rigid, rel=0.01)
    assert np.abs(sim.strip_flex[:, :, 0]).max() > 1e-3  # rad of elastic twist
    assert abs(soft / rigid - 1.0) > 0.01


def _kernel_args(beam, h, d, v, a, coupling_mode=1):
    """The numba structure step's arguments for one wing at rest in the world frame (no rotation, no aero)."""
    from fmav_mujoco.structure.integrators import GeneralizedAlpha
    from fmav_mujoco.structure.wing import lump_table

    n = beam.n
    M, K = beam.coupled_matrices()
    C = np.zeros_like(M)
    g = GeneralizedAlpha(M, K, C, h=h, rho_inf=0.9)
    E = np.linalg.inv((1 - g.am) * M + (1 - g.af) * g.gamma * h * C + (1 - g.af) * g.beta * h * h * K)
    hinge = np.zeros((1, 6))
    args = (np.zeros((1, 3)), np.eye(3).reshape(1, 9), np.zeros((1, 6)), np.array([0]),
            np.zeros((1, 6)), np.zeros((1, 1, 14)), np.zeros((1, 12)), lump_table(beam), np.zeros((1, 3)),
            np.zeros((n, 1)), np.zeros((1, n)), M, C, K, np.zeros_like(M), E, np.zeros_like(M),
            np.array([g.h, g.beta, g.gamma, g.am, g.af]), coupling_mode, np.array([1e-10, 100, 0.1, 0.45, 0.01, 1.0]),
            1.0, d, v, a, np.zeros((1, 2 * n)), np.zeros((1, 6)), np.zeros((1, 1, 3)), np.zeros((1, 3)), np.zeros(1),
            hinge,
            np.zeros(1, dtype=np.int64), np.zeros((8, 2 * n)))
    return args, hinge


def test_root_reaction_of_a_vibrating_cantilever_is_the_analytic_root_shear():
    """Free vibration in the first mode of a uniform cantilever: the wrench the beam hands to its (fixed)
    hinge is the continuous beam's root shear sigma_1 beta_1^3 EI w_tip and root moment beta_1^2 EI w_tip
    (phi = cosh - cos - sigma (sinh - sin), phi(L) = 2, phi'''(0) = -2 sigma beta^3, phi''(0) = 2 beta^2),
    pulling the hinge toward the deflected tip; measured 0.18 % and 0.08 % at n = 20."""
    import math

    from fmav_mujoco.structure.beam import CANTILEVER_BETA_L, LumpedBeam
    from fmav_mujoco.structure.wing import structure_step

    EI, mu, L, n = 2e-3, 0.01, 0.06, 20
    beam = LumpedBeam(L, n, EI, mu, gj=1e-3, ip=1e-6, e=0.0)
    modes = beam.bending_modes()
    w1 = modes.omega[0]
    d, v, a = np.zeros((1, 2 * n)), np.zeros((1, 2 * n)), np.zeros((1, 2 * n))
    d[0, :n] = modes.shapes[:, 0] / modes.shapes[-1, 0] * 1e-3
    a[0, :n] = -w1**2 * d[0, :n]
    h = 0.01 / w1
    args, hinge = _kernel_args(beam, h, d, v, a)
    shear, moment, tip = [], [], []
    for _ in range(int(2 * math.pi / (w1 * h))):
        t0 = d[0, n - 1]
        assert structure_step(*args) == 0
        shear.append(hinge[0, 2])
        moment.append(hinge[0, 4])  # about the wing-frame y (the chord): M_y = -x F_z
        tip.append(0.5 * (t0 + d[0, n - 1]))  # the reaction is the momentum change over the step
    shear, moment, tip = map(np.array, (shear, moment, tip))
    bl = CANTILEVER_BETA_L[0] / L
    sigma = (math.sinh(bl * L) - math.sin(bl * L)) / (math.cosh(bl * L) + math.cos(bl * L))
    np.testing.assert_allclose(shear, sigma * bl**3 * EI * tip, atol=0.005 * np.abs(shear).max())
    np.testing.assert_allclose(moment, -bl**2 * EI * tip, atol=0.005 * np.abs(moment).max())


def test_free_flexible_vehicle_conserves_momentum_through_the_root_reaction(fmav):
    """Gravity and aerodynamics off, free vehicle: MuJoCo's momentum plus the elastic motion's (handed over
    by the structure) stays put while the elastic momentum swings (measured: 7 % of its range for P, 5 % for
    L; the rest is MuJoCo's own step error with flapping wings); without the reaction the sum swings with
    the elastic momentum."""
    import mujoco

    def swings(root_reaction):
        sim = Simulator(fmav, aero="none", structure=FlexibleWings(fmav.structure, root_reaction=root_reaction))
        sim.model.opt.gravity[:] = 0.0
        sim.reset()
        m, d, st = sim.model, sim.data, sim.structure
        root = sim.root_body_id
        mass = m.body_subtreemass[root]
        spw = sim.steps_per_wingbeat
        sim.step(spw)
        rows = []
        for _ in range(2 * spw):
            sim.step()
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_comVel(m, d)
            mujoco.mj_subtreeVel(m, d)
            P = mass * d.subtree_linvel[root]
            L = d.subtree_angmom[root] + np.cross(d.subtree_com[root], P)  # about the world origin
            rows.append(np.concatenate([P, st._mom[:, 0:3].sum(0), L, st._mom[:, 3:6].sum(0)]))
        rows = np.array(rows)
        swing = lambda x: (x.max(0) - x.min(0)).max()  # noqa: E731
        return (swing(rows[:, 3:6]), swing(rows[:, 0:3] + rows[:, 3:6]) / swing(rows[:, 3:6]),
                swing(rows[:, 6:9] + rows[:, 9:12]) / swing(rows[:, 9:12]))

    p_el, p_total, l_total = swings(True)
    assert p_el > 1e-4  # kg m/s: the elastic momentum is not negligible
    assert p_total < 0.15 and l_total < 0.15
    _, p_off, l_off = swings(False)
    assert p_off > 0.5 and l_off > 0.5


def test_clamped_flexible_wing_with_root_reaction_stays_bounded_and_tracks(fmav):
    """Default stiffness, quasi-steady aero, ten wingbeats: the deflection does not grow, the servos keep
    tracking (measured RMS 0.5-0.7 deg per joint, max 1.5 deg; rigid wings 0.3-0.4 / 1.0) while the hinge
    carries the elastic reaction."""
    sim = Simulator(fmav, clamp_body=True, structure="flexible")
    spw = sim.steps_per_wingbeat
    st = sim.structure
    tips, errs, extra = [], [], 0.0
    for _ in range(10 * spw):
        sim.step()
        tips.append(np.abs(st.tip_deflection()).max())
        errs.append(sim.tracking_error)
        extra = max(extra, np.abs(st.hinge_wrench[:, 0:3] - sim.loads.wing_array[:, 0:3]).max())
    tips, errs = np.array(tips), np.degrees(np.array(errs))
    assert np.all(np.isfinite(st.hinge_wrench))
    assert tips[5 * spw:].max() < 1.5 * tips[spw:5 * spw].max()
    late = errs[5 * spw:]
    assert np.sqrt(np.mean(late**2)) < 1.0 and np.abs(late).max() < 3.0
    assert extra > 0.05 * np.abs(sim.loads.wing_array[:, 0:3]).max()  # the reaction is really handed over


def test_in_loop_added_mass_staggered_diverges_aitken_matches_implicit_and_small_steps(fmav):
    """A flapping wing in a quiescent fluid five times as dense as air, loaded only by the fluid's added
    mass on its elastic motion (largest added-to-structural mass ratio of a mode ~2): the staggered
    exchange diverges within a wingbeat (measured: 41 steps), the Aitken sub-iterations (19 on average)
    stay bounded, equal the implicit scheme to 1e-6 and follow a four-times-smaller step over the second
    wingbeat (measured: tip histories 13 % RMS apart; dt/2 against dt/4: 4 %)."""
    import copy
    import dataclasses

    import mujoco
    import scipy.linalg

    from fmav_mujoco.sim import SimulationDiverged

    dense = dataclasses.replace(fmav, fluid_density=5 * fmav.fluid_density)

    def run(coupling, sub=1, wingbeats=2):
        model = copy.copy(dense.model)
        model.opt.timestep /= sub
        sim = Simulator(dense, aero="none", clamp_body=True, model=model, data=mujoco.MjData(model),
                        structure=FlexibleWings(dense.structure, coupling=coupling, added_mass=True))
        spw = sim.steps_per_wingbeat
        tips, iters = [], []
        for k in range(wingbeats * spw):
            sim.step()
            if (k + 1) % sub == 0 and k >= (wingbeats - 1) * spw:
                tips.append(sim.structure.tip_deflection()[0])
                iters.append(sim.structure.iterations[0])
        return np.array(tips), np.array(iters), sim

    _, _, sim = run("implicit", wingbeats=0)
    ratio = scipy.linalg.eigh(sim.structure.Ma, sim.structure.M, eigvals_only=True)[-1]
    assert ratio > 1.5
    with pytest.raises(SimulationDiverged):
        run("staggered", wingbeats=1)
    aitken, iters, _ = run("aitken")
    implicit, _, _ = run("implicit")
    fine, _, _ = run("implicit", sub=4)
    assert np.abs(aitken - implicit).max() < 1e-6 * np.abs(implicit).max()
    assert 1 < iters.mean() < 60
    rms = lambda x: np.sqrt(np.mean(x**2))  # noqa: E731
    assert rms(aitken - fine) < 0.2 * rms(fine)


def test_flexible_tier_rejects_bad_input(fmav):
    from fmav_mujoco.structure.wing import WingStructure, wing_beam

    with pytest.raises(ValueError, match="coupling"):
        FlexibleWings(fmav.structure, coupling="monolithic")
    with pytest.raises(ValueError, match="aitken_tol"):
        FlexibleWings(fmav.structure, aitken_tol=0.0)
    for kwargs, name in ((dict(ei_root=0.0, gj_root=1.0), "ei_root"), (dict(ei_root=1.0, gj_root=-1.0), "gj_root"),
                         (dict(ei_root=1.0, gj_root=1.0, lumps=0), "lumps"),
                         (dict(ei_root=1.0, gj_root=1.0, damping=-0.1), "damping")):
        with pytest.raises(ValueError, match=name):
            WingStructure(**kwargs)
    with pytest.raises(ValueError, match="wing_mass"):
        wing_beam(fmav.planform, 0.0, fmav.structure)


def test_elastic_added_mass_lowers_a_uniform_wing_by_the_strip_theory_factor():
    """A uniform plate beam (chord c, mass per length mu) in a fluid of density rho: 2-D strip theory adds
    rho pi c^2 / 4 per length to every section, so every bending mode drops by 1 / sqrt(1 + rho pi c^2 /
    (4 mu)); the tributary assembly of the strips' added masses (strips between the lumps) gives it
    (measured: 0.03 %, 0.2 %, 0.5 % on the first three modes)."""
    import math
    from types import SimpleNamespace

    import scipy.linalg

    from fmav_mujoco.structure.beam import LumpedBeam
    from fmav_mujoco.structure.wing import elastic_added_mass

    L, c, mu, rho, n, ns = 0.06, 0.02, 0.004, 5.0, 20, 37
    beam = LumpedBeam(L, n, 2e-3, mu, gj=1e-3, ip=mu * c * c / 12, e=0.0)
    edges = np.linspace(0.0, L, ns + 1)
    r = 0.5 * (edges[1:] + edges[:-1])
    strips = SimpleNamespace(chord=np.full(ns, c), width=np.diff(edges),
                             mid_chord_point=np.column_stack([r, np.zeros(ns), np.zeros(ns)]))
    nodes = np.concatenate([[0.0], beam.x])
    to_lumps = np.column_stack([beam.tributary_loads(r, np.eye(ns)[j]) for j in range(ns)])
    to_strips = np.stack([np.interp(r, nodes, np.concatenate([[0.0], np.eye(n)[i]])) for i in range(n)], axis=1)
    Ma = elastic_added_mass(beam, strips, rho, to_lumps, to_strips)
    np.testing.assert_allclose(Ma, Ma.T, atol=1e-15)
    vac = beam.bending_modes().omega[:3]
    wet = np.sqrt(scipy.linalg.eigh(beam.K_tilde, np.diag(beam.masses) + Ma[:n, :n], eigvals_only=True)[:3])
    expected = 1.0 / math.sqrt(1.0 + rho * math.pi * c * c / (4 * mu))
    np.testing.assert_allclose(wet / vac, expected, rtol=0.01)
