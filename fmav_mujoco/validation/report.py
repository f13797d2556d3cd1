"""``fmav validate all``: every validation check of :mod:`.checks` and the validation figures, written
as one report: ``validation_report.md`` (Markdown), ``validation_report.html`` (self-contained, the
PNGs embedded) and ``validation_report.json`` (the table at full precision), with the PNGs beside them.

The table's numbers are the :class:`~.checks.CheckResult` values the tests assert (the same
functions, the references of :mod:`.references`); a check that fails in the tests fails here. The
figures come from the ``fmav validate section|beam|robofly|sweep-rotation`` writers. ``quick``
runs the cheap checks and figures only (seconds); the full report takes a few minutes (the vortex
tier's Robofly runs and the rotation-timing sweep).
"""

from __future__ import annotations

import base64
import html
import json
import math
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from . import checks as ck

__all__ = ["ValidationReport", "write_report", "format_value"]


@dataclass
class ValidationReport:
    """results: the checks, in report order; markdown, html, json: the files; figures: the PNGs;
    wall_time: s; quick: the quick form."""

    results: list[ck.CheckResult]
    markdown: Path
    html: Path
    json: Path
    figures: list[Path]
    wall_time: float
    quick: bool

    @property
    def passed(self) -> int:
        return sum(r.passed for r in self.results)

    @property
    def failed(self) -> list[ck.CheckResult]:
        return [r for r in self.results if not r.passed]


def _json_number(v: float | None) -> float | None:
    """v for the JSON report; None for a non-finite value (strict JSON has no NaN or Infinity)."""
    return None if v is None or not math.isfinite(v) else v


def format_value(v) -> str:
    """A table cell: 6 significant digits, bands as [lo, hi], None as '-'."""
    if v is None:
        return "-"
    if isinstance(v, tuple):
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    if isinstance(v, float) and (v == 0.0 or math.isfinite(v)):
        return f"{v:.6g}"
    return str(v)


def _cell(text: str) -> str:
    """A Markdown table cell: pipes escaped."""
    return str(text).replace("|", "\\|")


def _figures(out: Path, quick: bool, say) -> list[tuple[str, Path]]:
    from .beam_plots import write_beam_validation
    from .section_plots import CASES

    figs: list[tuple[str, Path]] = []
    say("figures: beam ...")
    figs.append(("Lumped beam: frequency errors vs lumps (fmav validate beam)", write_beam_validation(out)))
    section = ("wagner", "delayed_stall", "added_mass", "rotation", "kelvin", "hover_mean_force")
    if not quick:
        section += ("delayed_stall_resolved", "convergence", "wake_management", "hover")
    titles = {"wagner": "Impulsive start at 5 deg against Wagner / R.T. Jones",
              "delayed_stall": "Impulsive starts: delayed stall above 13.5 deg, none below (Dickinson & Goetz 1993)",
              "delayed_stall_resolved": "Impulsive start at 45 deg at converged steps, 0.05 c core against the "
                                        "default 0.025 c (Dickinson & Goetz 1993)",
              "convergence": "Impulsive start at 45 deg: lift history as the step halves twice",
              "wake_management": "Impulsive starts at 45 and 5 deg over 100 chords: merged against unmanaged "
                                 "wake",
              "kelvin": "Kelvin's theorem: total circulation of plate and wake at every step",
              "added_mass": "Plate accelerated normal to itself: added mass",
              "rotation": "Slow pitch during translation: rotational circulation",
              "hover": "2-D hover stress test (Wang, Birch & Dickinson 2004 kinematics)",
              "hover_mean_force": "2-D hover, 20 cycles: change of the mean force by wake merging, 95 % ellipses "
                                  "of the shipped ensembles"}
    for name in section:
        say(f"figures: section {name} ...")
        figs.append((titles[name] + " (fmav validate section)", CASES[name](out, lambda s: None)))
    if not quick:
        from .robofly_plots import write_robofly_validation, write_rotation_sweep

        say("figures: robofly (both tiers) ...")
        paths, _ = write_robofly_validation(out, wingbeats=2.0)
        figs.append(("Robofly: C_L and C_D over the last stroke cycle, both tiers (fmav validate robofly)", paths[0]))
        figs.append(("Robofly: translating wing at 45 deg, both tiers", paths[1]))
        say("figures: rotation-timing sweep (both tiers) ...")
        path, _ = write_rotation_sweep(out)
        figs.append(("Mean lift vs rotation timing, both tiers (fmav validate sweep-rotation)", path))
    return figs


def _markdown(results, figs, wall, quick, groups) -> str:
    n_pass = sum(r.passed for r in results)
    lines = ["# fmav-mujoco validation report", "",
             f"{'Quick form' if quick else 'Full report'}: {len(results)} checks, **{n_pass} passed, "
             f"{len(results) - n_pass} failed**; wall time {wall:.0f} s "
             f"(Python {platform.python_version()}, {platform.machine()}).", "",
             "Each row is a check of `fmav_mujoco/validation/checks.py`, the function the test suite asserts; "
             "reference values come from `fmav_mujoco/validation/references.py`. `m` is the measured value, "
             "`r` the reference, `tol` the tolerance.", ""]
    failed = [r for r in results if not r.passed]
    if failed:
        lines += ["## Failing checks", ""] + [f"- **{r.name}**: {r.title}: measured {format_value(r.measured)}, "
                                               f"reference {format_value(r.reference)} ({r.criterion}, tolerance "
                                               f"{format_value(r.tolerance)})" for r in failed] + [""]
    for group in groups:
        rows = [r for r in results if r.name.split(".")[0] == group]
        if not rows:
            continue
        lines += [f"## {ck.GROUP_TITLES[group]}", "",
                  "| check | what | measured | reference | tolerance | criterion | unit | result | source |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for r in rows:
            what = r.title + (f" ({r.detail})" if r.detail else "")
            cells = [f"`{r.name}`", what, format_value(r.measured), format_value(r.reference),
                     format_value(r.tolerance), r.criterion, r.unit, "PASS" if r.passed else "**FAIL**", r.source]
            lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        lines.append("")
    if figs:
        lines += ["## Figures", ""]
        for title, path in figs:
            lines += [f"### {title}", "", f"![{title}]({path.name})", ""]
    return "\n".join(lines) + "\n"


def _html(markdown_text: str, results, figs, wall, quick, groups) -> str:
    esc = html.escape
    n_pass = sum(r.passed for r in results)
    parts = ["<!DOCTYPE html>", "<html><head><meta charset='utf-8'><title>fmav-mujoco validation report</title>",
             "<style>body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
             "table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #bbb;padding:3px 6px;"
             "vertical-align:top}th{background:#eee}.pass{color:#060}.fail{color:#b00;font-weight:bold}"
             "img{max-width:100%}</style></head><body>",
             "<h1>fmav-mujoco validation report</h1>",
             f"<p>{'Quick form' if quick else 'Full report'}: {len(results)} checks, <b>{n_pass} passed, "
             f"{len(results) - n_pass} failed</b>; wall time {wall:.0f} s.</p>",
             "<p>Each row is a check of <code>fmav_mujoco/validation/checks.py</code>, the function the test suite "
             "asserts; reference values come from <code>fmav_mujoco/validation/references.py</code>.</p>"]
    for group in groups:
        rows = [r for r in results if r.name.split(".")[0] == group]
        if not rows:
            continue
        parts.append(f"<h2>{esc(ck.GROUP_TITLES[group])}</h2><table><tr><th>check</th><th>what</th><th>measured</th>"
                     "<th>reference</th><th>tolerance</th><th>criterion</th><th>unit</th><th>result</th>"
                     "<th>source</th></tr>")
        for r in rows:
            what = r.title + (f" ({r.detail})" if r.detail else "")
            cls, word = ("pass", "PASS") if r.passed else ("fail", "FAIL")
            parts.append(f"<tr><td><code>{esc(r.name)}</code></td><td>{esc(what)}</td>"
                         f"<td>{format_value(r.measured)}</td>"
                         f"<td>{esc(format_value(r.reference))}</td><td>{format_value(r.tolerance)}</td>"
                         f"<td>{esc(r.criterion)}</td><td>{esc(r.unit)}</td><td class='{cls}'>{word}</td>"
                         f"<td>{esc(r.source)}</td></tr>")
        parts.append("</table>")
    if figs:
        parts.append("<h2>Figures</h2>")
        for title, path in figs:
            data = base64.b64encode(path.read_bytes()).decode("ascii")
            parts.append(f"<h3>{esc(title)}</h3><img alt='{esc(title)}' src='data:image/png;base64,{data}'>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_report(out_dir: str | Path, quick: bool = False, figures: bool = True, names=None,
                 progress: Callable[[str], None] | None = None) -> ValidationReport:
    """Run the checks (all, the quick ones, or ``names``) and the figures; write the report into ``out_dir``
    (created if missing). Returns the :class:`ValidationReport`."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda s: None)
    t0 = time.perf_counter()
    results = ck.run_checks(names=names, quick=quick, progress=say)
    figs = _figures(out, quick, say) if figures else []
    wall = time.perf_counter() - t0
    groups = list(ck.GROUP_TITLES)
    md = _markdown(results, figs, wall, quick, groups)
    md_path = out / "validation_report.md"
    md_path.write_text(md)
    html_path = out / "validation_report.html"
    html_path.write_text(_html(md, results, figs, wall, quick, groups))
    json_path = out / "validation_report.json"
    json_path.write_text(json.dumps({
        "quick": quick, "wall_time_s": wall, "passed": sum(r.passed for r in results), "total": len(results),
        "checks": [{"name": r.name, "title": r.title, "measured": _json_number(r.measured),
                    "reference": ([_json_number(v) for v in r.reference] if isinstance(r.reference, tuple)
                                  else _json_number(r.reference)),
                    "tolerance": _json_number(r.tolerance), "unit": r.unit, "passed": r.passed,
                    "criterion": r.criterion,
                    "source": r.source, "detail": r.detail} for r in results],
        "figures": [p.name for _, p in figs]}, indent=2, allow_nan=False) + "\n")  # strict JSON: no NaN / Infinity
    return ValidationReport(results, md_path, html_path, json_path, [p for _, p in figs], wall, quick)
