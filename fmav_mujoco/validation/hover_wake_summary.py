"""Every merge rule whose runs are shipped for the 20-cycle 2-D hover, in one table and one figure
(``fmav validate hover-wake-summary``; reads records, runs nothing but the fingerprint probes).

The wake-management question of issue 3 (:mod:`.hover_wake_ensemble`) was asked of one merge rule
after another over three rotation timings across several sessions, each result in its own member
file and its own paragraph. This module reads every shipped record of the current model fingerprint,
groups the managed runs by the full merge settings they ran with (a record's ``"settings"``,
normalised by :func:`normal_settings`, so records of the earlier "oldest" rule that share a file
with the check's merge stay apart), pairs each with the unmanaged run of the same member k wherever
that is stored (under one fingerprint the unmanaged run of a k is one deterministic run, whichever
file holds it: so a rule's pairs can be more than its own file's complete records), and gives for
each group, over all its complete pairs:

- the change of the ensemble mean lift and drag (managed over unmanaged minus 1; C_L on U_max, drag
  opposing the stroke, both per unit span, stroke frame) with the 95 % Student-t interval, each
  component's verdict and the lift-and-drag verdict of :func:`.hover_wake_ensemble.summarise`;
- the mean-force reading of :mod:`.mean_force_change`: delta = (F_managed - F_unmanaged) /
  |F_unmanaged|, F = (mean drag, mean lift), the nearest and farthest |delta| on its 95 % ellipse,
  and its verdict.

Over all complete pairs: where a stopping rule fixed a look (the delayed timing's check, k < 480 for
lift and drag, k = 480-713 for the mean force), the checks' own numbers are those of the look and
this table is a reading over everything shipped, not a decision. Rules tried only in runs that were
not shipped (the symmetric diagnostics of :mod:`.hover_wake_ensemble`) are not in it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from . import hover_wake_ensemble as hwe

TIMINGS = ("advanced", "symmetric", "delayed")
#: the ensembles' setup: cycles per run and steps per cycle
CYCLES, STEPS_PER_CYCLE = 20, 150
_COLOURS = {"pass": "C2", "undecided": "C1", "fail": "C3"}
#: what the count of records left out covers (see :func:`shipped_results`)
_LEFT_OUT = ("another fingerprint, no settings, a core-growth run of another core fingerprint, or a rule with no "
             "unmanaged run")
#: what a record's settings mean where they do not name a field (records predating the field)
_IMPLIED = {"hard_rule": "oldest", "v0": 1e-3, "core_growth": False}

Settings = dict[str, float | int | str | bool]


def normal_settings(settings: Settings) -> Settings:
    """A record's merge settings with the fields it leaves out filled in as they ran (``_IMPLIED``),
    counts as int and other numbers as float, so that equal rules compare and group as equal."""
    out: Settings = {}
    for name, value in {**_IMPLIED, **settings}.items():
        if isinstance(value, bool) or isinstance(value, str):
            out[name] = value
        elif name in ("limit", "hard"):
            out[name] = int(value)
        else:
            out[name] = float(value)
    return dict(sorted(out.items()))


@dataclass(frozen=True)
class VariantResult:
    """One merge rule on one timing, over its complete pairs.

    settings: the normalised merge settings of its managed runs (:func:`normal_settings`,
    ``Amalgamation`` fields); is_check: they are ``checks.HOVER_WAKE_MERGE``; pairs: complete pairs
    (a member with a diverged run is out); managed_only: managed runs with no unmanaged run of their k
    stored; diverged: members with a diverged run; lift, drag: change of the ensemble mean
    (fraction); lift_se, drag_se: 1 SE; q: Student's t quantile (0.975) at pairs - 1 degrees of
    freedom; lift_verdict, drag_verdict: each against the 3 % bar; verdict: both together;
    force_delta: the mean-force change (drag, lift) as a fraction of |F_unmanaged|; force_nearest,
    force_farthest: |delta| over its 95 % ellipse (nan below 3 pairs); force_verdict: its verdict
    against the same bar.
    """

    timing: str
    settings: Settings
    is_check: bool
    pairs: int
    managed_only: int
    diverged: int
    lift: float
    lift_se: float
    drag: float
    drag_se: float
    q: float
    lift_verdict: str
    drag_verdict: str
    verdict: str
    force_delta: tuple[float, float]
    force_nearest: float
    force_farthest: float
    force_verdict: str

    @property
    def label(self) -> str:
        """The rule in words (:func:`rule_label`), marked where it is the check's merge."""
        return rule_label(self.settings) + (" (the check's)" if self.is_check else "")


def rule_label(settings: Settings) -> str:
    """A merge rule in words, from its settings (see :class:`~fmav_mujoco.aero.vortex2d.Amalgamation`)."""
    s = normal_settings(settings)
    parts = [f"{str(s['hard_rule']).replace('_', '-')} above {s['hard']}"]
    if s["v0"] > 0.0:
        parts.append(f"criterion from {s['limit']}")
    if s.get("gamma_max", 0.5) != 0.5:
        parts.append(f"cap {s['gamma_max']:g}")
    if s.get("near", 1.0) != 1.0:
        parts.append(f"near {s['near']:g} c")
    if s["core_growth"]:
        parts.append("core growth")
    return ", ".join(parts)


def _record_files(data_dir: Path, timing: str) -> list[Path]:
    base = hwe.member_path(data_dir, timing, CYCLES, STEPS_PER_CYCLE)
    return [base, *sorted(base.parent.glob(base.stem + "_merge-*.jsonl"))]


def gather(data_dir: str | Path, timing: str, model: str, core_model: Callable[[], str]
           ) -> tuple[dict[int, dict], dict[str, dict[int, dict]], int]:
    """(unmanaged runs by k, managed runs by normalised settings (JSON text) and k, records not used)
    of one timing's member files in ``data_dir``. Only records whose "model" is ``model`` are used; a
    managed run with growing cores only where its record's "core_model" is ``core_model()`` (called
    only then; its record's unmanaged run is used either way); a managed run without "settings" is
    not used. The first record of a k found is kept."""
    unmanaged: dict[int, dict] = {}
    managed: dict[str, dict[int, dict]] = {}
    skipped = 0
    for path in _record_files(Path(data_dir), timing):
        for rec in hwe.load_members(path):
            if rec.get("model") != model:
                skipped += 1
                continue
            k = int(rec["k"])
            if "unmanaged" in rec:
                unmanaged.setdefault(k, {key: rec[key] for key in ("unmanaged", "unmanaged_cycles") if key in rec})
            if "managed" not in rec:
                continue
            settings = rec.get("settings")
            if settings is None or (settings.get("core_growth") and rec.get("core_model") != core_model()):
                skipped += 1
                continue
            group = managed.setdefault(json.dumps(normal_settings(settings)), {})
            group.setdefault(k, {key: rec[key] for key in ("managed", "managed_cycles") if key in rec})
    return unmanaged, managed, skipped


def summarise_variant(timing: str, settings: Settings, is_check: bool, members: list[dict]) -> VariantResult:
    """The :class:`VariantResult` of one rule's members (records with "k", "managed" and, where one is
    stored, "unmanaged"; a value None is a diverged run)."""
    s = hwe.summarise(members)
    done = hwe.complete_members([r for r in members if r.get("managed") is not None and r.get("unmanaged") is not None])
    delta, nearest, farthest, force_verdict = (math.nan, math.nan), math.nan, math.nan, "undecided"
    if done:
        fc = hwe.pairs_force_change(done)
        delta = fc.delta
        if len(done) >= 3:
            nearest, farthest, force_verdict = fc.nearest, fc.farthest, fc.verdict
    managed_only = sum(1 for r in members if r.get("managed") is not None and "unmanaged" not in r)
    return VariantResult(timing, settings, is_check, s.pairs, managed_only, len(s.diverged), s.change,
                         s.standard_error, s.drag_change, s.drag_standard_error, hwe.quantile95(s.dof),
                         hwe.verdict(s.change, s.standard_error, hwe.BAR, s.dof),
                         hwe.verdict(s.drag_change, s.drag_standard_error, hwe.BAR, s.drag_dof), s.verdict,
                         delta, nearest, farthest, force_verdict)


def shipped_results(data_dir: str | Path = hwe.DATA_DIR, timings: tuple[str, ...] = TIMINGS,
                    model: Callable[[str], str] = hwe.model_fingerprint,
                    core_model: Callable[[str], str] = hwe.core_fingerprint) -> tuple[list[VariantResult], int]:
    """Every merge rule's result on every timing from the member files in ``data_dir`` (rules in order
    of their first record), and the number of records left out (another model fingerprint, a core
    variant's other core fingerprint, a managed run without settings, or a rule none of whose members
    has an unmanaged run stored). ``model`` and ``core_model`` give a timing's fingerprints (defaults:
    this code's, by their probe runs)."""
    check = normal_settings(hwe.merge_settings())  # the check's merge
    results: list[VariantResult] = []
    skipped_all = 0
    for timing in timings:
        unmanaged, managed, skipped = gather(data_dir, timing, model(timing), lambda t=timing: core_model(t))
        skipped_all += skipped
        for key, runs in managed.items():
            settings = json.loads(key)
            members = [{"k": k, **run, **unmanaged.get(k, {})} for k, run in sorted(runs.items())]
            if not any("unmanaged" in m for m in members):
                skipped_all += len(members)
                continue
            results.append(summarise_variant(timing, settings, settings == check, members))
    return results, skipped_all


def _pct(v: float) -> str:
    return f"{100 * v:+.2f} %" if math.isfinite(v) else "-"


def table_markdown(results: list[VariantResult]) -> str:
    """The results as a Markdown table (changes +- 1 SE, 95 % intervals, both readings' verdicts; the
    managed runs without an unmanaged run of their k, and the members with a diverged run, counted)."""
    lines = ["| Timing | Merge rule | Pairs | Managed alone / diverged | Lift change (1 SE) | Lift 95 % | "
             "Drag change (1 SE) | Lift-and-drag verdict | Mean-force 95 % ellipse, \\|delta\\| | Mean-force verdict |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        ellipse = (f"{100 * r.force_nearest:.2f} .. {100 * r.force_farthest:.2f} %"
                   if math.isfinite(r.force_farthest) else "-")
        label = r.label.replace("|", "\\|")
        lines.append(f"| {r.timing} | {label} | {r.pairs} | {r.managed_only} / {r.diverged} | "
                     f"{_pct(r.lift)} +- {100 * r.lift_se:.2f} % | "
                     f"{_pct(r.lift - r.q * r.lift_se)} .. {_pct(r.lift + r.q * r.lift_se)} | "
                     f"{_pct(r.drag)} +- {100 * r.drag_se:.2f} % | {r.verdict} | {ellipse} | {r.force_verdict} |")
    return "\n".join(lines)


def panel_colours(r: VariantResult) -> tuple[str, str, str]:
    """The figure's colours of one row: the lift's, the drag's and the mean force's own verdict."""
    return _COLOURS[r.lift_verdict], _COLOURS[r.drag_verdict], _COLOURS[r.force_verdict]


def plot_summary(results: list[VariantResult], png_path: str | Path, bar: float = hwe.BAR) -> Path:
    """PNG: one row per rule and timing; the lift and drag changes with their 95 % intervals, and the
    mean-force change's |delta| range over its 95 % ellipse, against the bar (dashed); colour: each
    panel's own verdict (the lift's, the drag's, the mean force's)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(reversed(results))  # the first result at the top
    y = np.arange(len(rows))
    fig, axes = plt.subplots(1, 3, figsize=(15, 0.36 * len(rows) + 1.6), sharey=True)
    for ax, title in zip(axes, ("mean lift change (%)", "mean drag change (%)", "|mean-force change| (% of |F|)")):
        ax.axvspan(-100 * bar if ax is not axes[2] else 0.0, 100 * bar, color="0.92", zorder=0)
        for s in ((-1, 1) if ax is not axes[2] else (1,)):
            ax.axvline(100 * s * bar, color="k", ls="--", lw=0.8)
        ax.axvline(0.0, color="0.5", lw=0.6)
        ax.set_xlabel(title)
    for yi, r in zip(y, rows):
        lift_colour, drag_colour, force_colour = panel_colours(r)
        for ax, v, se, colour in ((axes[0], r.lift, r.lift_se, lift_colour), (axes[1], r.drag, r.drag_se, drag_colour)):
            ax.errorbar(100 * v, yi, xerr=100 * r.q * se, fmt="o", color=colour, ms=4, capsize=2)
        if math.isfinite(r.force_farthest):
            axes[2].plot([100 * r.force_nearest, 100 * r.force_farthest], [yi, yi], color=force_colour,
                         lw=3, solid_capstyle="butt")
    axes[0].set_yticks(y)
    axes[0].set_yticklabels([f"{r.timing}: {r.label} [{r.pairs}]" for r in rows], fontsize=8)
    for yi, (upper, lower) in enumerate(zip(rows[1:], rows[:-1])):
        if upper.timing != lower.timing:
            for ax in axes:
                ax.axhline(yi + 0.5, color="0.6", lw=0.6)
    handles = [plt.Line2D([], [], color=c, marker="o", ls="", label=v) for v, c in _COLOURS.items()]
    axes[2].legend(handles=handles, fontsize=8, loc="lower right", title="verdict", title_fontsize=8)
    fig.suptitle("20-cycle 2-D hover: merged against unmanaged wake, every shipped merge rule over its complete "
                 "pairs [n]; 95 % intervals, bar 3 % dashed", fontsize=10)
    fig.tight_layout()
    png_path = Path(png_path)
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
    return png_path


def write_summary(out_dir: str | Path, data_dir: str | Path = hwe.DATA_DIR,
                  progress: Callable[[str], None] | None = None) -> tuple[list[VariantResult], Path, Path]:
    """(results, Markdown table path, PNG path) of the shipped ensembles, written in ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if progress:
        progress("model fingerprints (two short probe runs per timing) ...")
    results, skipped = shipped_results(data_dir)
    if not results:
        raise ValueError(f"no shipped ensemble member under this machine's model fingerprints in {data_dir} "
                         f"({skipped} records left out: {_LEFT_OUT})")
    note = (f"\n\nOver all shipped complete pairs of the current model fingerprints ({skipped} records left out: "
            f"{_LEFT_OUT}); where a stopping rule fixed a look, the checks' own numbers are those of the look.\n")
    md = out / "hover_wake_summary.md"
    md.write_text("# 20-cycle 2-D hover wake management: every shipped merge rule\n\n" + table_markdown(results) + note)
    png = plot_summary(results, out / "hover_wake_summary.png")
    return results, md, png
