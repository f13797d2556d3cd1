"""Matplotlib figures of flights (PNG)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .flightlog import FlightLog  # noqa: E402

__all__ = ["plot_hover"]


def plot_hover(log: FlightLog, path: str | Path, setpoint_world=None, title: str | None = None) -> Path:
    """Altitude and horizontal position, attitude, and lift/weight (raw and wingbeat-averaged) vs time."""
    a = log.arrays()
    t = a["time"]
    sim = log.sim
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    sp = np.zeros(3) if setpoint_world is None else np.asarray(setpoint_world)
    for j, name in enumerate("xyz"):
        ax[0].plot(t, 100 * (a["body_pos"][:, j] - sp[j]), label=f"{name} - {name}_set")
    ax[0].axhline(100 * sim.vehicle.planform.length, color="grey", ls=":", lw=0.8, label="+/- wing length")
    ax[0].axhline(-100 * sim.vehicle.planform.length, color="grey", ls=":", lw=0.8)
    ax[0].set_ylabel("position error (cm)")
    ax[0].legend(loc="upper right", fontsize=8, ncol=4)
    for j, name in enumerate(("roll", "pitch", "yaw")):
        ax[1].plot(t, np.degrees(a["euler"][:, j]), label=name)
    ax[1].set_ylabel("attitude (deg)")
    ax[1].legend(loc="upper right", fontsize=8, ncol=3)
    lw = a["total_force"][:, 2] / sim.vehicle.weight
    ax[2].plot(t, lw, lw=0.5, color="0.6", label="instantaneous")
    spw = max(1, int(round(sim.steps_per_wingbeat / log.every)))
    if len(lw) >= spw:
        kernel = np.ones(spw) / spw
        ax[2].plot(t[spw - 1:], np.convolve(lw, kernel, mode="valid"), color="C3", label="wingbeat mean")
    ax[2].axhline(1.0, color="k", lw=0.8, ls="--")
    ax[2].set_ylabel("lift / weight")
    ax[2].set_xlabel("time (s)")
    ax[2].legend(loc="upper right", fontsize=8)
    fig.suptitle(title or f"{sim.vehicle.name}: closed-loop hover ({sim.aero.name} aerodynamics)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
