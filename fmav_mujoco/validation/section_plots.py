"""``fmav validate section``: the 2-D section model against its references, as PNG figures.

Each figure shows the model next to the independent reference of ``references.py`` (the same values
the tests assert) and prints the headline number of the case.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..aero.vortex2d import Amalgamation, VortexSection, impulsive_start, pivoting_motion  # noqa: E402
from . import references as ref  # noqa: E402

__all__ = ["write_section_validation"]


def _save(fig, out: Path, name: str) -> Path:
    path = out / name
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _wagner(out: Path, say) -> Path:
    dt = 0.0125
    alpha = math.radians(5.0)
    h = VortexSection(1.0, dt, lev="none", merge=Amalgamation()).run(impulsive_start(1.0, 5.0), int(40 / dt))
    s = 2 * h.t_force
    phi = h.force.imag / 0.5 / ref.kutta_joukowski_cl(alpha)
    w = (s >= 1) & (s <= 40)  # the acceptance window (issue 3; checks.section_wagner)
    err = np.abs(phi[w] - ref.wagner_jones(s[w])).max()
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(s, phi, label="point-vortex section (attached, 5 deg)")
    ax.plot(s, ref.wagner_jones(s), "k--", label="Wagner (R.T. Jones)")
    ax.axhline(1.0, color="grey", lw=0.8)
    ax.set(xlim=(0, 80), ylim=(0.4, 1.05), xlabel="semichords travelled s", ylabel="C_L / 2 pi sin(alpha)",
           title=f"Impulsive start: max |error| {err:.3f} for s in [1, 40]; C_L at 40 chords {phi[-1]:.3f} of steady")
    ax.legend()
    say(f"  wagner: max |Phi - Jones| = {err:.4f}; steady fraction at 40 chords {phi[-1]:.4f}")
    return _save(fig, out, "section_wagner.png")


def _delayed_stall(out: Path, say) -> Path:
    from . import checks

    fig, ax = plt.subplots(figsize=(7, 4))
    crit = math.sin(math.radians(ref.DICKINSON_GOETZ_STALL_DEG))
    for alpha, lev in ((45.0, "kutta"), (30.0, "lesp"), (10.0, "lesp")):
        sec = VortexSection(1.0, 0.02, lev=lev, lesp_crit=crit)
        h = sec.run(impulsive_start(1.0, alpha), 400)
        x = h.t_force
        cl = h.force.imag / 0.5
        early, late = checks._dg_ratio(x, cl)
        ratio = early / late
        ax.plot(x, cl, label=f"{alpha:g} deg ({lev}): C_L(0.5-1.5)/C_L(4.5-5.5) = {ratio:.2f}")
        say(f"  impulsive start {alpha:g} deg ({lev}): early/late lift ratio {ratio:.3f}")
    lo, hi = ref.DICKINSON_GOETZ_RATIO_BAND
    ax.set(xlabel="chords travelled", ylabel="C_L", ylim=(0, 4),
           title=f"Dickinson & Goetz 1993: ratio in [{lo}, {hi}] above {ref.DICKINSON_GOETZ_STALL_DEG} deg, "
                 "no delay below")
    ax.legend(fontsize=8)
    return _save(fig, out, "section_delayed_stall.png")


def _delayed_stall_resolved(out: Path, say) -> Path:
    """The 45 deg start at converged steps: the runs of :func:`.checks.section_dickinson_goetz_resolved`
    (0.05 c core) next to the default core's (0.025 c) at dt 0.005 c/U, with the ratio's windows."""
    from . import checks

    r = checks.section_dickinson_goetz_resolved()
    x0, cl0 = checks._dg_history(0.005, None)
    e0, l0 = checks._dg_ratio(x0, cl0)
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(x0, cl0, color="0.55", lw=1.0, label=f"core 0.025 c (default), dt 0.005: ratio {e0 / l0:.2f}")
    for (dt, ratio, *_), style in zip(r.data["rows"], ("C0--", "C0")):
        x, cl = checks._dg_history(dt, checks.DICKINSON_GOETZ_CORE)
        ax.plot(x, cl, style, lw=1.0, label=f"core {checks.DICKINSON_GOETZ_CORE:g} c, dt {dt:g}: ratio {ratio:.2f}")
        say(f"  45 deg start, core {checks.DICKINSON_GOETZ_CORE:g} c, dt {dt:g}: early/late lift ratio {ratio:.3f}")
    say(f"  45 deg start, default core, dt 0.005: ratio {e0 / l0:.3f}; RMS history change between the 0.05 c core's "
        f"steps {r.data['change']:.4f} ({'PASS' if r.passed else 'FAIL'})")
    for a, b in ((0.5, 1.5), (4.5, 5.5)):
        ax.axvspan(a, b, color="C2", alpha=0.12)
    lo, hi = ref.DICKINSON_GOETZ_RATIO_BAND
    ax.set(xlabel="chords travelled", ylabel="C_L", ylim=(0, 4.5), xlim=(0, 8.5),
           title=f"45 deg start at converged steps: C_L(0.5-1.5) / C_L(4.5-5.5) in [{lo}, {hi}] (shaded windows)")
    ax.legend(fontsize=8, loc="lower right")
    return _save(fig, out, "section_delayed_stall_resolved.png")


def _convergence(out: Path, say) -> Path:
    """The 45 deg start at dt 0.01, 0.005, 0.0025 c/U: the runs of
    :func:`.checks.section_time_step_convergence_45`, with their differences."""
    from . import checks

    r = checks.section_time_step_convergence_45()
    xs, hist = r.data["x"], r.data["cl"]
    first, second = r.data["changes"]
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, gridspec_kw={"height_ratios": (2, 1)})
    for dt, style in zip(sorted(hist, reverse=True), (":", "--", "-")):
        ax0.plot(xs, hist[dt], style, lw=1.0, label=f"dt {dt:g} c/U")
    ax0.set(ylabel="C_L", title=f"45 deg start, both edges: RMS change {100 * first:.2f} % / {100 * second:.2f} % "
                                "as dt halves from 0.01 / 0.005 (bar 2 %)")
    ax0.legend(fontsize=8)
    ax1.plot(xs, hist[0.01] - hist[0.005], lw=0.8, label="dt 0.01 - 0.005")
    ax1.plot(xs, hist[0.005] - hist[0.0025], lw=0.8, label="dt 0.005 - 0.0025")
    ax1.set(xlabel="chords travelled", ylabel="C_L difference")
    ax1.legend(fontsize=8)
    say(f"  45 deg convergence: RMS change {first:.4f} / {second:.4f} ({'PASS' if r.passed else 'FAIL'})")
    return _save(fig, out, "section_convergence.png")


def _wake_management(out: Path, say) -> Path:
    """Merged against unmanaged wake over 100 chords, 45 deg (both edges) and 5 deg (attached): the
    runs of :func:`.checks.section_wake_management_45` and :func:`.checks.section_wake_management_5`."""
    from . import checks

    fig, axes = plt.subplots(2, 2, figsize=(11, 5.5), sharex=True)
    for col, (r, alpha, bar) in enumerate(((checks.section_wake_management_45(), 45, 3.0),
                                           (checks.section_wake_management_5(), 5, 0.5))):
        for h, name in ((r.data["free"], "unmanaged"), (r.data["managed"], "merged")):
            x = h.t_force
            cl = h.force.imag / 0.5
            m = x >= 10.0
            axes[0, col].plot(x, cl, lw=0.6, label=f"{name}: mean C_L over 10-100 chords {cl[m].mean():.4f}")
            axes[1, col].plot(x, h.n_vortices, label=name)
        axes[0, col].set(ylabel="C_L", title=f"{alpha} deg, 100 chords: mean lift change {100 * r.measured:.2f} % "
                                             f"(bar {bar:g} %)")
        axes[0, col].legend(fontsize=8)
        axes[1, col].set(xlabel="chords travelled", ylabel="vortices")
        axes[1, col].legend(fontsize=8)
        say(f"  {alpha} deg wake management: |mean C_L change| {r.measured:.4f} ({'PASS' if r.passed else 'FAIL'})")
    axes[0, 1].set_ylim(0.4, 0.7)
    return _save(fig, out, "section_wake_management.png")


def _kelvin(out: Path, say) -> Path:
    """Total circulation of plate and wake at every step: the run of :func:`.checks.section_kelvin`."""
    from . import checks

    r = checks.section_kelvin()
    ratios = r.data["ratios"]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.semilogy(10 * np.arange(1, ratios.size + 1), np.maximum(ratios, 1e-18), "o-", ms=3, lw=0.8,
                label="|total| / shed |Gamma|")
    ax.axhline(1e-12, color="r", ls=":", label="bar 1e-12")
    ax.set(xlabel="step (dt 0.02 c/U, 45 deg, both edges, merging, sub-steps)", ylabel="relative circulation",
           title=f"Kelvin: largest {r.measured:.1e} at {ratios.size} sampled steps "
                 f"({r.data['merged']:.0f} vortices merged)")
    ax.legend(fontsize=8)
    say(f"  kelvin: max |total circulation| / shed |Gamma| {r.measured:.2e} ({'PASS' if r.passed else 'FAIL'})")
    return _save(fig, out, "section_kelvin.png")


def _added_mass(out: Path, say) -> Path:
    acc = 3.0
    mot = pivoting_motion(lambda t: (0.0, 0.0), lambda t: (0.5 * acc * t * t, acc * t), lambda t: (0.0, 0.0), 1.0)
    h = VortexSection(1.0, 0.01, te_shedding=False).run(mot, 50)
    expected = -ref.plate_added_mass(1.0, 1.0) * acc
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(h.t_force, h.force.imag, "o", ms=3, label="impulse method")
    ax.axhline(expected, color="k", ls="--", label="-rho pi c^2/4 a")
    ax.set(xlabel="t (s)", ylabel="F_n (N/m)", title="Plate accelerated normal to itself (no wake)")
    ax.legend()
    say(f"  added mass: relative error {np.abs(h.force.imag / expected - 1).max():.1e}")
    return _save(fig, out, "section_added_mass.png")


def _rotation(out: Path, say) -> Path:
    omega, dt = 0.002, 0.025
    series = {}
    for pivot in (0.0, 0.5):
        mot = pivoting_motion(lambda t: (-t, -1.0), lambda t: (0.0, 0.0),
                              lambda t: (-math.radians(5.0) - omega * t, -omega), 1.0, pivot=pivot)
        h = VortexSection(1.0, dt, lev="none", merge=Amalgamation()).run(mot, 1600)
        series[pivot] = (h.t_force, h.body_components("force_circ")[1])
    expected = (ref.rotational_normal_force(1.0, 1.0, omega, 1.0, 0.0)
                - ref.rotational_normal_force(1.0, 1.0, omega, 1.0, 0.5))
    t, f0 = series[0.0]
    diff = f0 - series[0.5][1]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(t, diff / expected, label="model: F_n(pivot LE) - F_n(pivot mid-chord)")
    ax.plot(t, ref.wagner_jones(2 * t), "k:", label="Wagner build-up of a step in downwash")
    ax.axhline(1.0, color="k", ls="--", label="pi (x0_b - x0_a) rho U Omega c^2")
    ax.set(xlabel="chords travelled", ylabel="ratio to quasi-steady", ylim=(0.4, 1.1),
           title=f"Rotational circulation: {diff[-1] / expected:.3f} of the quasi-steady value at 40 chords")
    ax.legend(fontsize=8)
    say(f"  rotational limit: {diff[-1] / expected:.4f} of pi (3/4 - x0) rho U Omega c^2 (difference of pivots)")
    return _save(fig, out, "section_rotation.png")


def _hover(out: Path, say) -> Path:
    """The hover stress check's own runs (:func:`.checks.section_hover_stress`, 150 steps per cycle)."""
    from . import checks

    steps = checks.HOVER_STRESS_STEPS[0]
    fig, ax = plt.subplots(figsize=(8, 4))
    for name in ref.WANG_HOVER_PHASES:
        r = checks.section_hover_stress(name, steps)
        cl = r.data["cl"]
        cyc = 1.0 + (np.arange(cl.size) + 1.0) / steps
        ax.plot(cyc, cl, label=f"{name}: mean C_L {cl.mean():.2f}, max |C_L| {r.measured:.1f}")
        say(f"  hover {name}: mean C_L {cl.mean():.3f}, max |C_L| over cycles 2-4 {r.measured:.2f} "
            f"({'PASS' if r.passed else 'FAIL'})")
    for sign in (1, -1):
        ax.axhline(sign * ref.WANG_HOVER_MAX_CL, color="r", ls=":", lw=0.8)
    ax.set(xlabel="cycles", ylabel="C_L (on U_max)", ylim=(-8, 8),
           title=f"Wang, Birch & Dickinson 2004 2-D hover, A0/c = {ref.WANG_HOVER_A0_OVER_C}, both edges shedding")
    ax.legend(fontsize=8)
    return _save(fig, out, "section_hover.png")


def _hover_mean_force(out: Path, say, timings: tuple[str, ...] | None = None) -> Path:
    """The 20-cycle hover wake bar read on the mean force (:func:`.checks.section_hover_wake_mean_force`):
    each timing's change of the ensemble mean (drag, lift), in % of the unmanaged mean force, with its
    95 % ellipse, against the 3 % disc. Reads the shipped ensemble members (no runs)."""
    from . import checks
    from .hover_wake_ensemble import BAR, MEAN_FORCE_K
    from .mean_force_change import ellipse_boundary

    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    theta = np.linspace(0.0, 2.0 * math.pi, 361)
    ax.plot(100 * BAR * np.cos(theta), 100 * BAR * np.sin(theta), "r:", lw=1.0, label=f"bar: {100 * BAR:g} % of |F|")
    reach = BAR
    for name in timings or tuple(ref.WANG_HOVER_PHASES):
        r = checks.section_hover_wake_mean_force(name)
        fc = r.data["force_change"]
        if fc is None:
            say(f"  hover mean force {name}: {r.detail}")
            continue
        ring = ellipse_boundary(np.array(fc.delta), fc.covariance, fc.radius, theta)
        reach = max(reach, fc.farthest)
        scope = f", k >= {MEAN_FORCE_K[name][0]}" if name in MEAN_FORCE_K else ""
        line, = ax.plot(100 * ring[0], 100 * ring[1], lw=1.2,
                        label=f"{name} ({fc.pairs} pairs{scope}): {100 * fc.nearest:.2f}-{100 * fc.farthest:.2f} %, "
                              f"{fc.verdict}")
        ax.plot(100 * fc.delta[0], 100 * fc.delta[1], "o", color=line.get_color(), ms=4)
        say(f"  hover mean force {name}: |delta| {100 * fc.norm:.2f} %, 95 % ellipse {100 * fc.nearest:.2f} .. "
            f"{100 * fc.farthest:.2f} % ({fc.verdict})")
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.axvline(0.0, color="0.7", lw=0.6)
    lim = 100 * reach * 1.25
    ax.set(xlim=(-lim, lim), ylim=(-lim, lim), aspect="equal", xlabel="drag change, % of |F unmanaged|",
           ylabel="lift change, % of |F unmanaged|",
           title="2-D hover, 20 cycles: merged against unmanaged wake,\nchange of the mean force (95 % ellipses)")
    ax.legend(fontsize=7, loc="lower left")
    return _save(fig, out, "section_hover_mean_force.png")


def _hover_wake_summary(out: Path, say) -> Path:
    """Every shipped merge rule of the 20-cycle hover (:mod:`.hover_wake_summary`): the lift, drag and
    mean-force changes against the unmanaged wake with their 95 % intervals. Reads the shipped members
    of this machine's fingerprints (no runs; an empty figure where there are none)."""
    from .hover_wake_summary import plot_summary, shipped_results

    results, skipped = shipped_results()
    say(f"  hover wake summary: {len(results)} rows of rule and timing ({skipped} records left out)")
    return plot_summary(results, out / "section_hover_wake_summary.png")


CASES: dict[str, Callable] = {"wagner": _wagner, "delayed_stall": _delayed_stall,
                              "delayed_stall_resolved": _delayed_stall_resolved, "convergence": _convergence,
                              "wake_management": _wake_management, "kelvin": _kelvin, "added_mass": _added_mass,
                              "rotation": _rotation, "hover": _hover, "hover_mean_force": _hover_mean_force,
                              "hover_wake_summary": _hover_wake_summary}


def write_section_validation(out_dir: str | Path, progress: Callable[[str], None] | None = None) -> list[Path]:
    """Run every 2-D section case and write its PNG into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    if not out.is_dir():
        raise ValueError(f"output folder {out} does not exist")
    say = progress or (lambda s: None)
    paths = []
    for name, case in CASES.items():
        say(f"section case {name} ...")
        paths.append(case(out, say))
    return paths
