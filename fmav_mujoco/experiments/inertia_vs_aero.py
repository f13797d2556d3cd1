"""``fmav experiment inertia-vs-aero``: the seed's Figure 6 -- which load bends the wing, inertia or air?

The hoverfly-like preset flaps with its body clamped and flexible wings (predictive mode: the beam
model computes the deflection). Per step, for the left wing and summed over its lumps along the wing
normal: F1 (the applied, rigid-body inertial load), F2 = m (w'' - (p^2 + q^2) w) (the elastic
response) and A (the aerodynamic load), with the progressive RMS F_rms(t) = sqrt((1/t) int |F|^2).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..sim import Simulator  # noqa: E402
from ..vehicles import load  # noqa: E402

__all__ = ["run_inertia_vs_aero", "progressive_rms"]


def progressive_rms(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    """F_rms(t) = sqrt((1/t) int_0^t |F|^2 dtau) by the rectangle rule on uniform steps."""
    dt = np.diff(np.concatenate([[0.0], t]))
    return np.sqrt(np.cumsum(f**2 * dt) / t)


def run_inertia_vs_aero(out_dir: str | Path, vehicle: str = "hoverfly", wingbeats: int = 2,
                        progress: Callable[[str], None] | None = None, record: str | Path | None = None) -> dict:
    """Fly the clamped flexible-wing vehicle and plot F1, F2, A; record: also write a rerun recording
    (F1/F2/A under ``plots/structure``; the path is checked before flying)."""
    out = Path(out_dir)
    if not out.is_dir():
        raise ValueError(f"output folder {out} does not exist")
    if record is not None:
        from ..viz.rerun_log import check_writable

        check_writable(record)
    say = progress or (lambda s: None)
    sim = Simulator(load(vehicle), clamp_body=True, structure="flexible")
    n = sim.steps_per_wingbeat * wingbeats
    t = np.zeros(n)
    split = np.zeros((n, 3))
    rec = None
    if record is not None:
        from ..viz.recorder import FlightRecorder

        rec = FlightRecorder(sim, record, description="`fmav experiment inertia-vs-aero` (seed Figure 6).")
        rec.record()
    try:
        for i in range(n):
            sim.step()
            t[i] = sim.time
            split[i] = sim.structure.split[0]
            if rec is not None:
                rec.record()
    finally:
        if rec is not None:
            rec.close()
    rms = np.column_stack([progressive_rms(t, split[:, k]) for k in range(3)])
    ratio = rms[-1, 0] / rms[-1, 2]
    cycles = t * sim.kinematics.frequency
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for k, name in enumerate(("F1 (applied, inertial)", "F2 (elastic response)", "A (aerodynamic)")):
        ax[0].plot(cycles, 1e3 * split[:, k], label=name)
        ax[1].plot(cycles, 1e3 * rms[:, k], label=name)
    ax[0].set(xlabel="wingbeats", ylabel="force normal to the wing (mN)", title="instantaneous (left wing, summed)")
    ax[1].set(xlabel="wingbeats", ylabel="progressive RMS (mN)",
              title=f"F1_rms / A_rms = {ratio:.2f} after {wingbeats} wingbeats")
    for a in ax:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    fig.suptitle(f"{sim.vehicle.name}: inertial versus aerodynamic bending loads (seed Fig. 6), "
                 f"{sim.kinematics.frequency:g} Hz, tip deflection "
                 f"{1e3 * np.abs(sim.structure.tip_deflection()).max():.2f} mm")
    fig.tight_layout()
    path = out / "inertia_vs_aero.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    say(f"  F1_rms = {1e3 * rms[-1, 0]:.3f} mN, F2_rms = {1e3 * rms[-1, 1]:.3f} mN, A_rms = {1e3 * rms[-1, 2]:.3f} mN, "
        f"F1_rms/A_rms = {ratio:.3f}")
    return {"path": path, "ratio": float(ratio), "rms": rms[-1], "t": t, "split": split,
            "record": None if rec is None else rec.path}
