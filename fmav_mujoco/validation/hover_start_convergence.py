"""Time-step convergence of the 2-D hover's first cycle (``fmav validate hover-start-convergence``).

The 20-cycle hover is chaotic, so its step error can only be measured over an ensemble
(:mod:`.hover_step_convergence`). Its first cycle, the start from rest, is hardly sensitive to the
rotation phase: moving it by 1e-6 rad moves the first cycle's mean C_L by at most 0.0024 at 150 and
0.0002 at 1200 steps per cycle (all three timings; measured 2026-12-25), small against the step
errors below; the delayed step study's members (phases up to 6.7e-5 rad apart) scatter by an SD of
0.009 in cycle 1 and of 0.07-0.29 from cycle 2 on. So one run per step count measures the discretisation error
of the plate's own shedding and of its first meeting with the vortices of the first half-stroke,
in about 2 minutes of one core for the default steps (an 1800-step run is the dearest, 15-20 s here).

For each timing and step count this runs cycle 1 of the unmanaged hover (the wake ensemble's setup:
Wang, Birch & Dickinson 2004 kinematics at 1 Hz, coefficients on U_max = pi f A0 and the chord, per
unit span; C_L is the force along +Y of the section's inertial frame, the hover's vertical, and the
drag the force opposing the stroke, -F_X sign(X_dot)) and reports the cycle-mean C_L and drag coefficient,
and the lift and drag histories averaged over 150 equal bins of the cycle (every step count is a
multiple of 150, so the bins hold whole steps), compared by the RMS of their difference relative to
the RMS of the finer run's history (the measure of issue 3's convergence acceptance).

Which scheme a run uses matters: the section's forward-Euler steps grow every vortex orbit, a
spreading proportional to the step, until the step falls below the orbit lag tau (0.01 c / u_ref,
:class:`~fmav_mujoco.aero.vortex2d.VortexSection`), where the lag holds the spreading at its value for
a step of tau and the results can converge. On the hover u_max dt < tau from 880 steps per cycle on,
so the default steps (:data:`DEFAULT_STEPS`) straddle the switch: 150-600 are the seed's forward
Euler, 900-1800 the lagged scheme.

Measured on 2026-12-25 (``fmav validate hover-start-convergence``; cycle 1, phase offset 0):

=========  =====================================  =====================================
timing     cycle-mean C_L at 150, 300, 600 |      drag coefficient at 150, 300, 600 |
           900, 1200, 1800 steps per cycle        900, 1200, 1800 steps per cycle
=========  =====================================  =====================================
advanced   1.294, 1.332, 1.360 | 1.381, 1.376,    1.695, 1.660, 1.578 | 1.575, 1.587,
           1.372                                  1.607
symmetric  0.923, 0.940, 0.940 | 0.945, 0.945,    1.273, 1.291, 1.286 | 1.290, 1.293,
           0.923                                  1.275
delayed    -0.007, -0.079, -0.141 | -0.155,       1.831, 1.771, 1.685 | 1.632, 1.625,
           -0.155, -0.153                         1.611
=========  =====================================  =====================================

RMS history change (lift / drag): 150 against 1800 steps 11.8 / 13.8 % (advanced), 7.2 / 12.8 %
(symmetric), 28.8 / 19.5 % (delayed); each doubling in the Euler regime 4-16 % / 6-10 %; 900
against 1200 steps 2.5 / 3.1 %, 1.4 / 1.5 %, 1.7 / 1.9 %; 1200 against 1800 steps 3.3 / 3.4 %,
4.6 / 4.3 %, 1.8 / 1.9 %.

In the Euler regime each doubling of the steps moves the delayed cycle means about as much as the one
before (C_L by -0.072, then -0.062; drag by -3.3 %, then -4.9 %): the error does not shrink there.
In the lagged regime the cycle means agree between 900 and 1200 steps to 0.3 % (advanced), 0.03 %
(symmetric) and 0.0002 in C_L (delayed), the drag to 0.8, 0.2 and 0.4 %; but from 1200 to 1800 steps
the symmetric cycle-mean lift falls by 2.3 % and the advanced drag rises by 1.2 %, and the histories
change by 1.8-4.6 % RMS, no less than from 900 to 1200: below the lag the first cycle is converged to
about 2-5 % RMS in its histories and 0-2.3 % in its means, no better (the close 900 / 1200 agreement
is partly chance). Against the 1200- and the 1800-step run, the wake ensemble's 150 steps per cycle
carry a first-cycle error of -6.0 / -5.7 % (advanced) and -2.2 / +0.0 % (symmetric) in lift, +0.148 /
+0.146 in C_L for the delayed timing (whose first-cycle mean lift is -0.155), and +6.8 / +5.5 %,
-1.5 / -0.2 % and +12.7 / +13.7 % in drag: larger than the 3 % bar of the wake-management question
for the advanced and delayed timings, within the lagged runs' own spread for the symmetric one. The
delayed error sits in the second half-stroke (figure: after the first reversal the 150-step lift
rises to 1.29 against 0.94-0.96 at 900-1800 steps), where the plate meets the vortices of the first.
The first cycle is the start from rest; the error that re-meeting an old wake adds later only an
ensemble measures.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from . import references as ref

DEFAULT_STEPS = (150, 300, 600, 900, 1200, 1800)
TIMINGS = tuple(ref.WANG_HOVER_PHASES)  # advanced, symmetric, delayed
BINS = 150


@dataclass
class StartConvergence:
    """Cycle 1 of one timing at several step counts: per step count the cycle-mean C_L (``mean_lift``)
    and drag coefficient (``mean_drag``), their histories over :data:`BINS` equal bins of the cycle
    (``lift_bins``, ``drag_bins``), whether the run used the lagged Euler scheme (``lagged``: dt below
    the section's orbit lag), the vortex count at the end and the wall time (s)."""

    timing: str
    steps: tuple[int, ...]
    mean_lift: dict[int, float] = field(default_factory=dict)
    mean_drag: dict[int, float] = field(default_factory=dict)
    lift_bins: dict[int, np.ndarray] = field(default_factory=dict)
    drag_bins: dict[int, np.ndarray] = field(default_factory=dict)
    lagged: dict[int, bool] = field(default_factory=dict)
    vortices: dict[int, int] = field(default_factory=dict)
    wall_s: dict[int, float] = field(default_factory=dict)

    def rms_change(self, coarse: int, fine: int, what: str = "lift") -> float:
        """RMS of the binned history at ``coarse`` steps minus that at ``fine``, relative to the RMS of
        the history at ``fine`` (``what``: "lift" or "drag")."""
        if what not in ("lift", "drag"):
            raise ValueError(f"what = {what!r}; allowed: 'lift', 'drag'")
        from .checks import _rms_change

        bins = self.lift_bins if what == "lift" else self.drag_bins
        return _rms_change(bins[coarse], bins[fine])


def _check_timings(timings: tuple[str, ...]) -> None:
    if not timings or any(t not in ref.WANG_HOVER_PHASES for t in timings):
        raise ValueError(f"timings = {tuple(timings)!r}; at least one of {sorted(ref.WANG_HOVER_PHASES)}")


def _check_steps(steps: tuple[int, ...]) -> tuple[int, ...]:
    """The distinct step counts, sorted; at least two, each a whole multiple of BINS."""
    bad = any(not (isinstance(s, (int, float)) and math.isfinite(s)) or int(s) != s or s < BINS or int(s) % BINS
              for s in steps)
    if bad or len({int(s) for s in steps}) < 2:
        raise ValueError(f"steps = {tuple(steps)}: at least two distinct step counts per cycle, each a multiple of "
                         f"{BINS} (the history bins hold whole steps)")
    return tuple(sorted({int(s) for s in steps}))


def run_timing(timing: str, steps: tuple[int, ...] = DEFAULT_STEPS, phase_offset: float = 0.0,
               progress: Callable[[str], None] | None = None) -> StartConvergence:
    """Cycle 1 of the unmanaged hover of ``timing`` at every step count in ``steps`` (each a multiple of
    :data:`BINS`), the rotation phase moved by ``phase_offset`` rad.

    Raises:
        ValueError: for an unknown timing or bad step counts.
    """
    from .checks import _hover_wake_compute

    _check_timings((timing,))
    steps = _check_steps(steps)
    say = progress or (lambda msg: None)
    out = StartConvergence(timing, steps)
    for n in steps:
        t0 = time.perf_counter()
        sec, cl, cd, counts, _ = _hover_wake_compute(timing, False, 1, n, phase_offset)
        out.mean_lift[n] = float(cl[:n].mean())
        out.mean_drag[n] = float(cd[:n].mean())
        out.lift_bins[n] = cl[:n].reshape(BINS, -1).mean(axis=1)
        out.drag_bins[n] = cd[:n].reshape(BINS, -1).mean(axis=1)
        out.lagged[n] = sec.lagged
        out.vortices[n] = int(counts[-1])
        out.wall_s[n] = time.perf_counter() - t0
        say(f"  {timing}, {n} steps per cycle ({'lagged' if out.lagged[n] else 'Euler'} regime): cycle-mean C_L "
            f"{out.mean_lift[n]:+.4f}, drag coefficient {out.mean_drag[n]:.4f}, {out.vortices[n]} vortices, "
            f"{out.wall_s[n]:.1f} s")
    return out


def run_start_convergence(out_dir: str | Path, timings: tuple[str, ...] = TIMINGS,
                          steps: tuple[int, ...] = DEFAULT_STEPS,
                          progress: Callable[[str], None] | None = None) -> tuple[list[StartConvergence], Path]:
    """Every timing in ``timings`` at every step count, and the figure (``hover_start_convergence.png``
    in ``out_dir``). About 2 minutes of one core for the defaults (the 1800-step runs are the dearest).

    Raises:
        ValueError: for no or an unknown timing, or bad step counts (before anything runs).
    """
    _check_timings(timings)
    steps = _check_steps(steps)
    say = progress or (lambda msg: None)
    say(f"hover start convergence: cycle 1 of the {', '.join(timings)} timings at {', '.join(map(str, steps))} "
        "steps per cycle, one unmanaged run each (about 2 min of one core for the defaults)")
    results = [run_timing(t, steps, progress=say) for t in timings]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return results, plot_start_convergence(results, out / "hover_start_convergence.png")


def plot_start_convergence(results: list[StartConvergence], png_path: Path) -> Path:
    """Binned lift and drag histories of cycle 1, one column per timing, one line per step count
    (dashed: the Euler regime, solid: the lagged one)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(results), figsize=(4.5 * len(results), 6.5), squeeze=False)
    phase = (np.arange(BINS) + 0.5) / BINS
    for col, res in enumerate(results):
        for n in res.steps:
            style = "-" if res.lagged[n] else "--"
            axes[0, col].plot(phase, res.lift_bins[n], style, lw=1.2,
                              label=f"{n} ({res.mean_lift[n]:+.3f} / {res.mean_drag[n]:.3f})")
            axes[1, col].plot(phase, res.drag_bins[n], style, lw=1.2)
        axes[0, col].set_title(f"{res.timing} rotation")
        axes[0, col].legend(fontsize=7, title="steps per cycle (mean C_L / drag)", title_fontsize=7)
        axes[1, col].set_xlabel("time in cycle 1 (t f)")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("C_L (on U_max)")
    axes[1, 0].set_ylabel("drag coefficient")
    fig.suptitle("2-D hover, first cycle from rest, unmanaged: time-step convergence "
                 "(dashed: forward Euler, solid: lagged Euler below the orbit lag)")
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
    return png_path


def table_rows(res: StartConvergence) -> list[tuple[str, str]]:
    """Printable rows of one timing: cycle means per step count, then each step count's RMS history
    change against the next finer one, and the coarsest against the finest."""
    rows = [(f"{res.timing}, {n} steps ({'lagged' if res.lagged[n] else 'Euler'})",
             f"C_L {res.mean_lift[n]:+.4f}, drag {res.mean_drag[n]:.4f}, {res.vortices[n]} vortices")
            for n in res.steps]
    pairs = list(zip(res.steps[:-1], res.steps[1:]))
    if (res.steps[0], res.steps[-1]) not in pairs:
        pairs.append((res.steps[0], res.steps[-1]))
    for a, b in pairs:
        lift, drag = res.rms_change(a, b, "lift"), res.rms_change(a, b, "drag")
        rows.append((f"{res.timing}, {a} vs {b} steps: RMS history change",
                     f"lift {100 * lift:.1f} %, drag {100 * drag:.1f} %" if math.isfinite(lift + drag) else "-"))
    return rows
