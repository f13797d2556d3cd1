"""Ansari's 2-D point-vortex section against the classical results (aero.md 5)."""

import math

import numpy as np
import pytest

from fmav_mujoco import SimulationDiverged
from fmav_mujoco.aero.vortex2d import (Amalgamation, PlateState, VortexSection, hover_2d, impulsive_start,
                                       section_motion_from_kinematics)
from fmav_mujoco.validation import checks
from fmav_mujoco.validation import references as ref

U, C, RHO = 1.0, 1.0, 1.0


def _attached_start(alpha_deg, dt=0.0125, chords=40.0, merge=Amalgamation()):
    sec = VortexSection(C, dt, rho=RHO, lev="none", u_ref=U, merge=merge)
    h = sec.run(impulsive_start(U, alpha_deg, C), int(round(chords * C / (U * dt))))
    return sec, h


def test_steady_limit_kutta_joukowski():
    r = checks.section_steady_limit()  # 2 pi sin(alpha) within 2 % by 40 chords
    assert r.passed, r
    h = r.data["history"]
    # drag vanishes as the wake leaves (leading-edge suction is part of the impulse force)
    assert abs(h.force.real[-1]) / abs(h.force.imag[-1]) < 0.01


def test_wagner_jones():
    r = checks.section_wagner()  # R.T. Jones' approximation within 0.03 for s in [1, 40]
    assert r.passed, r
    h = r.data["history"]
    # the leading-edge suction parameter follows the same curve toward sin(alpha)
    assert h.lesp[-1] == pytest.approx(math.sin(math.radians(5.0)), rel=0.02)


def test_added_mass_of_a_plate_accelerated_normal_to_itself():
    r = checks.section_added_mass()  # rho pi c^2/4 x acceleration, rtol 1e-9
    assert r.passed, r
    sec, h = r.data["section"], r.data["history"]
    assert sec.n == 0 and np.all(h.force_circ == 0)


def test_added_inertia_in_pitch():
    r = checks.section_added_inertia()  # rho pi c^4/128 x pitch acceleration, rtol 1e-9
    assert r.passed, r


def test_kelvin_total_circulation_is_zero():
    r = checks.section_kelvin()  # to 1e-12 of the total shed |Gamma| through merging and sub-steps
    assert r.passed, r
    sec = r.data["section"]
    assert sec.st[13] > 0  # merging happened along the way
    assert np.max(sec.st) >= 0  # state stays finite


def test_dickinson_goetz_delayed_stall_at_45_deg():
    r = checks.section_dickinson_goetz()  # C_L(0.5-1.5) / C_L(4.5-5.5 chords) in [1.3, 2.0]
    assert r.passed, r
    h, x, cl = r.data["history"], r.data["x"], r.data["cl"]
    assert np.abs(cl[x > 0.2]).max() < 6.0  # no spikes
    # the resultant is close to normal to the plate once the leading edge sheds
    ft, fn = h.body_components()
    assert np.abs(ft[x > 0.5]).mean() < 0.2 * np.abs(fn[x > 0.5]).mean()


def test_dickinson_goetz_at_converged_steps():
    """Acceptance at converged steps (dt 0.01 and 0.005 c/U) with the check's 0.05 c core: the ratio
    C_L(0.5-1.5) / C_L(4.5-5.5 chords) in [1.3, 2.0] at both steps, the first vortex lift peaking within
    2 chords and falling by more than 1.3 before 4 chords, the history converged (< 2 % RMS); at the
    default 0.025 c core the ratio is 1.26 (see the check's docstring)."""
    r = checks.section_dickinson_goetz_resolved()
    assert r.passed, r
    (dt1, ratio1, *_), (dt2, ratio2, _, _, x_peak, peak, trough) = r.data["rows"]
    assert (dt1, dt2) == (0.01, 0.005)
    assert abs(ratio1 / ratio2 - 1.0) < 0.02  # the step no longer sets the ratio
    assert x_peak <= 2.0 and peak / trough > 1.3
    assert r.data["change"] < 0.02


@pytest.mark.parametrize("alpha", checks.SECTION_NO_DELAY_ANGLES)
def test_no_lev_and_no_lift_delay_below_the_stall_angle(alpha):
    r = checks.section_no_delay_below_stall(alpha)  # no LEV, early lift below late lift
    assert r.passed, r


def test_lesp_gating_sheds_above_the_critical_value():
    crit = math.sin(math.radians(ref.DICKINSON_GOETZ_STALL_DEG))
    sec = VortexSection(C, 0.02, rho=RHO, lev="lesp", lesp_crit=crit, u_ref=U)
    h = sec.run(impulsive_start(U, 30.0, C), 150)
    assert np.count_nonzero(sec.vortices()[2] == 1) > 50
    shedding = h.shed_le != 0
    np.testing.assert_allclose(np.abs(h.lesp[shedding]), crit, rtol=1e-9)


def test_quasi_steady_rotational_limit():
    """Two pivots, same slow pitch rate: the circulatory normal forces differ by pi (x0_b - x0_a) rho U Omega c^2."""
    r = checks.section_rotational_limit()  # within 3 %
    assert r.passed, r


def test_wake_management_at_5_deg_over_100_chords():
    r = checks.section_wake_management_5()  # count <= 300 (unmanaged 2001), mean lift within 0.5 %
    assert r.passed, r
    managed, free = r.data["managed"], r.data["free"]
    assert managed.n_vortices.max() <= 300
    assert free.n_vortices[-1] == 2001  # one trailing-edge vortex per step plus the first at the start


def test_wake_management_at_45_deg_over_100_chords():
    """Both edges shedding (a vortex street): Spalart merging beyond a chord from the plate keeps the
    count bounded and the mean lift and drag over 10-100 chords within 3 % of the unmanaged wake's
    (the street is chaotic, single runs scatter: last measured -0.7 % lift, -0.8 % drag at dt = 0.05 c/U)."""
    r = checks.section_wake_management_45()
    assert r.passed, r


DELAYED_ENSEMBLE = ("the stricter reading (lift and drag each within 3 %; the acceptance is the mean force, "
                    "test_wake_management_over_20_hover_cycles_on_the_mean_force): undecided at the decisive look "
                    "(480 pairs, set beforehand), lift -4.94 % +- 1.48 % (95 % -7.84 .. -2.03 %), drag +0.73 % "
                    "+- 0.39 % (1 SE); merging biases the small delayed lift (C_L 0.28) by -2 to -8 % (95 %), "
                    "about -0.014")


@pytest.mark.parametrize("timing", ["advanced"])
def test_wake_management_over_20_hover_cycles(timing):
    """2-D hover, 20 cycles, one managed / unmanaged pair: merging beyond a chord from the stroke path,
    merged vortices capped at 0.5 u_ref c and the farthest vortex merging above 1000 keeps the count at
    <= 1000 (unmanaged > 6000), and the managed run has no spike beyond twice the unmanaged run's
    largest |C_L| (measured 5.88 against 6.29). Its mean lift and drag are not asserted: one pair
    scatters with an SD of about 11 % (this one: +11 % lift, +6 % drag), so the 3 % bar is the
    ensemble test's below. One timing only: the unmanaged run costs 2.5 min of one core (the check
    registers all three)."""
    r = checks.section_hover_wake_management(timing)
    assert r.passed, r
    assert np.isfinite(r.data["cl"]).all() and r.data["cl"].size == r.data["cl_free"].size == 3000


@pytest.mark.parametrize("timing", [
    "advanced",
    "symmetric",
    pytest.param("delayed", marks=pytest.mark.xfail(strict=True, reason=DELAYED_ENSEMBLE)),
])
def test_wake_management_over_20_hover_cycles_by_the_shipped_ensemble(timing):
    """The 20-cycle hover bar in its stricter reading (mean lift and mean drag each; the acceptance is
    the mean force, the test after next) over the ensemble of rotation phases shipped with the package,
    with the check's merge (the farthest vortex merging above 1000): the 95 % interval (t, over the complete
    pairs) of the change of the ensemble mean lift and drag inside +-3 % (symmetric, 85 pairs: lift
    +0.49 % +- 0.57 %, drag +0.63 % +- 0.58 %; advanced, 395 pairs: lift -1.79 % +- 0.54 %, 95 %
    -2.86 .. -0.72 %, drag -0.66 % +- 0.22 %; 1 SE). The members are this machine kind's (their
    fingerprint); elsewhere there is nothing to judge. The xfail is strict: once the shipped members
    decide the delayed timing, its test says so."""
    r = checks.section_hover_wake_ensemble(timing)
    if r.data["summary"].pairs < 2:
        pytest.skip("no shipped ensemble member under this machine's model fingerprint: " + r.detail)
    assert r.passed, r


def test_the_delayed_ensemble_check_keeps_to_its_decisive_look():
    """The stopping rule fixed the delayed timing's one look at 480 complete pairs: members run after
    it (fresh pairs for the mean-force reading) must not enter the lift-and-drag verdict."""
    from fmav_mujoco.validation import hover_wake_ensemble as hwe

    r = checks.section_hover_wake_ensemble("delayed")
    if r.data["summary"].pairs < 2:
        pytest.skip("no shipped ensemble member under this machine's model fingerprint: " + r.detail)
    members, _ = hwe.stored_members(hwe.DATA_DIR, "delayed", 20, 150, data_dirs=())
    complete = hwe.complete_members(list(members.values()))
    assert hwe.DECISIVE_K["delayed"] == 480
    assert r.data["summary"].pairs == sum(1 for rec in complete if rec["k"] < 480)


@pytest.mark.parametrize("timing", ["advanced", "symmetric", "delayed"])
def test_wake_management_over_20_hover_cycles_on_the_mean_force(timing):
    """Acceptance (the reading adopted, see fmav_mujoco.validation.hover_wake_ensemble): the 20-cycle
    hover bar read on the mean force vector in the stroke frame (drag, lift): the 95 %
    ellipse of its change inside |delta| < 3 % (tests/test_mean_force_change.py checks the ellipse).
    Delayed: declared at its decisive look, decided on the fresh pairs k = 480-713 alone at one look
    (234 pairs: |delta| 1.24 %, ellipse 0.56 .. 2.39 %); advanced
    (395 pairs: 0.30 .. 1.60 %) and symmetric (85: 0 .. 2.02 %) were read after their pairs were
    seen, and pass the stricter lift-and-drag bar as well."""
    r = checks.section_hover_wake_mean_force(timing)
    if r.data["force_change"] is None:
        pytest.skip(r.detail)
    assert r.passed, r


@pytest.mark.parametrize("merge, name", [
    (Amalgamation(gamma_max=0.0), "gamma_max"),
    (Amalgamation(gamma_max=float("nan")), "gamma_max"),
    (Amalgamation(sweep=(0.0, 0.0, 1.0)), "sweep"),
    (Amalgamation(sweep=(0.0, 0.0, 1.0, float("inf"))), "sweep"),
])
def test_bad_amalgamation_arguments(merge, name):
    with pytest.raises(ValueError, match=name):
        VortexSection(1.0, 0.01, merge=merge)


def test_time_step_convergence_at_45_deg():
    """Acceptance: halving the step moves the 8-chord lift history < 2 % RMS, from 0.01 to 0.005 c/U
    (measured 0.9 %) and again from 0.005 to 0.0025 (1.7 %). The finer steps run below the lag
    (0.01 c/U), so this measures the convergence of the lagged scheme to the model it defines
    (forward Euler without the lag: 3.3 % and 2.7 %)."""
    r = checks.section_time_step_convergence_45()
    assert r.passed, r


def test_45_deg_lift_history_is_deterministic_to_round_off_over_8_chords():
    """The 2 % bar of the convergence check lies far above what round-off alone does to the 45 deg
    history (single- against double-precision pair sums at dt 0.005: 0.14 % RMS over 0.5-8 chords,
    1.4e-4 over 0.5-3 measured; forward Euler without the lag: 0.26 %, 2e-5), so the street is not
    chaotic over 8 chords and the step's change is discretisation error."""
    r = checks.section_time_step_convergence_45()
    floor, floor_early = r.data["roundoff"]
    assert floor < 0.2 * r.tolerance, r
    assert floor_early < 1e-3, r
    assert r.data["early"] > 10 * floor_early, r


@pytest.mark.parametrize("steps_per_cycle", checks.HOVER_STRESS_STEPS)
@pytest.mark.parametrize("timing", sorted(ref.WANG_HOVER_PHASES))
def test_hover_stress_wang_birch_dickinson(timing, steps_per_cycle):
    """Both edges shed through four cycles of the 2-D hover: no force spikes over cycles 2-4, and at
    every reversal the plate runs back into the vorticity it shed before (wake capture), so the test
    exercises the near-edge treatment (nascent vortices inside the edge cone, wall-limited cores,
    capture) rather than a wake left behind."""
    r = checks.section_hover_stress(timing, steps_per_cycle)
    assert np.all(np.isfinite(r.data["cl"]))
    assert r.passed, r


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
    (dict(chord=1.0, dt=0.01, nascent_angle_deg=0.0), "nascent_angle_deg"),
    (dict(chord=1.0, dt=0.01, wall_core=float("nan")), "wall_core"),
    (dict(chord=1.0, dt=0.01, precision="half"), "precision"),
    (dict(chord=1.0, dt=0.01, lag=-0.01), "lag"),
    (dict(chord=1.0, dt=0.01, lag=float("nan")), "lag"),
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


def test_circle_plane_cache_matches_a_fresh_map():
    """The kernels map each vortex to the circle plane once per sub-step and keep that cache in step
    with every guard push, capture, merge, drop and new vortex: at the end of a step it must equal a
    fresh map of the vortex positions at the plate's end state, bit for bit (a hover with merging,
    capture and guard pushes exercises all of them)."""
    import cmath

    from fmav_mujoco.aero import vortex_kernels as vk

    u_max = math.pi * ref.WANG_HOVER_A0_OVER_C
    sec = VortexSection(C, 1.0 / 150, lev="kutta", u_ref=u_max, merge=Amalgamation(limit=200, hard=260, near=1.0))
    mot = hover_2d(ref.WANG_HOVER_A0_OVER_C, 1.0, ref.WANG_HOVER_PHASES["advanced"], C)
    sec.start(mot(0.0))
    stale = 0
    for i in range(450):
        kin0 = sec._kin.copy()
        sec.step(mot((i + 1) / 150))
        zc, th, _, _, rot = vk._plate_at(kin0, sec._kin, 1.0)
        assert abs(rot - cmath.exp(1j * th)) == 0.0
        n = sec.n
        fresh = np.array([vk.to_circle((sec.z[k] - zc) * rot.conjugate(), 0.25 * C) for k in range(n)])
        stale += int(not np.array_equal(sec.work[3][:n], fresh))
    assert sec.st[vk.S_MERGED] > 0 and sec.st[vk.S_GUARDED] > 0
    assert stale == 0


def test_single_precision_pair_sums_match_double():
    """The float32 pair kernel (the fast tier's) against the float64 one on a section-like cloud with
    its images: relative error ~1e-6 (float32 rounding of the positions), not more."""
    from fmav_mujoco.aero import vortex_kernels as vk

    rng = np.random.default_rng(3)
    n = 300
    zeta = 0.25 * (1.05 + rng.exponential(2.0, n)) * np.exp(1j * rng.uniform(0, 2 * np.pi, n))
    src = np.concatenate([zeta, 0.0625 / zeta.conj()])
    gam = rng.normal(0.0, 0.01, n)
    cols = [zeta.real, zeta.imag, np.full(n, 0.00625**2), src.real, src.imag, np.concatenate([gam, -gam]),
            np.zeros(2 * n)]
    out = {}
    for dtype in (np.float64, np.float32):
        args = [np.ascontiguousarray(c, dtype=dtype) for c in cols]
        ox, oy = np.zeros(n, dtype), np.zeros(n, dtype)
        vk.pair_sums_serial(*args, n, 2 * n, ox, oy)
        out[dtype] = ox + 1j * oy
    err = np.abs(out[np.float32] - out[np.float64]).max() / np.abs(out[np.float64]).max()
    assert 1e-9 < err < 1e-5  # single precision really ran, and it is accurate


def test_single_precision_section_follows_the_double_precision_one():
    """Attached flow (no chaos): a 5-deg impulsive start with single-precision pair sums gives the
    double-precision lift history to 1e-5 of the steady lift over 10 chords."""
    hist = {}
    for precision in ("double", "single"):
        sec = VortexSection(1.0, 0.05, lev="none", precision=precision)
        hist[precision] = sec.run(impulsive_start(1.0, 5.0), 200).force.imag
    steady = np.abs(hist["double"][-20:]).mean()
    assert np.abs(hist["single"] - hist["double"]).max() < 1e-5 * steady
    assert not np.array_equal(hist["single"], hist["double"])


def test_a_translating_leading_edge_sheet_is_not_restarted_at_small_steps():
    """45-deg start at dt = 0.0025 c/U: the leading-edge sheet leaves forward of its edge, and a rule that
    restarted a sheet whose last vortex lay ahead of its moving edge re-seeded it every few steps here
    (38 restarts in the first chord), which made the shed strength alternate from step to step (mean
    |change| 0.22 of the mean rate; 0.8 with the former 0.05 c core). Now: none, and 0.002."""
    from fmav_mujoco.aero import vortex_kernels as vk

    dt = 0.0025
    sec = VortexSection(1.0, dt, lev="kutta")
    h = sec.run(impulsive_start(1.0, 45.0), int(round(1.0 / dt)))
    assert sec.st[vk.S_RESTART_LE] == 0 and sec.st[vk.S_RESTART_TE] == 0
    x = h.t
    rate = h.shed_le[(x > 0.3) & (x < 1.0)] / dt
    assert np.abs(np.diff(rate)).mean() < 0.05 * np.abs(rate.mean())


def test_rk2_leading_edge_shedding_converges_in_the_step():
    """45-deg start, both edges shedding, scheme "rk2" with its default core (0.0125 c): the
    leading-edge shedding rate over 0.3-1 chord is the same at dt 0.005 and 0.0025 c/U within 1 %, with
    no crossing or guard correction (measured 1.853, 1.857 U^2). With the 0.025 c core the resolved
    early leading-edge vortex (radius ~0.011 c) is smaller than the core, stays on the edge and is
    pressed into the plate: the rate fell to 0.12 U^2 with 655 corrections, which looked like a defect
    of the scheme. Forward Euler (0.025 c) still sheds at about 1.8 U^2 at these steps, because its
    growth of orbits inflates that vortex in proportion to the step."""
    from fmav_mujoco.aero import vortex_kernels as vk

    rates = {}
    for dt in (0.005, 0.0025):
        sec = VortexSection(1.0, dt, lev="kutta", scheme="rk2")
        assert sec.params[vk.P_CORE] == 0.0125
        h = sec.run(impulsive_start(1.0, 45.0), int(round(1.0 / dt)))
        assert sec.st[vk.S_GUARDED] == 0
        rates[dt] = float(np.mean(h.shed_le[(h.t > 0.3) & (h.t < 1.0)]) / dt)
    assert abs(rates[0.0025] / rates[0.005] - 1.0) < 0.01, rates
    assert 1.5 < abs(rates[0.0025]) < 2.2, rates  # Euler at these steps: 1.79, 1.78


def test_guard_keeps_even_the_newest_sheet_vortices_off_the_plate():
    """The guard pushes every vortex within (1 + guard) a of the circle back out to that radius, and
    the newest vortex of each sheet (exempt from it, so the trace is kept) to the nascent floor 1.01 a:
    a sheet vortex that a step left on the plate surface would otherwise be sent off by its image."""
    from fmav_mujoco.aero import vortex_kernels as vk

    a, rho, guard = 0.25, 1.0, 0.05
    zc, rot = 0.3 + 0.1j, complex(math.cos(0.4), math.sin(0.4))
    radii = np.array([1.0 + 1e-6, 1.02, 1.02, 1.0 + 1e-6, 1.5])  # |zeta| / a
    zeta = radii * a * np.exp(1j * np.array([2.0, 1.0, 2.5, 0.5, 1.2]))
    z = zc + rot * (zeta + a * a / zeta)
    gam = np.array([0.3, -0.2, 0.1, 0.05, 0.4])
    st = np.zeros(vk.N_STATE)
    zeta_c = np.array([vk.to_circle((zk - zc) * rot.conjugate(), a) for zk in z])
    # vortex 0 is the leading-edge sheet's newest, vortex 1 the trailing edge's
    vk._guard(z, gam, 5, st, zc, rot, a, rho, guard, 1, 0, zeta_c)
    after = np.abs(zeta_c) / a
    np.testing.assert_allclose(after, [vk.NASCENT_MIN_RADIUS, 1.02, 1.0 + guard, 1.0 + guard, 1.5], rtol=1e-12)
    # the points moved radially in the circle plane, and the cache matches the new positions
    np.testing.assert_allclose(np.angle(zeta_c), [2.0, 1.0, 2.5, 0.5, 1.2], atol=1e-12)
    np.testing.assert_allclose(zeta_c, [vk.to_circle((zk - zc) * rot.conjugate(), a) for zk in z], atol=1e-12)
    assert st[vk.S_GUARDED] == 3
    assert st[vk.S_ART_RE] != 0.0 or st[vk.S_ART_IM] != 0.0  # the impulse change is booked


def test_a_hover_run_that_once_ran_away_now_runs_on():
    """Member k = 21 of the managed 20-cycle hover ensemble (rotation phase + 21e-9 rad) ended at step
    260 with a leading-edge sheet vortex on the plate surface (|zeta| - a = 1e-5 a) moving at 820 U_max,
    before the guard covered the sheets' newest vortices; it now runs through two cycles."""
    a0, u_max, dt, mot = checks._wang_hover("advanced", 150, 21e-9)
    merge = Amalgamation(sweep=(-0.5 * a0, 0.0, 0.5 * a0, 0.0), **checks.HOVER_WAKE_MERGE)
    sec = VortexSection(checks.C, dt, rho=checks.RHO, lev="kutta", u_ref=u_max, merge=merge)
    h = sec.run(mot, 300)
    assert np.all(np.isfinite(h.force))


def _corotating_pair_separation(dt: float, lag: float, t_end: float, d0: float = 1.0, gamma: float = 1.0,
                                plate_speed: float = 0.0) -> tuple[float, int]:
    """(separation (m) after t_end, most sub-steps in a step) of two equal vortices (gamma m^2/s each,
    d0 apart) orbiting each other 50 chords from a plate that sheds nothing, so only their mutual
    velocity moves them. The plate (c = 1 m, u_ref = 1 m/s, so lag in c/u_ref is in s) is at rest or
    moves away from them at plate_speed (m/s), which forces sub-steps."""
    from fmav_mujoco.aero import vortex_kernels as vk

    def plate(t):
        return PlateState(complex(-plate_speed * t, 0.0), 0.0, complex(-plate_speed, 0.0), 0.0)

    sec = VortexSection(C, dt, u_ref=U, te_shedding=False, lag=lag)
    sec.start(plate(0.0))
    sec.z[:2] = [50.0 - 0.5 * d0, 50.0 + 0.5 * d0]
    sec.gam[:2] = gamma
    sec.st[vk.S_N] = 2
    subs = 0
    for i in range(int(round(t_end / dt))):
        subs = max(subs, int(sec.step(plate((i + 1) * dt))[vk.O_SUB]))
    return abs(sec.z[1] - sec.z[0]), subs


def test_the_lag_spreads_an_orbit_like_a_forward_euler_step_of_tau():
    """Two equal vortices orbit at omega = gamma / (pi d^2). Forward Euler with step h grows the
    separation by sqrt(1 + (omega h)^2) per step; the lagged scheme (steps finer than tau) integrates
    u - (tau / 2) Du/Dt, whose separation obeys (dd/dt) = tau omega^2 d / 2 (omega tau << 1), i.e.
    d^4 = d0^4 + 2 tau gamma^2 t / pi^2, whatever the step and its sub-steps. Both analytic,
    unbounded core ignored (0.025 c against d >= 1 c: 0.06 %)."""
    tau, t_end, gamma = 0.5, 20.0, 1.0

    def spread(tau_model):  # d(t_end) / d0 of the law with lag tau_model
        return (1.0 + 2.0 * tau_model * gamma**2 * t_end / math.pi**2) ** 0.25

    expected = spread(tau)
    fine, _ = _corotating_pair_separation(tau / 8, tau, t_end)
    finer, _ = _corotating_pair_separation(tau / 16, tau, t_end)
    assert abs(fine / expected - 1.0) < 0.01
    assert abs(finer / expected - 1.0) < 0.01
    assert abs(finer / fine - 1.0) < 0.005
    # the same step with 3 sub-steps (the plate moves 0.125 c per step, 0.05 c per sub-step): the
    # weights follow the sub-step, so the spreading is still the lag's
    sub, n_sub = _corotating_pair_separation(tau / 8, tau, t_end, plate_speed=2.0)
    assert n_sub == 3
    assert abs(sub / expected - 1.0) < 0.01
    # forward Euler at the step tau itself: the discrete law, and the same spreading to O(omega tau)
    d = 1.0
    for _ in range(int(round(t_end / tau))):
        d *= math.sqrt(1.0 + (gamma / (math.pi * d * d) * tau) ** 2)
    euler_tau, _ = _corotating_pair_separation(tau, tau, t_end)
    assert abs(euler_tau / d - 1.0) < 0.005
    assert abs(euler_tau / fine - 1.0) < 0.03
    # without the lag, forward Euler at h = tau / 8 spreads the orbit as the law with h in place of tau
    # (a fifth as much): the step, not the model, set the spreading
    plain, _ = _corotating_pair_separation(tau / 8, 0.0, t_end)
    assert abs(plain / spread(tau / 8) - 1.0) < 0.01


def _far_merge(gam_far: float, gam_nbr: float, gamma_max: float, n_extra: int = 0, hard_rule: str = "farthest",
               state: np.ndarray | None = None):
    """One call of the amalgamation on a hand-placed wake above its hard count (plate at rest at the
    origin, c = 1 m, u_ref = 1 m/s, so circulations are in u_ref c; Spalart's criterion made too strict
    to merge anything): the 4 newest vortices and one 0.8 chords from the plate end (inside ``near``)
    sit by the plate, a pair (+0.2, -0.2) 30 chords off, and the farthest vortex (gam_far) 40 chords off
    with a neighbour (gam_nbr) 0.5 chords nearer; n_extra more vortices of alternating sign 20 chords
    off make the count exceed the hard count by n_extra + 1. ``state``: an array of N_STATE to use (and
    read afterwards) as the section's state."""
    from fmav_mujoco.aero import vortex_kernels as vk

    far = [40.0 + 0.0j, 39.5 + 0.0j, 30.0 + 0.0j, 30.0 + 1.5j] + [complex(20.0, 2.0 * j) for j in range(n_extra)]
    z = np.array([1.3 + 0.0j, *far, 0.2 + 0.3j, 0.3 + 0.3j, -0.2 + 0.3j, -0.3 + 0.3j], dtype=np.complex128)
    gam = np.array([0.1, gam_far, gam_nbr, 0.2, -0.2] + [(-1.0) ** j * 0.01 for j in range(n_extra)]
                   + [0.05, -0.05, 0.05, -0.05])
    n = z.size
    hard = n - 1 - n_extra
    sec = VortexSection(C, 0.01, u_ref=1.0, merge=Amalgamation(limit=hard, hard=hard, v0=1e-30, near=1.0,
                                                              gamma_max=gamma_max, hard_rule=hard_rule))
    st = np.zeros(vk.N_STATE) if state is None else state
    st[vk.S_LAST_TE], st[vk.S_LAST_LE] = n - 2, n - 1
    zc, rot, a = 0.0j, 1.0 + 0.0j, 0.25 * C
    zeta_c = np.array([vk.to_circle(zk, a) for zk in z])
    z0, g0 = z.copy(), gam.copy()
    n_new = vk._merge_old(z, gam, np.zeros(n, dtype=np.int8), np.zeros(n), n, st, zc, rot, a, C, sec.params, zeta_c)
    return z0, g0, z[:n_new].copy(), gam[:n_new].copy(), hard


def test_above_the_hard_count_the_farthest_vortex_merges_with_its_nearest_neighbour():
    """hard_rule "farthest": one vortex over the hard count, and the farthest (40 chords off) merges with
    its neighbour 0.5 chords away, not with the pair 10 chords nearer the plate, and nothing inside
    ``near`` moves. Same sign within the cap: at the circulation centroid (sum G and sum G z conserved
    exactly). Same sign over the cap: the neighbour is skipped for the next nearest, of either sign."""
    z0, g0, z, gam, hard = _far_merge(0.3, 0.2, gamma_max=1.0)
    assert z.size == hard
    assert math.isclose(gam.sum(), g0.sum(), rel_tol=0, abs_tol=1e-15)
    assert abs((gam * z).sum() - (g0 * z0).sum()) < 1e-13
    merged = np.flatnonzero(np.isclose(gam, 0.5))
    assert merged.size == 1 and abs(z[merged[0]] - (0.3 * 40.0 + 0.2 * 39.5) / 0.5) < 1e-13
    np.testing.assert_array_equal(z[[0, -4, -3, -2, -1]], z0[[0, -4, -3, -2, -1]])  # the kept region
    np.testing.assert_array_equal(np.sort_complex(z[1:-4]), np.sort_complex([z[merged[0]], 30.0, 30.0 + 1.5j]))
    # over the cap (0.3 + 0.2 > 0.4): the next nearest is the -0.2 at 30 + 1.5j (10.1 chords), as the
    # +0.2 at 30 (10 chords) is over the cap as well; at the |G|-weighted point, circulation conserved
    z0, g0, z, gam, hard = _far_merge(0.3, 0.2, gamma_max=0.4)
    assert z.size == hard and math.isclose(gam.sum(), g0.sum(), rel_tol=0, abs_tol=1e-15)
    merged = np.flatnonzero(np.isclose(gam, 0.1) & (np.abs(z) > 2.0))
    assert merged.size == 1
    assert abs(z[merged[0]] - (0.3 * 40.0 + 0.2 * (30.0 + 1.5j)) / 0.5) < 1e-12


def test_the_farthest_rule_brings_the_count_down_to_the_hard_count_in_one_call():
    """Several over: as many merges (up to 8 per call) as it takes, each of the then farthest vortex."""
    _, g0, z, gam, hard = _far_merge(0.3, -0.2, gamma_max=1.0, n_extra=4)
    assert z.size == hard and math.isclose(gam.sum(), g0.sum(), rel_tol=0, abs_tol=1e-15)
    assert np.abs(z).max() < 40.0  # the farthest went first


def _kelvin_run(hard_rule: str):
    """300 steps of the 45-degree impulsive start (dt 0.02 c/U) merging above 120 vortices, hard count
    160, under ``hard_rule``: (section, |Gamma| shed, worst Kelvin residual relative to the wake's
    sum |Gamma| over every 30th step, vortex count per step)."""
    from fmav_mujoco.aero import vortex_kernels as vk

    sec = VortexSection(C, 0.02, rho=checks.RHO, lev="kutta", u_ref=U, substep_tol=0.01,
                        merge=Amalgamation(limit=120, hard=160, hard_rule=hard_rule))
    mot = impulsive_start(U, 45.0, C)
    sec.start(mot(0.0))
    shed = 0.0
    worst = 0.0
    counts = []
    for i in range(300):
        row = sec.step(mot((i + 1) * 0.02))
        shed += abs(row[vk.O_GAM_TE]) + abs(row[vk.O_GAM_LE])
        counts.append(sec.n)
        if i % 30 == 29:
            z, gam, _ = sec.vortices()
            total = checks._far_field_circulation(sec, radius=4.0 * np.abs(z).max())
            worst = max(worst, abs(total) / np.abs(gam).sum())
    return sec, shed, worst, counts


def test_the_same_sign_rule_merges_the_farthest_vortex_with_its_nearest_same_sign_partner():
    """hard_rule "same_sign": the farthest vortex (+0.3, 40 chords off) passes over its opposite-sign
    neighbour 0.5 chords away (which "farthest" takes) for the nearest same-sign vortex beyond ``near``
    (+0.2 at 30 chords), at the circulation centroid: sum G and sum G z (the wake's linear impulse)
    conserved exactly, no fallback."""
    from fmav_mujoco.aero import vortex_kernels as vk

    st = np.zeros(vk.N_STATE)
    z0, g0, z, gam, hard = _far_merge(0.3, -0.2, gamma_max=1.0, hard_rule="same_sign", state=st)
    assert z.size == hard and st[vk.S_MERGE_FALLBACK] == 0
    assert math.isclose(gam.sum(), g0.sum(), rel_tol=0, abs_tol=1e-15)
    assert abs((gam * z).sum() - (g0 * z0).sum()) < 1e-13
    merged = np.flatnonzero(np.isclose(gam, 0.5))
    assert merged.size == 1 and abs(z[merged[0]] - 36.0) < 1e-13  # (0.3 * 40 + 0.2 * 30) / 0.5
    assert np.any((z == 39.5) & (gam == -0.2))  # the opposite-sign neighbour is left as it was
    np.testing.assert_array_equal(z[[0, -4, -3, -2, -1]], z0[[0, -4, -3, -2, -1]])  # the kept region


def test_under_the_cap_the_same_sign_rule_takes_the_farthest_vortex_that_has_a_partner():
    """Cap 0.45: +0.3 and +0.2 would make 0.5, so the farthest vortex has no partner; the farthest one
    that has (the -0.2 at 39.5) merges with the other -0.2, at their midpoint. Cap 0.35: no same-sign
    merge is possible at all, so one merge falls back to the "farthest" rule (+0.3 with its opposite
    neighbour, at the |G|-weighted point; circulation conserved) and is counted."""
    from fmav_mujoco.aero import vortex_kernels as vk

    st = np.zeros(vk.N_STATE)
    z0, g0, z, gam, hard = _far_merge(0.3, -0.2, gamma_max=0.45, hard_rule="same_sign", state=st)
    assert z.size == hard and st[vk.S_MERGE_FALLBACK] == 0
    assert abs((gam * z).sum() - (g0 * z0).sum()) < 1e-13
    merged = np.flatnonzero(np.isclose(gam, -0.4))
    assert merged.size == 1 and abs(z[merged[0]] - (39.5 + 30.0 + 1.5j) / 2) < 1e-13
    assert np.any((z == 40.0) & (gam == 0.3)) and np.any((z == 30.0) & (gam == 0.2))
    st = np.zeros(vk.N_STATE)
    z0, g0, z, gam, hard = _far_merge(0.3, -0.2, gamma_max=0.35, hard_rule="same_sign", state=st)
    assert z.size == hard and st[vk.S_MERGE_FALLBACK] == 1
    assert math.isclose(gam.sum(), g0.sum(), rel_tol=0, abs_tol=1e-15)
    merged = np.flatnonzero(np.isclose(gam, 0.1) & (np.abs(z) > 2.0))
    assert merged.size == 1 and abs(z[merged[0]] - (0.3 * 40.0 + 0.2 * 39.5) / 0.5) < 1e-13


def test_kelvin_and_sum_abs_gamma_hold_through_the_same_sign_rule():
    """The run of the Kelvin test below under hard_rule "same_sign" without a cap: the count stays at
    the hard one, every merge joins vortices of one sign (no fallback), so the wake keeps all the
    |Gamma| that was shed (less what the plate took back), and Kelvin holds to 1e-12."""
    from fmav_mujoco.aero import vortex_kernels as vk

    sec, shed, worst, counts = _kelvin_run("same_sign")
    assert worst < 1e-12
    assert max(counts) <= 160 and min(counts[-50:]) >= 150
    assert sec.st[vk.S_MERGE_FALLBACK] == 0 and sec.st[vk.S_MERGED] > 200
    assert np.abs(sec.vortices()[1]).sum() > 0.9 * shed


def test_a_bad_hard_rule_raises():
    with pytest.raises(ValueError, match="hard_rule"):
        VortexSection(1.0, 0.01, merge=Amalgamation(hard_rule="youngest"))


def test_kelvin_holds_through_the_farthest_rules_opposite_sign_merges():
    """Kelvin (total circulation from the far velocity field zero to 1e-12 of the shed |Gamma|) through
    the farthest rule's merges, many of them joining vortices of opposite sign (the nearest neighbour
    of the farthest vortex is often one): the wake's sum |Gamma| falls to a third of what was shed
    (same-sign merges keep it), and the count stays at the hard one."""
    sec, shed, worst, counts = _kelvin_run("farthest")
    assert worst < 1e-12
    assert max(counts) <= 160 and min(counts[-50:]) >= 150
    assert np.abs(sec.vortices()[1]).sum() < 0.5 * shed  # opposite-sign merges took place
