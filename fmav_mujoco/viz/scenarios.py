"""Recorded flights behind ``fmav record SCENARIO|TASK --out flight.rrd``.

Scenarios (the default FMAV unless ``vehicle`` says otherwise):

* ``flap``: the body clamped, the nominal wingbeat, either aero tier (default ``vortex``, the
  vortex tier's reliable regime): the wake forming around the wings.
* ``hover``: trim (body clamped), then closed-loop hover from a small disturbance (what ``fmav demo``
  flies), either tier (default ``quasi_steady``). The vortex tier flies from the quasi-steady trim
  (the vortex tier's own trim does not converge yet) and may still diverge in free flight: the
  recording keeps everything up to that point and the error is raised.
* a dm-control task name (``hover_still``, ``hover_still_ci``, ``fmav/hover_still``, ...), if the
  task suite loads: one episode with the suite's baseline controller (or random / zero actions), its
  reward terms and observations recorded along with the flight.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Callable

from .recorder import FlightRecorder, record_environment
from .rerun_log import check_writable

__all__ = ["SCENARIOS", "record_scenario", "task_names", "add_controller_series"]

SCENARIOS = {"flap": "clamped flapping of the nominal wingbeat (default tier: vortex)",
             "hover": "trim, then closed-loop hover from a disturbance (default tier: quasi_steady)"}


def _tasks_module():
    try:
        from fmav_mujoco import tasks  # the package maps tasks/ here when installed
    except ImportError:
        try:
            import tasks  # type: ignore[no-redef]  # a source checkout on sys.path
        except ImportError:
            return None
    return tasks if hasattr(tasks, "load") else None


def task_names() -> list[str]:
    """'domain/task' names of the dm-control suite ([] if it does not load)."""
    mod = _tasks_module()
    return [f"{d}/{t}" for d, t in getattr(mod, "ALL_TASKS", ())] if mod is not None else []


def _resolve_task(name: str):
    mod = _tasks_module()
    if mod is None:
        return None
    domain, _, task = name.rpartition("/")
    for d, t in getattr(mod, "ALL_TASKS", ()):
        if t == task and domain in ("", d):
            return mod, d, t
    return None


def record_scenario(name: str, out: str | Path, *, aero: str | None = None, wingbeats: float | None = None,
                    vehicle: str = "fmav", progress: Callable[[str], None] | None = None,
                    controller: str = "baseline", seed: int = 0, **recorder_kwargs) -> dict:
    """Fly scenario or task ``name`` and record it to ``out`` (checked first).

    wingbeats: flight length (default 3 for flap, 10 for hover, the task's own episode for tasks).
    controller, seed: for tasks, see :func:`record_task_episode`.
    recorder_kwargs: :class:`FlightRecorder` options (every, wake_every, wake_stride, section, ...).
    Returns a summary dict (path, steps, wall time, rows and wake frames written, file size in bytes).
    """
    out = check_writable(out)
    say = progress or (lambda s: None)
    if wingbeats is not None and not (math.isfinite(wingbeats) and wingbeats > 0):
        raise ValueError(f"wingbeats = {wingbeats!r} must be positive")
    if name in SCENARIOS:
        from ..vehicles import load

        spec = load(vehicle)
        description = f"Scenario `{name}`: {SCENARIOS[name]}."
        if name == "flap":
            from ..sim import Simulator

            aero = aero or "vortex"
            sim = Simulator(spec, aero=aero, clamp_body=True)
            n = int(round((wingbeats or 3) * sim.steps_per_wingbeat))
            say(f"recording {name}: {spec.name}, {aero} aerodynamics, {n} steps "
                f"({n / sim.steps_per_wingbeat:g} wingbeats) -> {out}")
            rec = FlightRecorder(sim, out, description=description, **recorder_kwargs)
            t0 = time.perf_counter()
            try:
                rec.record()
                report = max(1, n // 5)
                for i in range(n):
                    sim.step()
                    rec.record()
                    if (i + 1) % report == 0:
                        say(f"  wingbeat {sim.wingbeat:4d}  t = {sim.time:.4f} s  "
                            f"({time.perf_counter() - t0:.1f} s wall)")
            finally:
                rec.close()
            wall = time.perf_counter() - t0
            steps = n
        else:
            from ..hover import fly_hover

            aero = aero or "quasi_steady"
            wb = wingbeats or 10
            say(f"recording {name}: {spec.name}, {aero} aerodynamics, {wb:g} wingbeats -> {out}")
            t0 = time.perf_counter()
            trim_result = None
            if aero != "quasi_steady":
                # the vortex tier has no hover trim of its own yet: start from the quasi-steady trim and
                # let the hover controller take up the difference
                from ..control.trim import control_derivatives, trim

                say(f"trimming {spec.name} (quasi_steady, the starting wingbeat for the {aero} flight) ...")
                trim_result = trim(spec)
                control_derivatives(trim_result, spec)
            def factory(sim):
                return FlightRecorder(sim, out, description=description, **recorder_kwargs)

            res = fly_hover(spec, duration=wb / spec.default_kinematics.frequency, aero=aero, progress=say,
                            trim_result=trim_result, recorder_factory=factory)
            rec = res.recorder
            add_controller_series(rec, res.controller)
            rec.close()
            wall = time.perf_counter() - t0
            steps = int(round(res.sim.time / res.sim.dt))
    else:
        found = _resolve_task(name)
        if found is None:
            names = task_names()
            raise ValueError(f"unknown scenario or task {name!r}; scenarios: {sorted(SCENARIOS)}"
                             + (f"; tasks: {', '.join(names)}" if names else " (the task suite did not load)"))
        mod, domain, task = found
        t0 = time.perf_counter()
        rec, steps = record_task_episode(f"{domain}/{task}", out, controller=controller, seed=seed, aero=aero,
                                         wingbeats=wingbeats, progress=say, **recorder_kwargs)
        wall = time.perf_counter() - t0
    summary = {"path": out, "steps": steps, "wall_time": wall, "rows": rec.rows_written,
               "wake_frames": rec.wake_frames_written, "bytes": out.stat().st_size}
    say(f"wrote {out}: {summary['rows']} state rows, {summary['wake_frames']} wake frames, "
        f"{summary['bytes'] / 1e6:.2f} MB, {wall:.1f} s wall  (view: rerun {out})")
    return summary


def add_controller_series(rec: FlightRecorder, controller) -> None:
    """The hover controller's command channels (deg, one sample per update) as ``plots/controller/...``."""
    import numpy as np

    hist = np.asarray(getattr(controller, "history", []))
    if hist.ndim != 2 or not len(hist):
        return
    for i, n in enumerate(("thrust", "roll", "pitch")):
        rec.add_series(f"controller/{n}_deg", hist[:, 0], np.degrees(hist[:, 7 + i]))


def record_trim(trim_result, vehicle, path: str | Path, aero: str = "quasi_steady", wingbeats: int = 2,
                **recorder_kwargs) -> Path:
    """Fly ``wingbeats`` clamped wingbeats at a trim's kinematics and record them (``fmav trim --record``)."""
    from ..sim import Simulator

    path = check_writable(path)
    sim = Simulator(vehicle, aero=aero, kinematics=trim_result.kinematics.replace(), clamp_body=True)
    with FlightRecorder(sim, path, description="`fmav trim`: clamped wingbeats at the trim.", **recorder_kwargs) as rec:
        rec.record()
        rec.step(int(wingbeats * sim.steps_per_wingbeat))
    return path


def record_task_episode(name: str, path: str | Path, *, controller: str = "baseline", seed: int = 0,
                        aero: str | None = None, wingbeats: float | None = None,
                        progress: Callable[[str], None] | None = None, **recorder_kwargs):
    """Fly one episode of task ``name`` ("task" or "domain/task") and record it; returns (recorder, control steps).

    controller: "baseline" (the suite's sensor-fed controller, if it imports), "random" or "zero"
    (zero actions: the trim wingbeat). The episode runs to its end, or for ``wingbeats`` wingbeats.
    """
    path = check_writable(path)
    say = progress or (lambda s: None)
    found = _resolve_task(name)
    if found is None:
        raise ValueError(f"unknown task {name!r}; tasks: {', '.join(task_names()) or '(the task suite did not load)'}")
    mod, domain, task = found
    kwargs = {"random": seed}
    if aero:
        kwargs["aero"] = aero
    say(f"recording task {domain}/{task} ({controller} controller, seed {seed}) -> {path}")
    env = mod.load(domain, task, task_kwargs=kwargs)
    policy = None
    if controller in ("baseline", "random"):
        from ..control import baseline

        policy = baseline.BaselineController(env) if controller == "baseline" else baseline.RandomController(env, seed)
    elif controller != "zero":
        raise ValueError(f"controller = {controller!r}; available: baseline, random, zero")
    per_wingbeat = 1.0 / (env.control_timestep() * env.task.sim.kinematics.frequency)
    if wingbeats is not None:
        steps = int(math.ceil(wingbeats * per_wingbeat))
    else:
        limit = float(getattr(env, "_time_limit", math.inf))  # composer keeps the episode limit here
        steps = int(math.ceil(limit / env.control_timestep())) if math.isfinite(limit) else int(10 * per_wingbeat)
    recorder_kwargs.setdefault("description", f"Task `{domain}/{task}`, {controller} controller, seed {seed}.")
    rec = record_environment(env, path, steps, policy=policy, **recorder_kwargs)
    return rec, steps
