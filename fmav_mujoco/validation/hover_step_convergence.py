"""Time-step convergence of the 20-cycle 2-D hover's mean forces (``fmav validate hover-step-convergence``).

The wake-management bar of issue 3 compares the merged and the unmanaged wake at one time step (150
steps per cycle). This study asks the question beside it: how much does the unmanaged run's 20-cycle
mean lift and drag (cycles 2 to 20, coefficients on U_max = pi f A0 and the chord, per unit span)
move when the step is halved or doubled? The flow is chaotic (see :mod:`.hover_wake_ensemble`), so
one run per step count says nothing; each step count is an arm of an ensemble of runs, member k with
the rotation phase moved by k * :data:`PHASE_STEP` rad (1e-6: a thousand times the wake ensemble's
ladder, so neighbouring members start further apart; over 1000 members the phase moves by 1e-3 rad,
which moves a mean lift by about 1e-4 in C_L, far below the scatter). The same k at another step
count is another flow, not a pair, but the estimator allows for any covariance over shared k.

For every step count n other than the reference (:data:`REFERENCE_STEPS`, the wake ensemble's),

    change = mean_k(C_L at n steps) / mean_k(C_L at the reference) - 1

over the members complete (and not diverged) in every arm, with its standard error by the delta
method (:func:`.hover_wake_ensemble._ratio_and_error`) and by batch means over 10 neighbouring k,
and the same for the drag coefficient (the force opposing the stroke). Against the 3 % bar of the
wake-management question: "within the bar" if the 95 % interval (Student's t at members - 1) lies
inside +-3 %, "outside the bar" if wholly outside, else "undecided". It is not a check of the
report: the question it answers is whether the bar is finer than the model's own step error.

The delayed timing's study, declared on 2026-12-25 at 04:47 UTC before any run of it (two single
runs, phase offset 3e-4 rad, not members, had been made to price the arms: mean C_L 0.151 at 75
steps per cycle and 0.495 at 300, 17 s and 106 s; the 150-step ensemble mean is 0.278): arms of 75,
150 and 300 steps per cycle, members k = 0, 1, ... run in order of k, 2 workers. One look, at the
clock stop of 07:00 UTC on 2026-12-25, over the members complete in all three arms then, whatever
their number (about 90 expected), with the verdicts above for 300 and for 75 against 150 steps. Read
beside it, not part of the look: the 150-step arm against the 714 stored unmanaged runs of the wake
ensemble (another phase ladder, the same setup), a check that the fresh arm samples the same flow.
How the outcome will be read, written at 05:30 UTC before any result was seen: "outside the bar"
for 300 against 150 steps means that the delayed timing's 20-cycle mean force at the wake
ensemble's step carries a step error larger than the 3 % bar on merging, so that bar tests the
merge against one discretisation, not against the flow the model converges to; it stays issue 3's
bar as written, and the finding goes to the issue's owner. "Within the bar" means the step is fine
enough for the bar to be read as accuracy. "Undecided" bounds the step error by its interval. The
75-step arm is read the same way, as the error of a step twice as coarse.

The look (07:00 UTC; 68 members, k = 0-67, complete in all three arms, none diverged; a run took 30 /
62 / 141 s at 75 / 150 / 300 steps with 2 workers): mean C_L 0.2592 +- 0.0070, 0.2666 +- 0.0095,
0.3011 +- 0.0098 and drag coefficient 1.9706, 1.9692, 1.9551 (+- 0.014-0.015). 300 against 150 steps:
lift +12.93 % +- 6.26 % (95 % +0.43 .. +25.4 %; batch means +-4.92 %), undecided; drag -0.72 % +-
1.10 %, within the bar. 75 against 150: lift -2.78 % +- 4.09 % (batch +-2.64 %), undecided; drag
+0.07 % +- 1.06 %, within the bar. Read as declared: the step error of the delayed 20-cycle mean lift
at 150 steps per cycle is not resolved, but its interval lies above 0 and reaches 25 %, so the 3 %
bar on merging is finer than the lift's own step error may be; the drag is converged to the bar. Per
cycle (figure), the 150-step arm has a dip in cycle 3 (C_L 0.111 +- 0.036, 1 SE) that neither 75
(0.276 +- 0.026) nor 300 steps (0.344 +- 0.034) show; its members scatter in that cycle by an SD of
0.29 (0.22 at 75 steps, 0.28 at 300), so the dip is a shift of the ensemble, not a trajectory they
share (first written at the look as "its members alike", read off the figure's SE bands; corrected
on 2026-12-25 from the records). The check beside it: the 150-step arm against the 714 stored runs, lift -3.99 %
+- 3.56 %, drag +1.82 % +- 0.81 % (no pairs; the drag's 2.2 SE is not explained here).

The symmetric timing's study, declared on 2026-12-25 at 07:36 UTC before any run of it (no pricing
run; the wake ensemble's 85 stored unmanaged symmetric runs scatter by 3.9 % of their mean C_L of
0.88, the delayed ones by 26 %, the advanced ones by 8.4 %, so the symmetric timing resolves a step
change best; expected, from the delayed study's costs and the stored runs' vortex counts, about 35
members): the same design, arms of 75, 150 and 300 steps per cycle, members k = 0, 1, ... in order of
k, the dearest run first, 2 workers. One look, at the clock stop of 09:50 UTC on 2026-12-25, over
the members complete in all three arms then, with the same verdicts for 300 and for 75 against 150
steps, lift and drag separately. Beside it, not part of the look: the 150-step arm against the 85
stored unmanaged symmetric runs. How the outcome will be read, written now: for 300 against 150
steps, "within the bar" on lift and drag means that the symmetric timing's 20-cycle mean force at
the wake ensemble's step is converged to the 3 % of the merge bar, so its pass of that bar reads as
accuracy, and the delayed timing's step error is a property of its small mean lift (C_L about 0.28),
not of the hover at 150 steps per cycle; "outside the bar" means the step error exceeds the merge bar at the
timing whose merge passes as well, so the bar at 150 steps tests every timing's merge against one
discretisation; "undecided" bounds the step error by its interval. The 75-step arm is read as
before, as the error of a step twice as coarse.

The look (runs stopped at 09:49:57 UTC, a few seconds before the declared stop; 62 members, k = 0-61,
complete in all three arms, none diverged; a run took 34 / 65 / 129 s at 75 / 150 / 300 steps, the
median, with 2 workers): mean C_L 0.8959 +- 0.0045, 0.8955 +- 0.0056, 0.8983 +- 0.0048 and drag
coefficient 1.2828 +- 0.0066, 1.2671 +- 0.0081, 1.2932 +- 0.0068 at 75 / 150 / 300 steps. 300
against 150 steps: lift +0.31 % +- 0.77 % (95 % -1.22 .. +1.85 %; batch means +-0.60 %), within the
bar; drag +2.06 % +- 0.80 % (95 % +0.46 .. +3.66 %), undecided. 75 against 150: lift +0.05 % +- 0.67
%, drag +1.24 % +- 0.69 %, both within the bar. Read as declared: the symmetric timing's 20-cycle
mean lift at the wake ensemble's step is converged to the 3 % bar, so its merge verdict on lift reads
as accuracy; its drag's step error is bounded by +0.5 .. +3.7 %, not resolved against the bar, and
lies above 0. Beside it, the 150-step arm against the 85 stored symmetric runs: lift +1.59 % +- 0.76
%, drag +1.41 % +- 0.78 % (no pairs). Read after the look, without SEs: the per-cycle means (figure)
differ most in cycles 2-5 (C_L 0.852 / 0.941 / 0.989 at 75 / 150 / 300 steps, drag 1.246 / 1.361 /
1.435), rising with the steps, and less, in the other order, over cycles 6-20 (C_L 0.908 / 0.883 /
0.874, drag 1.293 / 1.242 / 1.255), so the agreement of the 20-cycle mean lift is partly a cancellation
of the two; the first cycle's members scatter by an SD of only 0.0013 in C_L.

The mean force vector of each arm, (mean drag, mean lift) in the stroke frame, against the 150-step
arm's (``ArmChange.force``, :func:`.mean_force_change.force_change`; computed on 2026-12-25 from the
shipped records, after both looks): delayed, 300 steps (-0.71 %, +1.73 %) of |F|, |delta| 1.87 %,
95 % ellipse 0.65 .. 4.05 % (undecided), 75 steps |delta| 0.38 % (0 .. 2.88 %); symmetric, 300 steps
(+1.68 %, +0.18 %), |delta| 1.69 %, ellipse 0.68 .. 3.58 % (undecided), 75 steps 1.02 % (0.42 ..
2.65 %).

Runs are written one JSON line each as they finish (the file carries the timing and cycles; every
record its step count, member k, its phase offset in rad and the model's fingerprint,
:func:`.hover_wake_ensemble.model_fingerprint`), so an interrupted study resumes; records with another
fingerprint or another phase offset for their k are ignored (the records of the first study, run
before the offset was stored, lack it: they ran on the 1e-6 rad ladder). Of two records of one run
the later wins (under one fingerprint they are the same run). Members shipped in
:data:`.hover_wake_ensemble.DATA_DIR` are read as well. A run that diverged, or a stored value that
is not finite, leaves its member out of every arm (counted as ``diverged``).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np

from . import hover_wake_ensemble as hwe
from .mean_force_change import ForceChange

PHASE_STEP = 1e-6
_FIRST_LADDER = 1e-6  # the phase step of records that do not store their phase offset
REFERENCE_STEPS = 150
DEFAULT_STEPS = (75, 150, 300)
BAR = hwe.BAR


def study_path(out_dir: str | Path, timing: str, cycles: int) -> Path:
    """The JSON-lines file of one timing's study."""
    return Path(out_dir) / f"hover_step_convergence_{timing}_{cycles}cycles.jsonl"


def run_one(timing: str, k: int, cycles: int, steps_per_cycle: int) -> dict:
    """One unmanaged run of member k (rotation phase moved by k * PHASE_STEP rad) at
    ``steps_per_cycle``: a JSON-ready dict with k, steps_per_cycle, "unmanaged" ([mean C_L, max |C_L|,
    mean drag coefficient, max vortex count] over cycles 2 to ``cycles``, or None with the message
    under "unmanaged_error" if the run diverged), "unmanaged_cycles" (per-cycle means) and wall_s."""
    from ..sim import SimulationDiverged
    from .checks import _hover_wake_compute

    rec: dict = {"k": int(k), "steps_per_cycle": int(steps_per_cycle), "phase_offset": k * PHASE_STEP}
    t0 = time.perf_counter()
    try:
        _, cl, cd, counts, _ = _hover_wake_compute(timing, False, cycles, steps_per_cycle, k * PHASE_STEP)
        rec["unmanaged"], rec["unmanaged_cycles"] = hwe.run_summary(cl, cd, counts, cycles, steps_per_cycle)
    except SimulationDiverged as e:
        rec["unmanaged"] = None
        rec["unmanaged_error"] = str(e)
    rec["wall_s"] = time.perf_counter() - t0
    return rec


class _Job(NamedTuple):
    timing: str
    k: int
    cycles: int
    steps_per_cycle: int


def _job(job: _Job) -> dict:
    return run_one(*job)


def load_runs(out_dir: str | Path, timing: str, cycles: int, model: str,
              data_dirs: tuple[str | Path, ...] = (hwe.DATA_DIR,)) -> dict[tuple[int, int], dict]:
    """The stored runs of this model fingerprint and this phase ladder, keyed (steps_per_cycle, k); the
    out-dir's win over the data dirs' (read first), a later record over an earlier one."""
    runs: dict[tuple[int, int], dict] = {}
    for folder in hwe.store_dirs(out_dir, data_dirs):
        for rec in hwe.load_members(study_path(folder, timing, cycles)):
            if rec.get("model") != model or "steps_per_cycle" not in rec:
                continue
            k = int(rec["k"])
            if not math.isclose(rec.get("phase_offset", k * _FIRST_LADDER), k * PHASE_STEP, rel_tol=1e-12,
                                abs_tol=0.0):
                continue
            runs[(int(rec["steps_per_cycle"]), k)] = rec
    return runs


def _finite(rec: dict) -> bool:
    """A run that finished with finite mean lift and drag."""
    v = rec.get("unmanaged")
    return v is not None and math.isfinite(v[0]) and math.isfinite(v[2])


def complete_members(runs: dict[tuple[int, int], dict], steps: tuple[int, ...]) -> tuple[list[int], list[int]]:
    """(the members k with a finite run in every arm of ``steps``, in order; the members with a run
    that diverged or is not finite in any arm, whether or not their other arms are done)."""
    bad = sorted({k for (n, k), rec in runs.items() if n in steps and not _finite(rec)})
    have = set.intersection(*({k for (n, k) in runs if n == s} for s in steps))
    return sorted(have - set(bad)), bad


@dataclass
class ArmChange:
    """One step count against the reference over the common members: relative changes of the
    ensemble means of C_L and of the drag coefficient, their SEs (delta method; ``*_batch_se``: batch
    means over neighbouring k, nan below 2 blocks) and the verdicts against the bar; ``force``: the
    change of the mean force vector (drag, lift) in the stroke frame as a fraction of the reference
    arm's |F|, with its 95 % ellipse (:func:`.mean_force_change.force_change`; None below 3 members)."""

    steps_per_cycle: int
    lift: float
    lift_se: float
    lift_batch_se: float
    drag: float
    drag_se: float
    drag_batch_se: float
    lift_verdict: str
    drag_verdict: str
    force: ForceChange | None = None


@dataclass
class StudySummary:
    """The study over the members complete in every arm: ``members`` their number, ``diverged`` the
    members left out because a run of any arm diverged, per step count the ensemble means ``mean_lift`` /
    ``mean_drag`` and their SEs, ``max_vortices`` the largest count of any run, and ``changes``
    against the reference step count."""

    timing: str
    steps: tuple[int, ...]
    reference: int
    members: int
    diverged: int
    mean_lift: dict[int, float] = field(default_factory=dict)
    lift_se: dict[int, float] = field(default_factory=dict)
    mean_drag: dict[int, float] = field(default_factory=dict)
    drag_se: dict[int, float] = field(default_factory=dict)
    max_vortices: dict[int, int] = field(default_factory=dict)
    changes: list[ArmChange] = field(default_factory=list)
    ensemble: EnsembleCheck | None = None  # set by run_study: the reference arm against the wake ensemble


#: a verdict against the bar in the study's words ("undecided" stays)
BAR_WORDS = {"pass": "within the bar", "fail": "outside the bar"}


def _verdict(change: float, se: float, dof: float, bar: float) -> str:
    v = hwe.verdict(change, se, bar, dof)
    return BAR_WORDS.get(v, v)


def summarise_study(runs: dict[tuple[int, int], dict], timing: str, steps: tuple[int, ...] = DEFAULT_STEPS,
                    reference: int = REFERENCE_STEPS, bar: float = BAR) -> StudySummary:
    """The study's summary from stored runs keyed (steps_per_cycle, k), over every stored member
    complete in every arm; see the module docstring."""
    if reference not in steps:
        raise ValueError(f"the reference step count {reference} must be one of the steps {steps}")
    good, bad = complete_members(runs, steps)
    out = StudySummary(timing, tuple(steps), reference, len(good), len(bad))
    arms = {s: {k: runs[(s, k)]["unmanaged"] for k in good} for s in steps}
    for s in steps:
        lifts = np.array([v[0] for v in arms[s].values()])
        drags = np.array([v[2] for v in arms[s].values()])
        out.mean_lift[s] = float(lifts.mean()) if lifts.size else math.nan
        out.mean_drag[s] = float(drags.mean()) if drags.size else math.nan
        out.lift_se[s] = float(lifts.std(ddof=1) / math.sqrt(lifts.size)) if lifts.size > 1 else math.inf
        out.drag_se[s] = float(drags.std(ddof=1) / math.sqrt(drags.size)) if drags.size > 1 else math.inf
        out.max_vortices[s] = int(max((v[3] for v in arms[s].values()), default=0))
    dof = len(good) - 1
    for s in steps:
        if s == reference:
            continue
        res = []
        for col in (0, 2):
            m = {k: v[col] for k, v in arms[s].items()}
            u = {k: v[col] for k, v in arms[reference].items()}
            change, se, _, _ = hwe._ratio_and_error(m, u)
            res.append((change, se, hwe.batch_means_error(m, u)))
        (lc, ls, lb), (dc, ds, db) = res
        force = None
        if len(good) >= 3:
            force = hwe.runs_force_change(list(arms[s].values()), list(arms[reference].values()), bar)
        out.changes.append(ArmChange(s, lc, ls, lb, dc, ds, db, _verdict(lc, ls, dof, bar), _verdict(dc, ds, dof, bar),
                                     force))
    return out


@dataclass
class EnsembleCheck:
    """The study's reference arm against the wake ensemble's stored unmanaged runs of the same setup
    (another phase ladder, so no pairs): ``runs`` of the ensemble, the relative change of the study
    arm's mean C_L (``lift``) and drag coefficient (``drag``) over the ensemble's, with SEs."""

    runs: int
    lift: float
    lift_se: float
    drag: float
    drag_se: float


def against_wake_ensemble(runs: dict[tuple[int, int], dict], summary: StudySummary, cycles: int,
                          out_dir: str | Path, model: str,
                          data_dirs: tuple[str | Path, ...] = (hwe.DATA_DIR,)) -> EnsembleCheck:
    """The check beside the study (module docstring): its members complete in every arm at the
    reference step count against every finite unmanaged run of the wake ensemble stored for this
    timing, cycles and step count under ``model``."""
    good, _ = complete_members(runs, summary.steps)
    stored = hwe.stored_unmanaged(out_dir, summary.timing, cycles, summary.reference, model, data_dirs)
    ens = {k: v["unmanaged"] for k, v in stored.items() if _finite(v)}
    res = []
    for col in (0, 2):
        mine = {("study", k): runs[(summary.reference, k)]["unmanaged"][col] for k in good}
        theirs = {("ensemble", k): v[col] for k, v in ens.items()}  # distinct keys: no member is a pair
        change, se, _, _ = hwe._ratio_and_error(mine, theirs)
        res.append((change, se))
    return EnsembleCheck(len(ens), res[0][0], res[0][1], res[1][0], res[1][1])


def run_study(out_dir: str | Path, timing: str = "advanced", members: int = 50, cycles: int = 20,
              steps: tuple[int, ...] = DEFAULT_STEPS, workers: int = 1,
              progress: Callable[[str], None] | None = None,
              data_dirs: tuple[str | Path, ...] = (hwe.DATA_DIR,)) -> tuple[StudySummary, list[Path]]:
    """Run (or resume) members k = 0 .. members - 1 at every step count in ``steps`` (each member's
    runs one after another, the dearest first, so the arms stay level when the study is stopped),
    append each run to the study file in ``out_dir`` as it finishes, write the figure there and return
    the summary (with its check against the wake ensemble, ``ensemble``) and the paths. The summary is
    over every stored member complete in every arm, k >= ``members`` included (from an earlier,
    longer study).

    Raises:
        ValueError: for an unknown timing, members < 2, cycles < 2, a step count that is not an integer
            >= 8, fewer than two step counts, the reference step count (150) missing, or workers < 1.
    """
    from . import references as ref

    if timing not in ref.WANG_HOVER_PHASES:
        raise ValueError(f"timing = {timing!r}; allowed: {sorted(ref.WANG_HOVER_PHASES)}")
    for name, value, low in (("members", members, 2), ("cycles", cycles, 2), ("workers", workers, 1)):
        if int(value) != value or value < low:
            raise ValueError(f"{name} = {value!r} must be an integer >= {low}")
    if any(int(s) != s or s < 8 for s in steps):
        raise ValueError(f"steps = {tuple(steps)}: every step count per cycle must be an integer >= 8")
    steps = tuple(sorted({int(s) for s in steps}))
    if len(steps) < 2:
        raise ValueError(f"steps = {steps}: at least two step counts per cycle, to compare")
    if REFERENCE_STEPS not in steps:
        raise ValueError(f"steps = {steps} must include the reference, {REFERENCE_STEPS} steps per cycle")
    say = progress or (lambda msg: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = study_path(out, timing, cycles)
    model = hwe.model_fingerprint(timing)
    runs = load_runs(out, timing, cycles, model, data_dirs)
    if path.exists() and path.stat().st_size and not path.read_bytes().endswith(b"\n"):
        with path.open("a") as f:
            f.write("\n")  # end a line torn by an interrupted write
    jobs = [_Job(timing, k, int(cycles), s) for k in range(int(members)) for s in reversed(steps)
            if (s, k) not in runs]
    stored = sum(1 for (n, k) in runs if n in steps and k < members)
    say(f"hover step convergence ({timing}, {cycles} cycles, steps per cycle {', '.join(map(str, steps))}): "
        f"{stored} of its runs stored, {len(jobs)} to run on {workers} worker(s); at 20 cycles an unmanaged run "
        "takes about 15 s (75 steps), 45 s (150) and 100 s (300) of one core here")
    t0 = time.perf_counter()
    done = 0

    def finished(rec: dict) -> None:
        nonlocal done
        rec["model"] = model
        runs[(rec["steps_per_cycle"], rec["k"])] = rec
        with path.open("a") as f:
            f.write(json.dumps(rec) + "\n")
        done += 1
        s = summarise_study(runs, timing, steps)
        lifts = ", ".join(f"{n}: {s.mean_lift[n]:.4f}" if s.members else f"{n}: -" for n in steps)
        say(f"  {done}/{len(jobs)} k={rec['k']} at {rec['steps_per_cycle']} steps ({rec['wall_s']:.0f} s): "
            f"{s.members} members complete, mean C_L {lifts}; elapsed {time.perf_counter() - t0:.0f} s")

    if workers == 1 or len(jobs) <= 1:
        for job in jobs:
            finished(run_one(*job))
    elif jobs:
        from .._pool import run_spawned

        run_spawned(_job, jobs, workers, finished, initializer=hwe._init_worker)
    summary = summarise_study(runs, timing, steps)
    summary.ensemble = against_wake_ensemble(runs, summary, cycles, out, model, data_dirs)
    fig = plot_study(summary, runs, path.with_suffix(".png"))
    return summary, [path, fig]


def cycle_means(runs: dict[tuple[int, int], dict], steps_per_cycle: int,
                ks: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per cycle, the ensemble mean of C_L and of the drag coefficient over members ``ks`` (at least 2)
    at one step count, and their SEs (arrays over the cycles, the first included)."""
    if len(ks) < 2:
        raise ValueError(f"cycle means need at least 2 members, got {len(ks)}")
    lift = np.array([runs[(steps_per_cycle, k)]["unmanaged_cycles"]["lift"] for k in ks])
    drag = np.array([runs[(steps_per_cycle, k)]["unmanaged_cycles"]["drag"] for k in ks])
    n = len(ks)
    return (lift.mean(axis=0), lift.std(axis=0, ddof=1) / math.sqrt(n),
            drag.mean(axis=0), drag.std(axis=0, ddof=1) / math.sqrt(n))


def plot_study(summary: StudySummary, runs: dict[tuple[int, int], dict], png_path: Path) -> Path:
    """Per-cycle ensemble mean C_L and drag coefficient (+- 1 SE bands) of every step count, over the
    members complete in every arm."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ks, _ = complete_members(runs, summary.steps)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for s in summary.steps if len(ks) >= 2 else ():
        lm, ls, dm, ds = cycle_means(runs, s, ks)
        cyc = np.arange(1, lm.size + 1)
        for ax, mean, se, what in ((axes[0], lm, ls, summary.mean_lift[s]), (axes[1], dm, ds, summary.mean_drag[s])):
            line, = ax.plot(cyc, mean, marker="o", ms=3, label=f"{s} steps per cycle (cycles 2-{cyc[-1]}: {what:.3f})")
            ax.fill_between(cyc, mean - se, mean + se, color=line.get_color(), alpha=0.2)
    axes[0].set_ylabel("cycle-mean C_L (on U_max)")
    axes[1].set_ylabel("cycle-mean drag coefficient")
    for ax in axes:
        ax.set_xlabel("cycle")
        ax.grid(alpha=0.3)
        if len(ks) >= 2:
            ax.legend(fontsize=8)
        else:
            ax.text(0.5, 0.5, "fewer than 2 members complete in every arm", ha="center", transform=ax.transAxes)
    fig.suptitle(f"2-D hover ({summary.timing} rotation), unmanaged wake: time-step convergence over "
                 f"{summary.members} members (+-1 SE)")
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
    return png_path
