"""Parametric sweeps: a grid over kinematic parameters, one clamped-body run per point, resumable.

Each point flies the vehicle clamped (body held upright at its hover pose) with the base wingbeat
(the hover trim's, or the vehicle's nominal one) changed by the point's parameter values, settles
``settle`` wingbeats, then averages ``wingbeats`` wingbeats:

* ``mean_lift`` (N) and ``mean_lift_over_weight``: the world-vertical aerodynamic force;
* ``mean_force`` (3,) N, world frame;
* ``mean_power`` (W): the mean mechanical power of the wing actuators, sum of actuator force x
  actuator velocity (the inertial part averages out over whole wingbeats); ``lift_per_power`` (N/W).

Parameters are :class:`~fmav_mujoco.kinematics.WingStroke` fields applied to both wings (or to one,
prefixed ``left_`` / ``right_``), plus ``frequency`` (Hz); a name ending ``_deg`` takes degrees
(``pitch_phase_deg``, ``left_stroke_amplitude_deg``), otherwise SI. A value out of the wing's range
(e.g. a stroke past the joint's reach) fails that point with ValueError before any point runs.

Results: one JSON per point in the sweep folder, named by the point's values, written atomically
(temporary file then rename), so an interrupted sweep (Ctrl-C) keeps every finished point and a
rerun computes only the missing ones. A point file records the full point spec; a file whose spec
differs (another base, tier or averaging) is recomputed, not trusted.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import multiprocessing
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

__all__ = ["SweepSpec", "SweepReport", "grid_points", "run_point", "run_sweep", "load_results", "MAX_WORKERS"]

MAX_WORKERS = 2
_WING_FIELDS = ("stroke_amplitude", "stroke_offset", "stroke_shape", "split_cycle", "pitch_amplitude",
                "pitch_sharpness", "pitch_phase", "pitch_offset", "deviation_amplitude", "deviation_phase",
                "deviation_offset")


@dataclass
class SweepSpec:
    """A grid sweep.

    Args:
        parameters: name -> list of values (the grid is their Cartesian product, in the order given).
        vehicle: preset name or MJCF path. aero: "quasi_steady" or "vortex".
        base: "trim" (the hover trim of the vehicle, computed once in the calling process) or
            "nominal" (the vehicle's default kinematics).
        settle, wingbeats: wingbeats discarded, then averaged, per point.
    """

    parameters: dict[str, list[float]]
    vehicle: str = "fmav"
    aero: str = "quasi_steady"
    base: str = "nominal"
    settle: int = 1
    wingbeats: int = 1

    def __post_init__(self) -> None:
        if not self.parameters:
            raise ValueError("a sweep needs at least one parameter")
        for name, values in self.parameters.items():
            _si_name(name)
            if not isinstance(values, (list, tuple)) or not values:
                raise ValueError(f"parameter {name!r}: give a non-empty list of values")
            for v in values:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ValueError(f"parameter {name!r}: {v!r} is not a finite number")
        if self.base not in ("trim", "nominal"):
            raise ValueError(f"base = {self.base!r}; allowed: trim, nominal")
        if self.aero not in ("quasi_steady", "vortex"):
            raise ValueError(f"aero = {self.aero!r}; allowed: quasi_steady, vortex")
        if self.settle < 0 or self.wingbeats < 1:
            raise ValueError(f"settle = {self.settle} must be >= 0 and wingbeats = {self.wingbeats} >= 1")


@dataclass
class SweepReport:
    """computed / skipped: point names; results: one dict per grid point, grid order; wall_time s."""

    results: list[dict]
    computed: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    wall_time: float = 0.0


def _si_name(name: str) -> tuple[str, str, float]:
    """(wing: "both", "left" or "right"; field name; factor to SI) of a sweep parameter name, e.g.
    ``left_stroke_amplitude_deg`` -> ("left", "stroke_amplitude", pi/180); raises ValueError if unknown."""
    wing = "both"
    for side in ("left", "right"):
        if name.startswith(side + "_"):
            wing, name = side, name[len(side) + 1:]
    base, factor = (name[:-4], math.pi / 180.0) if name.endswith("_deg") else (name, 1.0)
    if base == "frequency" and factor == 1.0 and wing == "both":
        return wing, base, factor
    if base not in _WING_FIELDS:
        raise ValueError(f"unknown sweep parameter {name!r}; allowed: frequency and the WingStroke fields "
                         f"{', '.join(_WING_FIELDS)} (append _deg for degrees; prefix left_ or right_ for one wing)")
    return wing, base, factor


def grid_points(spec: SweepSpec) -> list[dict[str, float]]:
    """The grid as a list of {parameter name: value (as given)}."""
    names = list(spec.parameters)
    return [dict(zip(names, map(float, combo))) for combo in itertools.product(*spec.parameters.values())]


def _point_name(values: dict[str, float]) -> str:
    parts = [f"{k}={v:.6g}" for k, v in values.items()]
    readable = "_".join(parts).replace("/", "-")
    digest = hashlib.sha1(json.dumps(values, sort_keys=True).encode()).hexdigest()[:8]
    return f"{readable[:80]}_{digest}"


def point_kinematics(job: dict):
    """The :class:`~fmav_mujoco.kinematics.Harmonic` wingbeat of a point (ValueError if out of range)."""
    from dataclasses import replace

    from ..kinematics import Harmonic, WingStroke

    params = np.array(job["base_params"], dtype=float)
    left, right = WingStroke.from_row(params[0]), WingStroke.from_row(params[1])
    freq = job["frequency"]
    changes: dict[str, dict[str, float]] = {"left": {}, "right": {}}
    for name, value in job["values"].items():
        wing, fld, factor = _si_name(name)
        if fld == "frequency":
            freq = value
        else:
            for side in (("left", "right") if wing == "both" else (wing,)):
                changes[side][fld] = value * factor
    try:
        return Harmonic.from_wings(freq, replace(left, **changes["left"]), replace(right, **changes["right"]),
                                   job["stroke_plane"])
    except ValueError as exc:
        raise ValueError(f"sweep point {job['values']}: {exc}") from None


def run_point(job: dict) -> dict:
    """One clamped-body point; ``job`` holds base params (list), frequency, stroke plane, vehicle, aero,
    settle, wingbeats and values. Pure function of ``job`` (deterministic)."""
    from ..sim import Simulator
    from ..vehicles import load

    vehicle = load(job["vehicle"])
    kin = point_kinematics(job)
    freq = kin.frequency
    sim = Simulator(vehicle, aero=job["aero"], kinematics=kin, clamp_body=True)
    sim.reset()
    n = sim.steps_per_wingbeat
    sim.step(job["settle"] * n)
    total = job["wingbeats"] * n
    wa = sim.loads.wing_array
    d = sim.data
    f_sum = np.zeros(3)
    p_sum = 0.0
    for _ in range(total):
        sim.step()
        f_sum += wa[:, 0:3].sum(axis=0)
        p_sum += float(np.dot(d.actuator_force, d.actuator_velocity))
    f = f_sum / total
    power = p_sum / total
    return {"values": job["values"], "mean_force": f.tolist(), "mean_lift": float(f[2]),
            "mean_lift_over_weight": float(f[2] / vehicle.weight), "mean_power": power,
            "lift_per_power": float(f[2] / power) if power > 0 else None,
            "frequency": freq}


def _write_atomic(path: Path, obj: dict) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)


def _job_and_store(job: dict, path: str) -> dict:
    """Worker entry: compute a point and store it (so a finished point survives any interruption)."""
    t0 = time.perf_counter()
    result = run_point(job)
    _write_atomic(Path(path), {"job": job, "result": result, "wall_time_s": time.perf_counter() - t0})
    return result


def _ignore_sigint() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _indexed_point(arg: tuple[int, dict, str]) -> tuple[int, dict]:
    i, job, path = arg
    return i, _job_and_store(job, path)


def _base(spec: SweepSpec, trim_result=None) -> tuple[list, float, float]:
    from ..vehicles import load

    if spec.base == "trim":
        if trim_result is None:
            from ..control.trim import trim

            trim_result = trim(load(spec.vehicle), aero="quasi_steady")
        kin = trim_result.kinematics
    else:
        kin = load(spec.vehicle).default_kinematics
    return kin.params.tolist(), float(kin.frequency), float(kin.stroke_plane_angle)


def load_results(out_dir: str | Path) -> list[dict]:
    """Every stored point result of a sweep folder (unordered)."""
    out = []
    for p in sorted(Path(out_dir).glob("*.json")):
        if p.name == "sweep.json":
            continue
        out.append(json.loads(p.read_text())["result"])
    return out


def run_sweep(spec: SweepSpec, out_dir: str | Path, workers: int = MAX_WORKERS, trim_result=None,
              progress: Callable[[str], None] | None = None) -> SweepReport:
    """Run the grid, skipping points already stored in ``out_dir``; ``workers`` <= 2 processes
    (1: serial, in this process). Ctrl-C stops the sweep; finished points stay stored.
    """
    say = progress or (lambda s: None)
    if not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"workers = {workers}: use 1 to {MAX_WORKERS}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.glob(".*.json.*.tmp"):  # left by a worker stopped mid-write
        stale.unlink()
    base_params, freq, plane = _base(spec, trim_result)
    _write_atomic(out / "sweep.json", {"spec": asdict(spec)})
    t0 = time.perf_counter()
    report = SweepReport(results=[])
    todo: list[tuple[int, dict, Path]] = []
    results: dict[int, dict] = {}
    points = grid_points(spec)
    for i, values in enumerate(points):
        job = {"vehicle": spec.vehicle, "aero": spec.aero, "settle": spec.settle, "wingbeats": spec.wingbeats,
               "base_params": base_params, "frequency": freq, "stroke_plane": plane, "values": values}
        point_kinematics(job)  # a bad point fails here, before any point runs
        name = _point_name(values)
        path = out / f"{name}.json"
        if path.exists():
            try:
                stored = json.loads(path.read_text())
                if stored.get("job") == json.loads(json.dumps(job)):
                    results[i] = stored["result"]
                    report.skipped.append(name)
                    continue
            except (OSError, ValueError, KeyError):
                pass  # unreadable: recompute
        todo.append((i, job, path))
    say(f"sweep: {len(points)} points, {len(report.skipped)} already done, {len(todo)} to compute "
        f"({workers} worker{'s' if workers > 1 else ''})")
    if workers == 1 or len(todo) <= 1:
        for i, job, path in todo:
            results[i] = _job_and_store(job, str(path))
            report.computed.append(path.stem)
            say(f"  {len(report.computed)}/{len(todo)} {path.stem}")
    elif todo:
        # spawned workers (no forked MuJoCo / numba state) that ignore SIGINT: on Ctrl-C the parent
        # stops them (terminate) and returns; a point is either stored whole or not at all
        ctx = multiprocessing.get_context("spawn")
        pool = ctx.Pool(processes=min(workers, len(todo)), initializer=_ignore_sigint)
        try:
            names = {i: path.stem for i, _, path in todo}
            for i, result in pool.imap_unordered(_indexed_point, [(i, job, str(path)) for i, job, path in todo]):
                results[i] = result
                name = names[i]
                report.computed.append(name)
                say(f"  {len(report.computed)}/{len(todo)} {name}")
            pool.close()
        except BaseException:
            pool.terminate()
            raise
        finally:
            pool.join()
    report.results = [results[i] for i in range(len(points))]
    report.wall_time = time.perf_counter() - t0
    return report


# ------------------------------------------------------------------------------------ sweep files
SWEEP_KEYS = ("name", "description", "vehicle", "aero", "base", "settle", "wingbeats", "parameters", "ci")


def parse_sweep(text: str, path: str = "<string>", ci: bool = False) -> tuple[str, SweepSpec]:
    """(name, spec) of a sweep file (TOML); ``ci``: apply its ``[ci]`` overrides. Errors name file, line, key.

    Format (degrees only in parameter names ending ``_deg``)::

        name = "rotation_timing"
        vehicle = "fmav"
        aero = "quasi_steady"
        base = "nominal"                  # or "trim"
        settle = 1                        # wingbeats discarded per point
        wingbeats = 2                     # wingbeats averaged per point
        [parameters]                      # the grid: the product of the lists, in this order
        pitch_phase_deg = [-30.0, 0.0, 30.0]
        stroke_amplitude_deg = {start = 100.0, stop = 160.0, num = 4}   # evenly spaced, ends included
        [ci]                              # the short test form: settle, wingbeats, parameters
        wingbeats = 1
    """
    from .scenario import load_toml

    data, c = load_toml(text, path)
    c.known(data, (), SWEEP_KEYS)
    cfg = dict(data)
    if ci:
        over = c.table(data, (), "ci")
        c.known(over, ("ci",), ("settle", "wingbeats", "parameters"))
        cfg.update(over)
    where = ("ci",) if ci and "parameters" in c.table(data, (), "ci") else ()

    def grid(table: dict, p: tuple) -> dict[str, list[float]]:
        out = {}
        for k, v in table.items():
            try:
                _si_name(k)
            except ValueError as exc:
                raise c.fail(p + (k,), "unknown sweep parameter; " + str(exc).split("; ", 1)[-1]) from None
            if isinstance(v, dict):
                c.known(v, p + (k,), ("start", "stop", "num"))
                a = c.number(v, p + (k,), "start")
                b = c.number(v, p + (k,), "stop")
                n = c.number(v, p + (k,), "num", lo=1, integer=True)
                out[k] = [float(x) for x in np.linspace(a, b, n)]
            elif isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                   and math.isfinite(x) for x in v):
                out[k] = [float(x) for x in v]
            else:
                raise c.fail(p + (k,), f"must be a non-empty list of numbers or {{start, stop, num}}, got {v!r}")
        if not out:
            raise c.fail(p, "no parameters to sweep")
        return out

    params = c.table(cfg, where, "parameters")
    spec = SweepSpec(
        parameters=grid(params, where + ("parameters",)),
        vehicle=c.string(data, (), "vehicle", "fmav"),
        aero=c.string(data, (), "aero", "quasi_steady", choices=("quasi_steady", "vortex")),
        base=c.string(data, (), "base", "nominal", choices=("nominal", "trim")),
        settle=c.number(cfg, ("ci",) if ci and "settle" in data.get("ci", {}) else (), "settle", 1, lo=0,
                        integer=True),
        wingbeats=c.number(cfg, ("ci",) if ci and "wingbeats" in data.get("ci", {}) else (), "wingbeats", 1,
                           lo=1, integer=True),
    )
    return c.string(data, (), "name", Path(path).stem), spec


def load_sweep(path: str | Path, ci: bool = False) -> tuple[str, SweepSpec]:
    """Read and validate a sweep file (see :func:`parse_sweep`)."""
    path = Path(path)
    return parse_sweep(path.read_text(encoding="utf-8"), str(path), ci=ci)


def shipped_sweeps() -> list[Path]:
    """The example sweep files shipped with the package."""
    return sorted((Path(__file__).parent / "scenarios" / "sweeps").glob("*.toml"))


def main(argv: list[str] | None = None) -> int:
    """``python -m fmav_mujoco.experiments.sweep SWEEP.toml --out DIR [--workers 2] [--ci]``."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(prog="python -m fmav_mujoco.experiments.sweep", description=__doc__.split("\n")[0])
    ap.add_argument("sweep", help="sweep file (.toml)")
    ap.add_argument("--out", default=None, metavar="DIR", help="results folder (default sweeps/<name>)")
    ap.add_argument("--workers", type=int, default=MAX_WORKERS)
    ap.add_argument("--ci", action="store_true", help="the file's short [ci] form")
    args = ap.parse_args(argv)
    try:
        name, spec = load_sweep(args.sweep, ci=args.ci)
        out = Path(args.out) if args.out else Path("sweeps") / name
        report = run_sweep(spec, out, workers=args.workers, progress=lambda s: print(s, flush=True))
    except KeyboardInterrupt:
        print("interrupted: finished points are kept; rerun to complete the sweep", file=sys.stderr)
        return 130
    except (ValueError, RuntimeError) as exc:
        print(f"sweep: error: {exc}", file=sys.stderr)
        return 2
    names = list(spec.parameters)
    print("  ".join(f"{n:>22}" for n in names) + f"  {'lift/weight':>12}  {'power, W':>10}")
    for r in report.results:
        print("  ".join(f"{r['values'][n]:>22.6g}" for n in names)
              + f"  {r['mean_lift_over_weight']:>12.4f}  {r['mean_power']:>10.4g}")
    print(f"{len(report.computed)} computed, {len(report.skipped)} reused, {report.wall_time:.1f} s; results in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
