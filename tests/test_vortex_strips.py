"""The quasi-3-D point-vortex tier in the loop (radial-chord strips of Ansari sections)."""

from __future__ import annotations

import numpy as np
import pytest

from fmav_mujoco.aero.vortex_strips import VortexAero
from fmav_mujoco.sim import SimulationDiverged, Simulator
from fmav_mujoco.validation import checks
from fmav_mujoco.validation import references as ref
from fmav_mujoco.validation import robofly as rb


@pytest.fixture(scope="module")
def robofly_runs():
    """Vortex-tier Robofly runs of the three rotation timings (two wingbeats each; the mean is the
    second's): the validation checks' own (cached) runs."""
    return checks.robofly_rotation_runs("vortex")


def test_robofly_translating_lift_matches_the_dickinson_fit():
    r = checks.robofly_translating_lift()  # within 20 % of C_L(45 deg) over 2-3 chords
    assert r.passed, r
    assert abs(r.data["target"] - 1.80) < 0.01
    assert r.data["run"].chords.max() > ref.ROBOFLY_TRANSLATION_CHORDS[1]


def test_robofly_rotation_timing_ordering_vortex_tier(robofly_runs):
    for r in (checks.robofly_rotation_margin("vortex", "advanced"),  # >= 20 % above delayed
              checks.robofly_rotation_margin("vortex", "symmetric"),
              checks.robofly_advanced_highest("vortex")):  # the Robofly's ordering: advanced highest
        assert r.passed, r


@pytest.mark.parametrize("case", ["advanced", "symmetric", "ordering"])
def test_robofly_rotation_timing_ordering_quasi_steady_tier(case):
    """Advanced and symmetric rotation >= 20 % above delayed, advanced highest. With the chordwise
    added-mass term m_a V_n Omega (attached-flow leading-edge suction) in the QS tier this failed:
    1.12 / 1.16 with symmetric above advanced."""
    if case == "ordering":
        r = checks.robofly_advanced_highest("quasi_steady")
    else:
        r = checks.robofly_rotation_margin("quasi_steady", case)
    assert r.passed, r


def test_vortex_and_quasi_steady_tiers_agree_on_the_robofly_drag_sign(robofly_runs):
    qs = rb.fly_robofly(rb.rotation_cases()["symmetric"], aero="quasi_steady", n_wingbeats=2)
    vx = robofly_runs["symmetric"]
    assert qs.mean_cd > 0 and vx.mean_cd > 0
    assert 0.5 < vx.mean_cl / qs.mean_cl < 2.0
    assert 0.5 < vx.mean_cd / qs.mean_cd < 2.0


def test_naive_explicit_coupling_fails_in_oil_where_the_prescribed_scheme_does_not():
    """DESIGN 5: the Robofly's oil has ~17 times the wing's mass as added mass. Handing the wing's own
    motion and added-mass impulse over explicitly diverges; the prescribed scheme stays on track (both
    without the runaway safeguard, which would otherwise keep restarting the naive scheme's sections).
    The naive scheme loses tracking by step 115 of the 992 of a wingbeat (> 20 deg) and the runaway
    then raises at a step that depends on the chaotic wake (486 with MuJoCo 3.17, 513 with 4.2), so
    it is given the whole first wingbeat."""
    kin = rb.rotation_cases()["symmetric"]
    naive = Simulator("robofly", aero=VortexAero(coupling="explicit", shed_limit=0.0), kinematics=kin)
    naive_worst = 0.0
    with pytest.raises(SimulationDiverged):
        for _ in range(naive.steps_per_wingbeat):
            naive.step()
            naive_worst = max(naive_worst, float(np.abs(naive.tracking_error).max()))
    assert np.degrees(naive_worst) > 20.0
    ours = Simulator("robofly", aero=VortexAero(shed_limit=0.0), kinematics=kin)
    worst = 0.0
    for _ in range(ours.steps_per_wingbeat // 2):
        ours.step()
        worst = max(worst, float(np.abs(ours.tracking_error).max()))
    assert np.all(np.isfinite(ours.loads.wing_array))
    assert np.degrees(worst) < 5.0


@pytest.fixture(scope="module")
def fmav_vortex():
    sim = Simulator("fmav", aero="vortex", clamp_body=True)
    sim.step(sim.steps_per_wingbeat)
    return sim


def test_wake_maps_every_vortex_to_3d_next_to_its_strip(fmav_vortex):
    sim = fmav_vortex
    wake = sim.aero.wake_world()
    n = sim.aero.n_vortices
    assert wake["points"].shape == (n.sum(), 3)
    assert np.all(np.isfinite(wake["points"]))
    counts = np.zeros_like(n)
    np.add.at(counts, (wake["wing"], wake["strip"]), 1)
    assert np.array_equal(counts, n)
    # a strip's vortices lie in its cross-plane: distance from the hinge close to the strip radius
    # (the tangent-plane unwrapping moves them off the sphere by at most their offset from the chord)
    for w, body in enumerate(sim.wing_body_ids):
        sel = wake["wing"] == w
        x_wing = (wake["points"][sel] - sim.data.xpos[body]) @ sim.data.xmat[body].reshape(3, 3)
        radius = sim.strips.mid_chord_point[wake["strip"][sel], 0]
        assert np.allclose(x_wing[:, 0], radius, atol=1e-9)
    # circulations match the sections' own arrays
    zh, gam, edge = sim.aero.section_vortices(0, 5)
    sel = (wake["wing"] == 0) & (wake["strip"] == 5)
    assert np.array_equal(wake["gamma"][sel], gam)
    assert np.array_equal(wake["edge"][sel], edge)


def test_two_vortices_per_strip_per_step_before_merging():
    sim = Simulator("fmav", aero=VortexAero(update_every=1, capture=False, decay_wingbeats=0.0), clamp_body=True)
    before = sim.aero.n_vortices.copy()
    sim.step(1)  # the start sheds the first pair
    sim.step(5)
    assert np.all(before == 0)
    assert np.all(sim.aero.n_vortices == 12)


def test_both_tiers_lift_the_fmav_with_the_same_sign_and_order():
    r = checks.vortex_qs_hover_lift_ratio()  # mean lift ratio vortex / quasi-steady in (0.5, 2)
    assert r.passed, r


def test_vortex_tier_options_are_checked():
    with pytest.raises(ValueError, match="coupling"):
        VortexAero(coupling="implicit-ish")
    with pytest.raises(ValueError, match="decay_wingbeats"):
        VortexAero(decay_wingbeats=-1.0)
    with pytest.raises(ValueError, match="lev"):
        VortexAero(lev="sometimes")
    with pytest.raises(ValueError, match="aero"):
        Simulator("fmav", aero="vortex2")
    with pytest.raises(ValueError, match="wake_wingbeats"):
        VortexAero(wake_wingbeats=0.0)
    with pytest.raises(ValueError, match="max_vortices"):
        VortexAero(max_vortices=8)
    with pytest.raises(ValueError, match="merge_start"):
        VortexAero(max_vortices=100, merge_start=200)
    with pytest.raises(ValueError, match="exceeds the cap"):
        Simulator("robofly", aero=VortexAero(merge_start=1000))  # two wingbeats of wake: 397 vortices


def test_vortex_budget_follows_the_step():
    """The amalgamation cap is a length of wake history (wake_wingbeats), not a count: twice the
    section steps per wingbeat, twice the vortices; trailing-edge-only sections shed half as many."""
    caps = {}
    for every, lev in ((10, "kutta"), (5, "kutta"), (10, "none")):
        sim = Simulator("robofly", aero=VortexAero(update_every=every, lev=lev))
        caps[every, lev] = sim.aero.max_vortices
        assert sim.aero.merge.hard == sim.aero.max_vortices
        assert sim.aero.capacity > 2 * sim.aero.max_vortices
    assert caps[10, "kutta"] == 397  # 2 wingbeats x 2 vortices x 99.2 section steps per wingbeat
    assert caps[5, "kutta"] == 794
    assert caps[10, "none"] == 199
    fixed = Simulator("robofly", aero=VortexAero(update_every=5, max_vortices=300))
    assert fixed.aero.max_vortices == 300


def test_time_step_convergence_with_trailing_edge_shedding_only():
    """Attached flow (no leading-edge vortex, a periodic wake) and no strength threshold: 100 -> 200 ->
    500 section steps per wingbeat move the Robofly delayed-rotation mean lift by < 1 % each (measured
    -0.3 %, -0.7 %): the decay and the amalgamation cap, a length of wake history, are step-consistent."""
    r = checks.vortex_time_step_convergence_attached(0.0)
    assert r.passed, r


@pytest.mark.xfail(strict=True, reason="known defect: the tier's default strength threshold for dropping wake "
                                       "vortices (drop = 0.03 u_ref c) removes more of the wake at finer steps: "
                                       "-2.7 % and -7.7 % from 100 to 200 to 500 steps per wingbeat (see VortexAero)")
def test_time_step_convergence_with_trailing_edge_shedding_only_default_drop():
    assert checks.vortex_time_step_convergence_attached().passed


def test_section_steps_per_wingbeat_at_least_100():
    for name in ("fmav", "robofly", "hoverfly"):
        sim = Simulator(name, aero="vortex")
        assert sim.aero.steps_per_wingbeat >= 100
        assert sim.aero.dt_section == pytest.approx(sim.aero.update_every * sim.dt)


def _robofly_mean_cl(n_strips, every):
    """Robofly, symmetric rotation, mean C_L over wingbeats 3-12 (two wingbeats for the wake to become
    periodic), and the section steps per wingbeat (the validation checks' cached run)."""
    return checks.robofly_mean_cl(n_strips, every)


@pytest.fixture(scope="module")
def robofly_base_cl():
    cl, spw = _robofly_mean_cl(16, 10)
    assert spw == pytest.approx(99.2, abs=0.1)
    return cl


def test_strip_convergence_of_the_mean_lift(robofly_base_cl):
    """16 -> 32 strips changes the mean lift by < 2 %."""
    r = checks.vortex_strip_convergence()
    assert r.passed, r


def test_time_step_convergence_of_the_mean_lift(robofly_base_cl):
    """100 -> 200 section steps per wingbeat changes the symmetric-rotation mean lift by < 2 % (issue
    4's bar). With the former 0.05 c core it failed (+2.2 %; +2.1 % / +2.3 % over 20 wingbeats with
    double / single pair sums); measured now +0.6 %. Not evidence of convergence on its own: from 198
    to 496 steps the same case moves +4.9 %."""
    r = checks.vortex_time_step_convergence()
    assert r.data["steps"][1] == pytest.approx(198.4, abs=0.1)
    assert r.passed, r


def test_time_step_convergence_of_the_default_fmav_hover():
    """The default vehicle clamped at its nominal wingbeat: 100 -> 200 section steps per wingbeat changes
    the mean lift over ten wingbeats by < 2 % (measured -0.4 %; from 200 to 400: +12.1 %, the xfail below)."""
    r = checks.vortex_time_step_convergence_fmav()
    assert r.passed, r


@pytest.mark.xfail(strict=True, reason="known defect (beyond issue 4's 100 -> 200 bar): 200 -> 400 section steps "
                                       "per wingbeat move the default FMAV's mean lift by +12.1 % (0.05336 -> "
                                       "0.05984 N; the MuJoCo step alone: -0.23 %). Mostly the wake threshold "
                                       "`drop`, which removes more of the wake at finer steps: scaled with the "
                                       "section step +1.9 %, with the sub-step +2.2 %, but the Robofly delayed "
                                       "case then moves +6.9 % / +4.2 % from 100 to 200 (see VortexAero)")
def test_time_step_convergence_of_the_default_fmav_hover_at_finer_steps():
    r = checks.vortex_time_step_convergence_fmav_fine()
    assert r.passed, r


def test_lesp_gated_tier_converges_from_200_to_400_steps_on_the_default_fmav():
    """Where the always-shedding tier moves +12.1 %, gating the leading edge by the LESP (critical value
    from the Dickinson & Goetz stall angle) converges: 200 -> 400 section steps per wingbeat move the
    clamped FMAV's mean lift by less than 2 % (measured -1.6 %; critical values 0.15 / 0.3: +0.2 % /
    -0.8 %). From 100 to 200 the gated tier still moves +4.5 % (in the detail)."""
    r = checks.vortex_time_step_convergence_fmav_lesp()
    assert r.passed, r
    assert "100 -> 200 steps/wb" in r.detail


@pytest.mark.parametrize("case", ["advanced", "delayed"])
def test_time_step_convergence_of_the_mean_lift_other_rotation_timings(case):
    """100 -> 200 section steps per wingbeat moves the advanced / delayed mean lift by < 2 % (measured
    -0.9 % / -0.5 %). It failed (+3.7 % / -6.0 %) while the held circulatory loads were kept in plate
    axes: between two section steps they turned with the pitching wing, a lag of about two section
    steps in the force's direction that is largest at stroke reversal."""
    r = checks.vortex_time_step_convergence(case)
    assert r.passed, r


def test_free_flight_hover_with_the_vortex_tier_two_seconds():
    """Issue 4's acceptance flight: trimmed with the vortex tier (Newton steps from the QS trim, its own
    control and stability derivatives), the default FMAV hovers closed loop for 2 s (50 wingbeats) from
    a 1 cm / 5 deg disturbance without NaN and without a growing oscillation: the position error and
    the tilt of the second second stay below those of the first, and the position within a wing
    length. Measured: position error 3.2 / 1.7 cm, tilt 6.6 / 5.7 deg in the first / second second (a
    lightly damped roll swing of ~0.8 s period). The position bound was half a wing length (3 cm)
    while the held circulatory loads still turned with the pitching wing (the flight then stayed
    within 1.7 cm, tilt 3.7 deg); with the corrected loads the re-trimmed flight reaches 3.2 cm, and
    the decay of error and tilt is what shows it is not an instability. (With the speed and rate
    derivatives taken from 0.05 m/s and 0.5 rad/s steps, within the vortex wake's scatter, a roll
    oscillation grew from 8 to 20 deg within these 2 s.)"""
    from fmav_mujoco.hover import fly_hover

    res = fly_hover("fmav", duration=2.0, aero="vortex", log_every=10)
    assert res.trim.aero == "vortex"
    assert np.linalg.norm([res.trim.lift_to_weight - 1.0, res.trim.pitch_moment_ratio]) < 0.02
    assert np.all(np.isfinite(res.sim.data.qpos))
    assert res.max_deviation < res.sim.vehicle.planform.length
    assert abs(res.mean_lift_over_weight - 1.0) < 0.05
    log = res.log.arrays()
    early = log["time"] < 1.0
    error = np.linalg.norm(log["body_pos"] - res.setpoint_world, axis=1)
    assert error[~early].max() <= error[early].max(), (error[early].max(), error[~early].max())
    tilt = np.degrees(np.abs(log["euler"][:, :2]).max(axis=1))
    first, second = tilt[early].max(), tilt[~early].max()
    assert second <= first and second < 10.0, (first, second)
    # the runaway safeguard (a section restarted from rest) may fire once in a while; measured: two
    # sections of 32, once each in 50 wingbeats. Nothing else may be reported.
    warnings = dict(res.sim.warnings())
    assert warnings.pop("vortex_section_restarts", 0) <= 3 and not warnings, res.sim.warnings()
    assert res.sim.aero.restarts.max() <= 1


def test_a_runaway_section_restarts_and_is_reported():
    """Delayed rotation far past reversal (advance -0.12) sheds strongly at the edges. Before the
    nascent-vortex cone and the wall-limited cores it drove a free vortex onto an edge (16 restarts in
    three wingbeats at the default limit); now a tight limit is needed to make the safeguard act: it
    restarts those sections, the flight goes on and says so. At 1 u_ref c per step whether a section
    runs away in 1.3 wingbeats depends on float-level differences in the chaotic wake (the test was
    written at that limit; here none does with MuJoCo 3.17 or 4.2); at 0.5, 260 restarts with both."""
    from fmav_mujoco.kinematics import Harmonic

    kin = Harmonic(frequency=0.168, stroke_amplitude_deg=160, pitch_amplitude_deg=50, pitch_sharpness=3,
                   pitch_advance=-0.12)
    aero = VortexAero(shed_limit=0.5)
    sim = Simulator("robofly", aero=aero, kinematics=kin)
    sim.step(int(1.3 * sim.steps_per_wingbeat))
    assert aero.restarts.sum() > 0
    assert sim.warnings()["vortex_section_restarts"] == aero.restarts.sum()
    assert np.degrees(np.abs(sim.tracking_error).max()) < 10.0
    with pytest.raises(ValueError, match="shed_limit"):
        VortexAero(shed_limit=-1.0)


def test_the_strip_parallel_advance_launches_no_nested_parallel_region():
    """numba's workqueue layer aborts on a nested parallel launch; with OpenMP the same mistake made
    the two-thread advance ten times slower than one thread."""
    import os
    import subprocess
    import sys

    code = ("from fmav_mujoco.sim import Simulator\n"
            "s = Simulator('fmav', aero='vortex', clamp_body=True)\n"
            "s.step(20)\n"
            "print('ok', int(s.aero.n_vortices.sum()))\n")
    env = dict(os.environ, NUMBA_THREADING_LAYER="workqueue", NUMBA_NUM_THREADS="2")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.startswith("ok")


def test_held_loads_keep_their_direction_in_the_section_plane_between_section_steps():
    """Between two section steps the circulatory loads are held in the section's (unwrapped, inertial)
    plane, not in plate axes: on the Robofly (no body motion, no deviation; the section plane holds
    the stroke tangent and the vertical) each strip's held circulatory lift stays what it was at the
    section step while the wing pitches by up to 0.15 rad within a hold of ten physics steps. Holding
    them in plate axes turned the held force with the wing, a lag of about two section steps in its
    direction at stroke reversal (the advanced / delayed time-step convergence failures, +3.7 % /
    -6.0 %)."""
    from fmav_mujoco.aero import vortex_strips as vs
    from fmav_mujoco.aero.quasi_steady import S_FORCE_WORLD

    every = 10
    sim = Simulator("robofly", aero=VortexAero(update_every=every), kinematics=rb.rotation_cases()["advanced"],
                    n_strips=4)
    aero, v = sim.aero, sim.views
    strip, wing = np.zeros_like(sim.loads.strip_array), np.zeros_like(sim.loads.wing_array)
    worst, swing, scale = 0.0, 0.0, 0.0
    for k in range(sim.steps_per_wingbeat):
        sim.step()
        psi = float(sim._q[0, 2])
        # the circulatory part alone (nc_mode 1 adds no added-mass terms to the held loads) at the
        # state these loads were computed at (mj_step2 does not recompute the kinematics)
        vs._assemble(v.xpos, v.xmat, sim.wing_body_ids, aero._geom, sim.strip_flex, aero._pk, aero._circ,
                     aero._th_now, aero._rho, 1, strip, wing)
        lift = strip[0, :, S_FORCE_WORLD + 2].copy()
        if k % every == 0:
            psi0, lift0 = psi, lift
            scale = max(scale, float(np.abs(lift).max()))
            continue
        swing = max(swing, abs(psi - psi0))
        worst = max(worst, float(np.abs(lift - lift0).max()))
    assert swing > 0.05
    # measured: 1.0 % of the largest strip lift (the servo's pitch tracking error, up to 0.045 rad here,
    # changes over a hold: the held force turns with the actual wing, the section angle with the
    # reference); holding the loads in plate axes instead (the section angle frozen over the hold): 8.6 %
    assert worst < 0.02 * scale, (worst, scale)
