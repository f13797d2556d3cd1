"""``fmav validate robofly`` and ``fmav validate sweep-rotation``: PNG figures and tables of the Robofly
cases with both aero tiers overlaid (see :mod:`fmav_mujoco.validation.robofly`)."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import references as ref  # noqa: E402
from . import robofly as rb  # noqa: E402

__all__ = ["write_robofly_validation", "write_rotation_sweep"]

TIERS = ("quasi_steady", "vortex")


def _folder(out_dir) -> Path:
    out = Path(out_dir)
    if not out.is_dir():
        raise ValueError(f"output folder {out} does not exist")
    return out


def write_robofly_validation(out_dir: str | Path, wingbeats: float = 3.0,
                             progress: Callable[[str], None] | None = None) -> tuple[list[Path], dict]:
    """Lift and drag coefficient vs stroke cycle (advanced, symmetric, delayed rotation; both tiers), the
    translating-wing check, and a Markdown table of mean coefficients. Returns the files and the numbers."""
    out = _folder(out_dir)
    say = progress or (lambda s: None)
    runs: dict[tuple[str, str], rb.RoboflyRun] = {}
    for tier in TIERS:
        for name, kin in rb.rotation_cases().items():
            say(f"  robofly {name} rotation, {tier} tier, {wingbeats:g} wingbeats ...")
            runs[tier, name] = rb.fly_robofly(kin, aero=tier, n_wingbeats=wingbeats)
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True, sharey="row")
    for j, name in enumerate(("advanced", "symmetric", "delayed")):
        for tier, style in zip(TIERS, ("--", "-")):
            r = runs[tier, name]
            last = r.phase >= r.phase.max() - 1.0 - 1e-9
            cyc = r.phase[last] - (r.phase.max() - 1.0)
            axes[0, j].plot(cyc, r.cl[last], style, label=f"{tier} (mean {r.mean_cl:.2f})")
            axes[1, j].plot(cyc, r.cd[last], style, label=f"{tier} (mean {r.mean_cd:.2f})")
        axes[0, j].set_title(f"{name} rotation")
        axes[1, j].set_xlabel("stroke cycle (last wingbeat)")
        for a in axes[:, j]:
            a.grid(alpha=0.3)
            a.legend(fontsize=8)
    axes[0, 0].set_ylabel("C_L")
    axes[1, 0].set_ylabel("C_D")
    fig.suptitle("Robofly (Dickinson et al. 1999 protocol: Phi 160 deg, alpha 40 deg, flip +-8 % of the cycle); "
                 "coefficients per 1/2 rho S <U_r2^2>")
    fig.tight_layout()
    p_cycle = out / "robofly_cycle.png"
    fig.savefig(p_cycle, dpi=110)
    plt.close(fig)

    say("  translating wing at 45 deg, both tiers ...")
    trans = {}
    robofly = rb.load("robofly")
    fig, ax = plt.subplots(figsize=(7, 4))
    for tier, style in zip(TIERS, ("--", "-")):
        cl, r = rb.translating_lift(tier, 45.0)
        trans[tier] = cl
        q = 0.5 * robofly.fluid_density * robofly.planform.area * np.maximum(r.speed_r2, 1e-9) ** 2
        sel = r.chords > 0.2
        ax.plot(r.chords[sel], (r.lift / q)[sel], style, label=f"{tier}: mean {cl:.2f} over 2-3 chords")
    target = ref.dickinson_cl_deg(45.0)
    ax.axhline(target, color="k", lw=0.8, label=f"Dickinson 1999 fit C_L(45) = {target:.2f}")
    ax.axvspan(*ref.ROBOFLY_TRANSLATION_CHORDS, color="0.9")
    ax.set_ylim(0, 4)
    ax.set_xlabel("chords travelled at r2")
    ax.set_ylabel("C_L (per 1/2 rho S U_r2^2)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    p_trans = out / "robofly_translation.png"
    fig.savefig(p_trans, dpi=110)
    plt.close(fig)

    lines = ["| tier | rotation | mean C_L | mean C_D | C_L / C_L(delayed) |", "| --- | --- | --- | --- | --- |"]
    for tier in TIERS:
        dly = runs[tier, "delayed"].mean_cl
        for name in ("advanced", "symmetric", "delayed"):
            r = runs[tier, name]
            lines.append(f"| {tier} | {name} | {r.mean_cl:.3f} | {r.mean_cd:.3f} | {r.mean_cl / dly:.2f} |")
    lines += ["", f"Translating wing at 45 deg, mean C_L over {ref.ROBOFLY_TRANSLATION_CHORDS[0]:g}-"
              f"{ref.ROBOFLY_TRANSLATION_CHORDS[1]:g} chords (Dickinson fit {target:.2f}, accepted within "
              f"{100 * ref.ROBOFLY_TRANSLATION_TOLERANCE:.0f} %):"]
    for tier in TIERS:
        lines.append(f"- {tier}: {trans[tier]:.3f} ({100 * (trans[tier] / target - 1):+.1f} %)")
    p_table = out / "robofly_table.md"
    p_table.write_text("\n".join(lines) + "\n")
    numbers = {"mean_cl": {f"{t}/{n}": runs[t, n].mean_cl for t, n in runs},
               "mean_cd": {f"{t}/{n}": runs[t, n].mean_cd for t, n in runs}, "translating_cl": trans}
    return [p_cycle, p_trans, p_table], numbers


def write_rotation_sweep(out_dir: str | Path, advances=None, wingbeats: float = 2.0,
                         progress: Callable[[str], None] | None = None) -> tuple[Path, dict]:
    """Mean lift and drag coefficient vs rotation timing (advance > 0 to delay < 0), both tiers."""
    out = _folder(out_dir)
    say = progress or (lambda s: None)
    adv = np.linspace(-0.12, 0.12, 7) if advances is None else np.asarray(advances, dtype=float)
    res = {}
    for tier in TIERS:
        say(f"  rotation timing sweep, {tier} tier, {adv.size} points ...")
        res[tier] = rb.rotation_timing_study(adv, aero=tier, n_wingbeats=wingbeats)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for tier, style in zip(TIERS, ("o--", "s-")):
        ax[0].plot(adv, res[tier][0], style, label=tier)
        ax[1].plot(adv, res[tier][1], style, label=tier)
    for a, lab in zip(ax, ("mean C_L", "mean C_D")):
        a.set_xlabel("rotation advance (fraction of the cycle; > 0 advanced, < 0 delayed)")
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
        a.legend()
    fig.suptitle("Robofly: pitch advance controls lift (seed section 1; Dickinson et al. 1999)")
    fig.tight_layout()
    path = out / "rotation_sweep.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path, {"advance": adv.tolist(), **{t: {"cl": res[t][0].tolist(), "cd": res[t][1].tolist()} for t in TIERS}}
