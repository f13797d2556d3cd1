"""``fmav plot section-wake``: one strip's vortices over a wingbeat as a PNG sequence and/or a GIF (seed Figure 4).

The default FMAV flaps with its body clamped under the vortex tier; after ``warmup`` wingbeats, one
wingbeat is drawn in ``frames`` frames. Axes: the strip's section plane, X along the stroke arc
(direction of increasing stroke angle), Z the in-plane perpendicular (the stroke-plane normal),
shown in chords, origin at the plate's mid-chord, so the plate stays centred while it pitches and
the wake streams away. Each
free vortex is a dot coloured by its circulation (diverging, symmetric about zero, clipped at
+-``gamma_ref`` m^2/s; counter-clockwise in the section plane positive), its area proportional to
|Gamma|; leading-edge vortices are circles, trailing-edge vortices squares.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import TwoSlopeNorm  # noqa: E402

from ..sim import Simulator  # noqa: E402
from .recorder import section_rotation  # noqa: E402

__all__ = ["section_frames", "write_section_wake"]


def section_frames(sim: Simulator, side: str, strip: int, frames: int, wingbeats: float = 1.0,
                   on_step: Callable[[Simulator], None] | None = None) -> list[dict]:
    """Step ``sim`` over ``wingbeats`` wingbeats and sample one section ``frames`` times (evenly in steps).

    Each sample: ``time`` s, ``phase`` (wingbeat cycles), ``z`` (n,) complex positions (m; X along the
    stroke arc + i Z, about the plate's mid-chord, see :func:`~fmav_mujoco.viz.recorder.section_rotation`),
    ``gamma`` (n,) m^2/s, ``edge`` (n,) 0 = trailing, 1 = leading, ``theta`` the chord's angle from X (rad).
    on_step(sim) runs after every physics step.
    """
    if side not in sim.sides:
        raise ValueError(f"side {side!r}; the vehicle has {sim.sides}")
    if not (0 <= strip < sim.strips.n):
        raise ValueError(f"strip {strip!r} must lie in [0, {sim.strips.n - 1}]")
    if not hasattr(sim.aero, "section_vortices"):
        raise ValueError(f"the {sim.aero.name} aero tier has no vortex sections; use aero='vortex'")
    w = sim.sides.index(side)
    n = int(round(wingbeats * sim.steps_per_wingbeat))
    frames = max(1, min(int(frames), n))
    at = set(np.linspace(n / frames, n, frames).round().astype(int).tolist())
    out = []
    for i in range(1, n + 1):
        sim.step()
        if on_step is not None:
            on_step(sim)
        if i in at:
            zh, gam, edge = sim.aero.section_vortices(w, strip)
            rot = section_rotation(sim, w, strip)
            out.append({"time": sim.time, "phase": sim.phase, "z": zh * rot, "gamma": gam, "edge": edge,
                        "theta": math.atan2(rot.imag, rot.real)})
    return out


def write_section_wake(out_dir: str | Path, *, vehicle: str = "fmav", side: str = "left", strip: int | None = None,
                       warmup: float = 1.0, frames: int = 24, png: bool = True, gif: bool = True,
                       gamma_ref: float | None = None, extent_chords: float = 6.0, fps: float = 8.0,
                       record: str | Path | None = None, progress: Callable[[str], None] | None = None) -> dict:
    """Fly the clamped FMAV (vortex tier) and draw one strip's section over a wingbeat.

    strip: index (default the strip nearest 0.7 R). warmup: wingbeats flown before the drawn one.
    Writes ``section_wake_NNN.png`` (png) and ``section_wake.gif`` (gif) into out_dir; record: also
    write a rerun recording of the whole flight there (checked before flying). Returns
    {"pngs": [...], "gif": path or None, "frames": n, "strip": i, "gamma_ref": value}.
    """
    out = Path(out_dir)
    if not out.is_dir():
        raise ValueError(f"output folder {out} does not exist")
    if not (png or gif):
        raise ValueError("nothing to write: both png and gif are off")
    from .rerun_log import check_writable

    targets = [check_writable(out / "section_wake.gif")] if gif else []
    if png:
        targets.append(check_writable(out / "section_wake_000.png"))
    recorder = None
    say = progress or (lambda s: None)
    sim = Simulator(vehicle, aero="vortex", clamp_body=True)
    if strip is None:
        strip = int(np.argmin(np.abs(sim.strips.radius - 0.7 * sim.vehicle.planform.length)))
    if record is not None:
        from .recorder import FlightRecorder

        recorder = FlightRecorder(sim, record, section=(side, int(strip)))
        recorder.record()
    hook = recorder.record if recorder is not None else None
    try:
        n_warm = int(round(warmup * sim.steps_per_wingbeat))
        say(f"section wake: {sim.vehicle.name}, wing_{side} strip {strip} "
            f"(r = {1e3 * sim.strips.radius[strip]:.1f} mm, "
            f"c = {1e3 * sim.strips.chord[strip]:.1f} mm), {warmup:g} wingbeat(s) warm-up, then {frames} frames")
        for _ in range(n_warm):
            sim.step()
            if hook:
                hook()
        shots = section_frames(sim, side, int(strip), frames, on_step=(lambda s: hook()) if hook else None)
    finally:
        if recorder is not None:
            recorder.close()
    c = float(sim.strips.chord[strip])
    if gamma_ref is None:
        allg = np.concatenate([s["gamma"] for s in shots]) if shots else np.zeros(1)
        gamma_ref = float(np.percentile(np.abs(allg), 95)) if allg.size and np.any(allg) else 1.0
    norm = TwoSlopeNorm(vcenter=0.0, vmin=-gamma_ref, vmax=gamma_ref)
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    pngs: list[Path] = []
    images = []
    for k, shot in enumerate(shots):
        ax.clear()
        z = shot["z"] / c
        g = shot["gamma"]
        size = 4.0 + 60.0 * np.minimum(np.abs(g) / gamma_ref, 1.0)
        for e, marker, label in ((1, "o", "leading-edge vortices"), (0, "s", "trailing-edge vortices")):
            sel = shot["edge"] == e
            sc = ax.scatter(z.real[sel], z.imag[sel], c=g[sel], s=size[sel], cmap="RdBu_r", norm=norm, marker=marker,
                            linewidths=0, label=label)
        half = 0.5 * complex(math.cos(shot["theta"]), math.sin(shot["theta"]))
        ax.plot([-half.real, half.real], [-half.imag, half.imag], color="k", lw=3, solid_capstyle="round",
                label="plate")
        ax.set_xlim(-extent_chords, extent_chords)
        ax.set_ylim(-0.75 * extent_chords, 0.75 * extent_chords)
        ax.set_aspect("equal")
        ax.set_xlabel("X / c (along the stroke arc)")
        ax.set_ylabel("Z / c (stroke-plane normal)")
        ax.set_title(f"wing_{side} strip {strip}: wingbeat phase {shot['phase'] % 1.0:.2f}, "
                     f"t = {1e3 * shot['time']:.1f} ms, "
                     f"{len(g)} vortices", fontsize=9)
        ax.legend(loc="upper right", fontsize=7)
        if k == 0:
            cb = fig.colorbar(sc, ax=ax, shrink=0.8)
            cb.set_label("circulation Gamma (m^2/s, counter-clockwise +)")
        fig.canvas.draw()
        if png:
            p = out / f"section_wake_{k:03d}.png"
            fig.savefig(p, dpi=90)
            pngs.append(p)
        if gif:
            images.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    gif_path = None
    if gif and images:
        from PIL import Image

        gif_path = out / "section_wake.gif"
        pil = [Image.fromarray(im) for im in images]
        pil[0].save(gif_path, save_all=True, append_images=pil[1:], duration=int(1000 / fps), loop=0)
    say(f"wrote {len(pngs)} PNG(s)" + (f" and {gif_path}" if gif_path else "") + f" (gamma_ref {gamma_ref:.3g} m^2/s)")
    return {"pngs": pngs, "gif": gif_path, "frames": len(shots), "strip": int(strip), "gamma_ref": gamma_ref,
            "record": recorder.path if recorder is not None else None}
