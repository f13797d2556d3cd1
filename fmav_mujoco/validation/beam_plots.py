"""``fmav validate beam``: lumped-beam frequency errors against the analytic cantilever, with the seed's
accuracy rule n > (2r - 1) pi / sqrt(eps) (eps in per cent), as a PNG."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..structure.beam import CANTILEVER_BETA_L, LumpedBeam, lumps_for_accuracy  # noqa: E402

__all__ = ["write_beam_validation"]


def write_beam_validation(out_dir: str | Path, progress: Callable[[str], None] | None = None) -> Path:
    out = Path(out_dir)
    if not out.is_dir():
        raise ValueError(f"output folder {out} does not exist")
    say = progress or (lambda s: None)
    ns = np.arange(5, 61)
    bend = np.zeros((ns.size, 5))
    tors = np.zeros((ns.size, 5))
    exact_b = np.array(CANTILEVER_BETA_L) ** 2
    exact_t = (2 * np.arange(1, 6) - 1) * math.pi / 2
    for i, n in enumerate(ns):
        beam = LumpedBeam(1.0, int(n), 1.0, 1.0, gj=1.0, ip=1.0)
        bend[i] = 100 * np.abs(beam.bending_modes().omega[:5] / exact_b - 1)
        tors[i] = 100 * np.abs(beam.torsion_modes().omega[:5] / exact_t - 1)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for r in range(5):
        ax[0].loglog(ns, bend[:, r], label=f"mode {r + 1}")
        ax[1].loglog(ns, tors[:, r], label=f"mode {r + 1}")
        rule = ((2 * (r + 1) - 1) * math.pi / ns) ** 2  # eps (%) at which n meets the rule
        ax[1].loglog(ns, rule, ":", color=f"C{r}", lw=0.8)
    for a, title in zip(ax, ("bending (Hermite, condensed, tributary mass)", "torsion (lumped chain)")):
        a.axvline(20, color="k", lw=0.8, ls="--")
        a.axhline(2.0, color="r", lw=0.8, ls="--")
        a.set(xlabel="lumps n", title=title)
        a.grid(True, which="both", alpha=0.3)
    ax[0].set_ylabel("|frequency error| (%)")
    ax[0].legend(fontsize=8)
    ax[1].text(6, 0.012, "dotted: the seed's rule, eps = ((2r-1) pi / n)^2 %", fontsize=8)
    i20 = int(np.flatnonzero(ns == 20)[0])
    fig.suptitle(f"Uniform cantilever: at n = 20 bending <= {bend[i20].max():.2f} %, torsion mode 5 "
                 f"{tors[i20, 4]:.2f} % (rule: n = {lumps_for_accuracy(5, 2.0)} for 5 modes at 2 %)")
    say(f"  beam n = 20: bending errors {np.round(bend[i20], 3).tolist()} %, "
        f"torsion {np.round(tors[i20], 3).tolist()} %")
    fig.tight_layout()
    path = out / "beam_frequencies.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
