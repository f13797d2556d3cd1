"""Parametric sweeps: a grid or Latin hypercube over vehicle, kinematic, structure and numerical
parameters, one clamped-body or free-flight run per point, resumable, on a local process pool or Dask.

Points
    ``sampling = "grid"``: the Cartesian product of each parameter's list of values, in the order
    given. ``sampling = "lhs"``: ``samples`` points of a Latin hypercube over each parameter's range
    ``[lo, hi]`` (one sample in each of the ``samples`` equal strata of every range), drawn from
    ``numpy.random.default_rng(seed)``: the same seed gives the same points.

Parameters (a name ending ``_deg`` takes degrees, everything else SI)
    * the :class:`~fmav_mujoco.kinematics.WingStroke` fields, both wings alike or one wing with the
      prefix ``left_`` / ``right_`` (``pitch_phase_deg``, ``left_stroke_amplitude_deg``, ...);
      ``pitch_advance``: the rotation timing as a fraction of the cycle (pitch_phase = 2 pi advance);
    * ``frequency``: the wingbeat frequency, Hz;
    * ``stiffness_scale``: the wing's flexural (EI) and torsional (GJ) rigidity times this factor
      (needs ``structure = "flexible"``);
    * ``n_strips``: aerodynamic strips per wing (integer);
    * ``steps_per_wingbeat``: physics steps per wingbeat (integer; the MuJoCo time step becomes
      1 / (frequency x steps_per_wingbeat)).

    ``fixed`` gives any of these one value for every point (e.g. a coarse ``steps_per_wingbeat``).

Runs
    ``mode = "clamped"``: the body held upright at its hover pose, the base wingbeat (the vehicle's
    nominal one, or its hover trim with ``base = "trim"``, computed once in the calling process)
    changed by the point; ``settle`` wingbeats discarded, then ``wingbeats`` averaged.
    ``mode = "free"``: each point is trimmed (body clamped: stroke amplitude, stroke offset and pitch
    offset for hover, then the control derivatives), released from a disturbed start (``offset`` m
    along world x, ``tilt_deg`` about (1, 1, 0)) and flown closed loop by the
    :class:`~fmav_mujoco.control.controllers.HoverController` for ``settle + wingbeats`` wingbeats;
    the means are over the last ``wingbeats``. The flight is stopped and flagged ``diverged`` when the
    simulation blows up, the position error passes ``max_error`` (m) or the roll or pitch passes
    ``max_tilt_deg``.

Outputs (one dict per point; wingbeat averages over the averaging window)
    ``mean_force`` (3,) N and ``mean_lift`` N (world frame, aerodynamic, both wings),
    ``mean_lift_over_weight`` (None for a vehicle without gravity); ``mean_power`` W: the mean
    aerodynamic power, the power the air takes from the wings (-sum of F . v_hinge + M_hinge .
    omega_wing, world frame; over whole wingbeats the wings' kinetic energy returns, so this is the
    mean power the drive must deliver); ``mean_actuator_power`` W: the mean of actuator force x
    actuator velocity, the same in the limit of small steps (measured 10 % low at the FMAV's 200
    steps per wingbeat, 5 % at 400, while ``mean_power`` moves 0.2 %: the ``convergence`` study);
    ``lift_per_power`` N/W (efficiency, mean lift / mean_power; None if the power is not positive);
    ``frequency`` Hz, ``steps_per_wingbeat``, ``n_strips``; ``stroke_amplitude_deg`` of the wingbeat
    flown (left wing; in free flight the controller's last command); ``status`` ("ok", or
    "diverged" with ``reason``: the simulation raised :class:`~fmav_mujoco.sim.SimulationDiverged`,
    the means are then None) and ``diverged`` (bool). Free flight adds ``trim`` (the trimmed stroke
    amplitude, stroke offset and pitch offset in deg, and the trim's lift/weight),
    ``max_position_error`` m, ``max_tilt_deg``, ``final_position_error`` m, ``wingbeats_flown``; its
    ``status`` is "diverged" also past ``max_error`` / ``max_tilt_deg``, and "no_trim" when no hover
    trim exists within the trim's bounds.

Results
    One JSON per point in the sweep folder, named by the point's values, holding the full job and the
    result; finished points are written atomically (temporary file, then rename), so an interrupted
    sweep (Ctrl-C) keeps every finished point and a rerun computes only the missing ones. A point file
    whose job differs (another base, tier, averaging, ...) is recomputed, not trusted. The engine
    (local pool or Dask) is not part of a job: a point is the same number whichever engine ran it.
    With Dask the client (this process) writes the files, so remote workers need no shared folder.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable, TextIO

import numpy as np
from numba import njit

from .._pool import run_spawned
from .scenario import AERO_TIERS

__all__ = ["SweepSpec", "SweepReport", "grid_points", "lhs_points", "latin_hypercube", "sweep_points", "run_point",
           "run_sweep", "load_results", "parse_sweep", "load_sweep", "shipped_sweeps", "ProgressLine", "MAX_WORKERS",
           "PARAMETERS"]

MAX_WORKERS = 2
ENGINES = ("local", "dask")
MODES = ("clamped", "free")
SAMPLINGS = ("grid", "lhs")
STRUCTURES = ("rigid", "flexible")
_WING_FIELDS = ("stroke_amplitude", "stroke_offset", "stroke_shape", "split_cycle", "pitch_amplitude",
                "pitch_sharpness", "pitch_phase", "pitch_offset", "deviation_amplitude", "deviation_phase",
                "deviation_offset")
#: parameters that are not wing-stroke fields: name -> (integer?, lower bound (exclusive unless integer), meaning)
PARAMETERS: dict[str, tuple[bool, float, str]] = {
    "frequency": (False, 0.0, "wingbeat frequency, Hz"),
    "pitch_advance": (False, -0.5, "rotation timing, fraction of the cycle (> 0 advanced)"),
    "stiffness_scale": (False, 0.0, "factor on the wing's EI and GJ (structure = flexible)"),
    "n_strips": (True, 1, "aerodynamic strips per wing"),
    "steps_per_wingbeat": (True, 20, "physics steps per wingbeat"),
}
#: trimmed in free flight, so not sweepable there
_TRIMMED = ("stroke_amplitude", "stroke_offset", "pitch_offset")


def _si_name(name: str) -> tuple[str, str, float]:
    """(wing: "both", "left" or "right"; field name; factor to SI) of a sweep parameter name, e.g.
    ``left_stroke_amplitude_deg`` -> ("left", "stroke_amplitude", pi/180); raises ValueError if unknown."""
    if name in PARAMETERS:
        return "both", name, 1.0
    wing = "both"
    for side in ("left", "right"):
        if name.startswith(side + "_"):
            wing, name = side, name[len(side) + 1:]
    base, factor = (name[:-4], math.pi / 180.0) if name.endswith("_deg") else (name, 1.0)
    if base not in _WING_FIELDS:
        raise ValueError(f"unknown sweep parameter {name!r}; allowed: {', '.join(PARAMETERS)} and the WingStroke "
                         f"fields {', '.join(_WING_FIELDS)} (append _deg for degrees; prefix left_ or right_ for one "
                         "wing)")
    return wing, base, factor


def _check_value(name: str, v) -> float:
    """A parameter value as float; ValueError naming the parameter if it is not allowed."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"parameter {name!r}: {v!r} is not a finite number")
    if name in PARAMETERS:
        integer, lo, meaning = PARAMETERS[name]
        if integer and float(v) != int(v):
            raise ValueError(f"parameter {name!r} ({meaning}): {v!r} is not an integer")
        if (integer and v < lo) or (not integer and v <= lo):
            raise ValueError(f"parameter {name!r} ({meaning}): {v!r} must be {'>=' if integer else '>'} {lo:g}")
    return float(v)


@dataclass
class SweepSpec:
    """A sweep (see the module docstring for the parameters and outputs).

    Args:
        parameters: name -> list of values (``sampling = "grid"``) or ``[lo, hi]`` (``"lhs"``).
        vehicle: preset name or MJCF path. aero: "quasi_steady" or "vortex" (slow: a few wingbeats
            per wall-second). structure: "rigid" or "flexible" (the vehicle's lumped-beam wings).
        base: "nominal" (the vehicle's default kinematics) or "trim" (its quasi-steady hover trim).
        mode: "clamped" (body held) or "free" (trimmed, closed-loop hover per point).
        settle, wingbeats: wingbeats discarded, then averaged, per point.
        sampling: "grid" or "lhs"; samples: number of LHS points; seed: the LHS generator's seed.
        fixed: parameter -> one value applied to every point.
        offset, tilt_deg, max_error, max_tilt_deg: free flight: start offset (m, world x), start tilt
            (deg), divergence limits on the position error (m) and on roll / pitch (deg).
        engine: "local" (process pool) or "dask"; scheduler: a Dask scheduler address (None: a
            LocalCluster of ``workers`` processes started for the sweep).
    """

    parameters: dict[str, list[float]]
    vehicle: str = "fmav"
    aero: str = "quasi_steady"
    base: str = "nominal"
    settle: int = 1
    wingbeats: int = 1
    mode: str = "clamped"
    structure: str = "rigid"
    sampling: str = "grid"
    samples: int = 0
    seed: int = 0
    fixed: dict[str, float] = field(default_factory=dict)
    offset: float = 0.01
    tilt_deg: float = 5.0
    max_error: float = 0.1
    max_tilt_deg: float = 60.0
    engine: str = "local"
    scheduler: str | None = None

    def __post_init__(self) -> None:
        for key, value, allowed in (("base", self.base, ("trim", "nominal")), ("aero", self.aero, AERO_TIERS),
                                    ("mode", self.mode, MODES), ("structure", self.structure, STRUCTURES),
                                    ("sampling", self.sampling, SAMPLINGS), ("engine", self.engine, ENGINES)):
            if value not in allowed:
                raise ValueError(f"{key} = {value!r}; allowed: {', '.join(allowed)}")
        if not self.parameters:
            raise ValueError("parameters: a sweep needs at least one parameter")
        for name, values in list(self.parameters.items()) + [(k, [v]) for k, v in self.fixed.items()]:
            _si_name(name)
            if not isinstance(values, (list, tuple)) or not values:
                raise ValueError(f"parameter {name!r}: give a non-empty list of values")
            if self.sampling == "grid" or name in self.fixed:
                for v in values:
                    _check_value(name, v)
            else:
                if len(values) != 2:
                    raise ValueError(f"parameter {name!r}: lhs sampling takes a range [lo, hi], got {values!r}")
                lo, hi = (_check_value(name, v) for v in values)
                if not lo < hi:
                    raise ValueError(f"parameter {name!r}: the range [lo, hi] = {values!r} needs lo < hi")
            if self.mode == "free" and _si_name(name)[1] in _TRIMMED:
                raise ValueError(f"parameter {name!r}: free flight trims {', '.join(_TRIMMED)} at every point; "
                                 "sweep it with mode = \"clamped\"")
            if name == "stiffness_scale" and self.structure != "flexible":
                raise ValueError("parameter 'stiffness_scale' needs structure = \"flexible\"")
        names = set(self.parameters) | set(self.fixed)
        if "pitch_advance" in names and any(_si_name(n)[1] == "pitch_phase" for n in names):
            raise ValueError("parameter 'pitch_advance': give the rotation timing once (pitch_advance or pitch_phase)")
        both = set(self.parameters) & set(self.fixed)
        if both:
            raise ValueError(f"fixed: {sorted(both)} are also swept parameters")
        if self.sampling == "lhs" and (isinstance(self.samples, bool) or not isinstance(self.samples, int)
                                       or self.samples < 1):
            raise ValueError(f"samples = {self.samples!r}: lhs sampling needs a positive integer number of samples")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed = {self.seed!r} must be a non-negative integer")
        if self.settle < 0 or self.wingbeats < 1:
            raise ValueError(f"settle = {self.settle} must be >= 0 and wingbeats = {self.wingbeats} >= 1")
        for key in ("offset", "tilt_deg", "max_error", "max_tilt_deg"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0) or (key.startswith("max") and v == 0):
                raise ValueError(f"{key} = {v!r} must be a {'positive' if key.startswith('max') else 'non-negative'} "
                                 "number")


@dataclass
class SweepReport:
    """computed / skipped: point names; results: one dict per point, in point order; wall_time s."""

    results: list[dict]
    computed: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    wall_time: float = 0.0


# ------------------------------------------------------------------------------------ sampling
def latin_hypercube(n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """(n, d) Latin hypercube sample of the unit cube: in every column each of the n strata
    [k/n, (k+1)/n) holds exactly one point, at a uniform random place in it; the strata are matched
    across columns by independent random permutations drawn from ``rng``."""
    if n < 1 or d < 1:
        raise ValueError(f"latin_hypercube needs n >= 1 and d >= 1, got n = {n}, d = {d}")
    strata = np.column_stack([rng.permutation(n) for _ in range(d)])
    return (strata + rng.random((n, d))) / n


def grid_points(spec: SweepSpec) -> list[dict[str, float]]:
    """The grid as a list of {parameter name: value (as given)}."""
    names = list(spec.parameters)
    return [dict(zip(names, map(float, combo))) for combo in itertools.product(*spec.parameters.values())]


def lhs_points(spec: SweepSpec) -> list[dict[str, float]]:
    """``spec.samples`` Latin hypercube points over the ranges ``[lo, hi]`` (integer parameters
    rounded to the nearest integer), from ``numpy.random.default_rng(spec.seed)``."""
    names = list(spec.parameters)
    u = latin_hypercube(spec.samples, len(names), np.random.default_rng(spec.seed))
    out = []
    for row in u:
        point = {}
        for name, x in zip(names, row):
            lo, hi = (float(v) for v in spec.parameters[name])
            v = lo + x * (hi - lo)
            point[name] = float(round(v)) if name in PARAMETERS and PARAMETERS[name][0] else float(v)
        out.append(point)
    return out


def sweep_points(spec: SweepSpec) -> list[dict[str, float]]:
    """The points of the sweep (grid or Latin hypercube), in run order."""
    return grid_points(spec) if spec.sampling == "grid" else lhs_points(spec)


def _point_name(values: dict[str, float]) -> str:
    parts = [f"{k}={v:.6g}" for k, v in values.items()]
    readable = "_".join(parts).replace("/", "-")
    digest = hashlib.sha1(json.dumps(values, sort_keys=True).encode()).hexdigest()[:8]
    return f"{readable[:80]}_{digest}"


# ------------------------------------------------------------------------------------ one point
def _settings(job: dict) -> dict[str, float]:
    """The point's parameter values with the fixed ones."""
    return {**job.get("fixed", {}), **job["values"]}


def point_kinematics(job: dict):
    """The :class:`~fmav_mujoco.kinematics.Harmonic` wingbeat of a point (ValueError if out of range)."""
    from ..kinematics import Harmonic, WingStroke

    params = np.array(job["base_params"], dtype=float)
    left, right = WingStroke.from_row(params[0]), WingStroke.from_row(params[1])
    freq = job["frequency"]
    changes: dict[str, dict[str, float]] = {"left": {}, "right": {}}
    for name, value in _settings(job).items():
        wing, fld, factor = _si_name(name)
        if fld == "frequency":
            freq = value
        elif fld == "pitch_advance":
            for side in ("left", "right"):
                changes[side]["pitch_phase"] = 2.0 * math.pi * value
        elif fld in _WING_FIELDS:
            for side in (("left", "right") if wing == "both" else (wing,)):
                changes[side][fld] = value * factor
    try:
        return Harmonic.from_wings(freq, replace(left, **changes["left"]), replace(right, **changes["right"]),
                                   job["stroke_plane"])
    except ValueError as exc:
        raise ValueError(f"sweep point {job['values']}: {exc}") from None


_VEHICLES: dict = {}


def _vehicle(name: str):
    """The vehicle ``name``, compiled once per process (its strip sets are memoised by
    :meth:`~fmav_mujoco.planform.Planform.strips`). Every user copies what it changes (the MuJoCo
    model, the kinematics)."""
    if name not in _VEHICLES:
        from ..vehicles import load

        _VEHICLES[name] = load(name)
    return _VEHICLES[name]


def point_vehicle(job: dict, frequency: float):
    """The point's :class:`~fmav_mujoco.vehicles.VehicleSpec`: the job's vehicle with its strips, time
    step (``steps_per_wingbeat`` at ``frequency`` Hz) and wing stiffness changed as the point says."""
    vehicle = _vehicle(job["vehicle"])
    s = _settings(job)
    if "n_strips" in s:
        vehicle = replace(vehicle, n_strips=int(s["n_strips"]))
    if "steps_per_wingbeat" in s:
        vehicle = vehicle.with_steps_per_wingbeat(int(s["steps_per_wingbeat"]), frequency)
    if job.get("structure", "rigid") == "flexible":
        if vehicle.structure is None:
            raise ValueError(f"vehicle {vehicle.name!r} defines no wing structure (wing_EI_root, wing_GJ_root): "
                             "structure = \"flexible\" needs one")
        if "stiffness_scale" in s:
            vehicle = replace(vehicle, structure=vehicle.structure.scaled(float(s["stiffness_scale"])))
    return vehicle


def _averaged_run(sim, steps: int) -> tuple[np.ndarray, float, float]:
    """Step ``steps`` times; (mean aerodynamic force (3,) N world frame, mean aerodynamic power W,
    mean actuator power W).

    Aerodynamic power: the power the air takes from the wings, -sum over wings of (F . v_hinge +
    M_hinge . omega_wing), world frame, with the loads and the velocities of the same instant (MuJoCo's
    ``cvel`` and ``subtree_com`` from ``mj_step1``, the state the loads were computed from).
    Actuator power: sum of actuator force x actuator velocity. Over whole wingbeats of a periodic motion
    the two agree (the wings' kinetic energy returns); the actuator figure converges slowly with the
    step (10 % low at the FMAV's 200 steps per wingbeat).
    """
    d = sim.data
    acc = np.zeros(5)  # force (3), aerodynamic power, actuator power: sums over the steps
    args = (sim.loads.wing_array, d.cvel, d.xpos, d.subtree_com, np.ascontiguousarray(sim.wing_body_ids),
            sim.root_body_id, d.actuator_force, d.actuator_velocity, acc)
    for _ in range(steps):
        sim.step()
        _accumulate(*args)
    acc /= steps
    return acc[0:3].copy(), float(acc[3]), float(acc[4])


@njit(cache=True)
def _accumulate(wa, cvel, xpos, subtree_com, wing_body, root, act_force, act_vel, acc):  # pragma: no cover - numba
    """acc[0:3] += total aerodynamic force; acc[3] += aerodynamic power; acc[4] += actuator power (see
    :func:`_averaged_run`); one call per physics step."""
    for w in range(wing_body.shape[0]):
        b = wing_body[w]
        ox, oy, oz = cvel[b, 0], cvel[b, 1], cvel[b, 2]
        rx = xpos[b, 0] - subtree_com[root, 0]
        ry = xpos[b, 1] - subtree_com[root, 1]
        rz = xpos[b, 2] - subtree_com[root, 2]
        vx = cvel[b, 3] + oy * rz - oz * ry
        vy = cvel[b, 4] + oz * rx - ox * rz
        vz = cvel[b, 5] + ox * ry - oy * rx
        acc[0] += wa[w, 0]
        acc[1] += wa[w, 1]
        acc[2] += wa[w, 2]
        acc[3] -= wa[w, 0] * vx + wa[w, 1] * vy + wa[w, 2] * vz + wa[w, 3] * ox + wa[w, 4] * oy + wa[w, 5] * oz
    p = 0.0
    for i in range(act_force.shape[0]):
        p += act_force[i] * act_vel[i]
    acc[4] += p


def _outputs(job: dict, vehicle, sim, f: np.ndarray, power: float, actuator_power: float) -> dict:
    weight = vehicle.weight  # zero for a vehicle without gravity (the Robofly in oil)
    return {"values": job["values"], "mean_force": f.tolist(), "mean_lift": float(f[2]),
            "mean_lift_over_weight": float(f[2] / weight) if weight > 0 else None, "mean_power": power,
            "mean_actuator_power": actuator_power,
            "lift_per_power": float(f[2] / power) if power > 0 else None,
            "frequency": float(sim.kinematics.frequency), "steps_per_wingbeat": sim.steps_per_wingbeat,
            "n_strips": int(sim.strips.n),
            "stroke_amplitude_deg": math.degrees(float(sim.kinematics.params[0, 0]))}


def run_point(job: dict) -> dict:
    """One point; ``job`` holds the base params (list), frequency, stroke plane, vehicle, aero,
    structure, mode, settle, wingbeats, values and fixed values (free flight: offset, tilt_deg,
    max_error, max_tilt_deg). A pure function of ``job`` (deterministic)."""
    kin = point_kinematics(job)
    vehicle = point_vehicle(job, kin.frequency)
    if job.get("mode", "clamped") == "free":
        return _run_free(job, vehicle, kin)
    from ..sim import SimulationDiverged, Simulator

    sim = Simulator(vehicle, aero=job["aero"], kinematics=kin, clamp_body=True,
                    structure=None if job.get("structure", "rigid") == "rigid" else "flexible")
    sim.reset()
    n = sim.steps_per_wingbeat
    try:
        sim.step(job["settle"] * n)
        f, power, act = _averaged_run(sim, job["wingbeats"] * n)
    except SimulationDiverged as exc:
        out = _outputs(job, vehicle, sim, np.zeros(3), 0.0, 0.0)
        out.update(mean_force=None, mean_lift=None, mean_lift_over_weight=None, mean_power=None,
                   mean_actuator_power=None, lift_per_power=None, status="diverged", diverged=True, reason=str(exc))
        return out
    return {**_outputs(job, vehicle, sim, f, power, act), "status": "ok", "diverged": False}


def _run_free(job: dict, vehicle, kin) -> dict:
    from ..control.controllers import HoverController
    from ..control.trim import TrimError, trim_for_tier
    from ..hover import disturbed_start
    from ..sim import SimulationDiverged, Simulator

    structure = None if job.get("structure", "rigid") == "rigid" else "flexible"
    try:
        tr = trim_for_tier(vehicle, aero=job["aero"], kinematics=kin, structure=structure)
    except TrimError as exc:
        return {"values": job["values"], "status": "no_trim", "reason": str(exc), "diverged": True,
                "mean_lift": None, "mean_power": None, "lift_per_power": None}
    sim = Simulator(vehicle, aero=job["aero"], kinematics=tr.kinematics.replace(), structure=structure)
    setpoint = sim.data.xpos[sim.root_body_id].copy()
    off, quat = disturbed_start(job["offset"], job["tilt_deg"])
    sim.reset(position_world=setpoint + off, quat_wxyz=quat)
    HoverController(sim, tr, setpoint_world=setpoint, yaw_setpoint=0.0)
    n = sim.steps_per_wingbeat
    total = job["settle"] + job["wingbeats"]
    max_tilt = math.radians(job["max_tilt_deg"])
    err_max = tilt_max = 0.0
    f_sum = np.zeros(3)
    p_sum = pact_sum = 0.0
    n_avg = 0
    status, reason, flown = "ok", "", 0
    root = sim.root_body_id
    try:
        for k in range(total):
            if k < job["settle"]:
                sim.step(n)
            else:
                f, p, pact = _averaged_run(sim, n)
                f_sum += f * n
                p_sum += p * n
                pact_sum += pact * n
                n_avg += n
            flown += 1
            err = float(np.linalg.norm(sim.data.xpos[root] - setpoint))
            e = sim.body.euler
            tilt = max(abs(float(e[0])), abs(float(e[1])))
            err_max, tilt_max = max(err_max, err), max(tilt_max, tilt)
            if err > job["max_error"] or tilt > max_tilt:
                status = "diverged"
                reason = (f"position error {err:.3g} m > {job['max_error']:g} m" if err > job["max_error"] else
                          f"tilt {math.degrees(tilt):.1f} deg > {job['max_tilt_deg']:g} deg") + f" at wingbeat {k + 1}"
                break
    except SimulationDiverged as exc:
        status, reason = "diverged", str(exc)
    out = _outputs(job, vehicle, sim, f_sum / max(n_avg, 1), p_sum / max(n_avg, 1), pact_sum / max(n_avg, 1))
    if not n_avg:
        out.update(mean_lift=None, mean_lift_over_weight=None, mean_force=None, lift_per_power=None, mean_power=None,
                   mean_actuator_power=None)
    out.update(status=status, diverged=status != "ok", reason=reason, wingbeats_flown=flown,
               max_position_error=err_max, max_tilt_deg=math.degrees(tilt_max),
               final_position_error=float(np.linalg.norm(sim.data.xpos[root] - setpoint)),
               trim={**{f"{k}_deg": math.degrees(v) for k, v in tr.parameters.items()},
                     "lift_to_weight": tr.lift_to_weight})
    return out


# ------------------------------------------------------------------------------------ storage, workers
def _write_atomic(path: Path, obj: dict) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)


def _timed_point(job: dict) -> tuple[dict, float]:
    """(result, wall time s) of one point: the Dask task."""
    t0 = time.perf_counter()
    result = run_point(job)
    return result, time.perf_counter() - t0


def _job_and_store(job: dict, path: str) -> dict:
    """Pool worker entry: compute a point and store it (so a finished point survives any interruption)."""
    result, wall = _timed_point(job)
    _write_atomic(Path(path), {"job": job, "result": result, "wall_time_s": wall})
    return result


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


class ProgressLine:
    """A progress line on ``stream`` (default stderr): points done / total, elapsed and estimated
    remaining wall time. On a terminal it rewrites one line (carriage return); otherwise it prints
    one line per update. Call with a message (from :func:`run_sweep`'s ``progress``) or use
    :meth:`update` directly."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._open = False

    @staticmethod
    def bar(done: int, total: int, elapsed: float, width: int = 24) -> str:
        """``[#####-----] 5/16 points  elapsed 12 s  ETA 26 s`` (ETA from the mean time per point so far)."""
        frac = done / total if total else 1.0
        fill = int(round(width * frac))
        eta = elapsed / done * (total - done) if done else float("nan")
        eta_s = "?" if math.isnan(eta) else f"{eta:.0f} s"
        return f"[{'#' * fill}{'-' * (width - fill)}] {done}/{total} points  elapsed {elapsed:.0f} s  ETA {eta_s}"

    def update(self, done: int, total: int, elapsed: float, note: str = "") -> None:
        line = self.bar(done, total, elapsed) + (f"  {note}" if note else "")
        if self.tty:
            self.stream.write("\r\x1b[2K" + line)
            self._open = done < total
            if not self._open:
                self.stream.write("\n")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def __call__(self, msg: str) -> None:
        if isinstance(msg, _Tick):
            self.update(msg.done, msg.total, msg.elapsed, msg.name)
            return
        if self._open:
            self.stream.write("\n")
            self._open = False
        self.stream.write(msg + "\n")
        self.stream.flush()


class _Tick(str):
    """A progress message after a finished point (a str, so plain callbacks just print it), carrying
    the counts for :class:`ProgressLine`."""

    done: int
    total: int
    elapsed: float
    name: str


def _tick(done: int, total: int, elapsed: float, name: str) -> _Tick:
    t = _Tick(f"  {done}/{total} {name}  ({ProgressLine.bar(done, total, elapsed)})")
    t.done, t.total, t.elapsed, t.name = done, total, elapsed, name
    return t


def _jobs(spec: SweepSpec, trim_result=None) -> list[tuple[str, dict]]:
    base_params, freq, plane = _base(spec, trim_result)
    jobs = []
    for values in sweep_points(spec):
        job = {"vehicle": spec.vehicle, "aero": spec.aero, "structure": spec.structure, "mode": spec.mode,
               "settle": spec.settle, "wingbeats": spec.wingbeats, "base_params": base_params, "frequency": freq,
               "stroke_plane": plane, "values": values, "fixed": {k: float(v) for k, v in spec.fixed.items()}}
        if spec.mode == "free":
            job.update(offset=float(spec.offset), tilt_deg=float(spec.tilt_deg), max_error=float(spec.max_error),
                       max_tilt_deg=float(spec.max_tilt_deg))
        kin = point_kinematics(job)  # a bad point fails here, before any point runs
        point_vehicle(job, kin.frequency)
        jobs.append((_point_name(values), job))
    names = [n for n, _ in jobs]
    if len(set(names)) != len(names):
        raise ValueError("parameters: the sweep has repeated points (the same values twice)")
    return jobs


def run_sweep(spec: SweepSpec, out_dir: str | Path, workers: int = MAX_WORKERS, trim_result=None,
              progress: Callable[[str], None] | None = None, engine: str | None = None,
              scheduler: str | None = None) -> SweepReport:
    """Run the sweep, skipping points already stored in ``out_dir``.

    engine: "local" (default: ``spec.engine``): ``workers`` <= 2 processes (1: serial, in this
    process); "dask": the points as Dask tasks on the scheduler at ``scheduler`` (default
    ``spec.scheduler``; None: a ``distributed.LocalCluster`` of ``workers`` single-threaded worker
    processes, closed afterwards; the workers of an existing cluster need fmav-mujoco installed, not
    the results folder). Ctrl-C stops the sweep; finished points stay stored.
    progress: callable(str) receiving a header line and one line per finished point.
    """
    say = progress or (lambda s: None)
    engine = engine or spec.engine
    scheduler = scheduler if scheduler is not None else spec.scheduler
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r}; allowed: {', '.join(ENGINES)}")
    if engine == "local" and not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"workers = {workers}: use 1 to {MAX_WORKERS}")
    if engine == "dask" and workers < 1:
        raise ValueError(f"workers = {workers}: use at least 1")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.glob(".*.json.*.tmp"):  # left by a worker stopped mid-write
        stale.unlink()
    jobs = _jobs(spec, trim_result)
    _write_atomic(out / "sweep.json", {"spec": asdict(spec)})
    t0 = time.perf_counter()
    report = SweepReport(results=[])
    todo: list[tuple[int, dict, Path]] = []
    results: dict[int, dict] = {}
    for i, (name, job) in enumerate(jobs):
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
    where = (f"{workers} worker{'s' if workers > 1 else ''}" if engine == "local" else
             f"dask at {scheduler}" if scheduler else f"dask LocalCluster, {workers} worker processes")
    say(f"sweep: {len(jobs)} points, {len(report.skipped)} already done, {len(todo)} to compute ({where})")

    def finished(i: int, result: dict) -> None:
        results[i] = result
        report.computed.append(names[i])
        say(_tick(len(report.computed), len(todo), time.perf_counter() - t0, names[i]))

    names = {i: path.stem for i, _, path in todo}
    if not todo:
        say("nothing to compute")
    elif engine == "dask":
        _run_dask(todo, workers, scheduler, finished)
    elif workers == 1 or len(todo) == 1:
        for i, job, path in todo:
            finished(i, _job_and_store(job, str(path)))
    else:
        # spawned workers that ignore SIGINT: on Ctrl-C the parent stops them (terminate) and
        # returns; a point is either stored whole or not at all
        run_spawned(_indexed_point, [(i, job, str(path)) for i, job, path in todo], workers,
                    lambda r: finished(*r))
    report.results = [results[i] for i in range(len(jobs))]
    report.wall_time = time.perf_counter() - t0
    return report


def _run_dask(todo: list[tuple[int, dict, Path]], workers: int, scheduler: str | None,
              finished: Callable[[int, dict], None]) -> None:
    """The points as Dask tasks; this process stores each result as it arrives (atomically)."""
    try:
        import logging

        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise RuntimeError("engine = \"dask\" needs Dask distributed: pip install fmav-mujoco[cluster]") from None
    cluster = None
    if scheduler is None:
        # worker processes that ignore SIGINT (dask_setup below, run in each as a preload): Ctrl-C in a
        # terminal reaches the whole process group, and this process shuts the cluster down itself
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR, preload=[__name__])
        client = Client(cluster)
    else:
        client = Client(scheduler)
    futures: dict = {}
    try:
        for i, job, path in todo:
            fut = client.submit(_timed_point, job, key=f"fmav-point-{path.stem}", pure=False)
            futures[fut] = (i, job, path)
        for fut in as_completed(list(futures)):
            i, job, path = futures[fut]
            result, wall = fut.result()
            _write_atomic(path, {"job": job, "result": result, "wall_time_s": wall})
            finished(i, result)
    except BaseException:
        try:
            client.cancel(list(futures))
        except Exception:  # noqa: BLE001 - best effort while shutting down
            pass
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def dask_setup(worker) -> None:
    """Dask preload hook of the sweep's own LocalCluster workers: ignore SIGINT (see :func:`_run_dask`)."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


# ------------------------------------------------------------------------------------ sweep files
SWEEP_KEYS = ("name", "description", "vehicle", "aero", "base", "settle", "wingbeats", "parameters", "ci", "mode",
              "structure", "sampling", "samples", "seed", "fixed", "offset", "tilt_deg", "max_error",
              "max_tilt_deg", "engine", "scheduler")
CI_KEYS = ("settle", "wingbeats", "parameters", "samples", "fixed")


def parse_sweep(text: str, path: str = "<string>", ci: bool = False) -> tuple[str, SweepSpec]:
    """(name, spec) of a sweep file (TOML); ``ci``: apply its ``[ci]`` overrides. Errors name file, line, key.

    Format (degrees only in parameter names ending ``_deg``; see the module docstring for parameters)::

        name = "rotation_timing"
        vehicle = "fmav"
        aero = "quasi_steady"             # or "vortex"
        structure = "rigid"               # or "flexible"
        mode = "clamped"                  # or "free" (trim + closed-loop hover per point)
        base = "nominal"                  # or "trim"
        settle = 1                        # wingbeats discarded per point
        wingbeats = 2                     # wingbeats averaged per point
        sampling = "grid"                 # or "lhs" (then samples = N, seed = 0, ranges [lo, hi])
        engine = "local"                  # or "dask" (scheduler = "tcp://host:8786"; default a LocalCluster)
        fixed = {steps_per_wingbeat = 100}   # one value for every point
        [parameters]                      # the grid: the product of the lists, in this order
        pitch_phase_deg = [-30.0, 0.0, 30.0]
        stroke_amplitude_deg = {start = 100.0, stop = 160.0, num = 4}   # evenly spaced, ends included
        [ci]                              # the short test form: settle, wingbeats, parameters, samples, fixed
        wingbeats = 1

    Free flight also takes ``offset`` (m), ``tilt_deg``, ``max_error`` (m), ``max_tilt_deg``.
    """
    from .scenario import load_toml

    data, c = load_toml(text, path)
    c.known(data, (), SWEEP_KEYS)
    over = c.table(data, (), "ci")
    c.known(over, ("ci",), CI_KEYS)

    def src(key: str) -> tuple[dict, tuple]:
        """The table and key path a setting comes from (the [ci] one when it overrides)."""
        return (over, ("ci",)) if ci and key in over else (data, ())

    sampling = c.string(data, (), "sampling", "grid", choices=SAMPLINGS)

    def values(table: dict, p: tuple, lhs: bool) -> dict[str, list[float]]:
        out = {}
        for k, v in table.items():
            try:
                _si_name(k)
            except ValueError as exc:
                raise c.fail(p + (k,), "unknown sweep parameter; " + str(exc).split("; ", 1)[-1]) from None
            if isinstance(v, dict) and not lhs:
                c.known(v, p + (k,), ("start", "stop", "num"))
                a = c.number(v, p + (k,), "start")
                b = c.number(v, p + (k,), "stop")
                n = c.number(v, p + (k,), "num", lo=1, integer=True)
                out[k] = [float(x) for x in np.linspace(a, b, n)]
            elif isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                   and math.isfinite(x) for x in v):
                if lhs and (len(v) != 2 or not v[0] < v[1]):
                    raise c.fail(p + (k,), f"lhs sampling takes a range [lo, hi] with lo < hi, got {v!r}")
                out[k] = [float(x) for x in v]
            else:
                want = "a range [lo, hi]" if lhs else "a non-empty list of numbers or {start, stop, num}"
                raise c.fail(p + (k,), f"must be {want}, got {v!r}")
            try:
                for x in out[k]:
                    _check_value(k, x)
            except ValueError as exc:
                raise c.fail(p + (k,), str(exc).split(": ", 1)[-1]) from None
        return out

    table, where = src("parameters")
    params = values(c.table(table, where, "parameters"), where + ("parameters",), sampling == "lhs")
    if not params:
        raise c.fail(where + ("parameters",), "no parameters to sweep")
    table, where = src("fixed")
    fixed_table = c.table(table, where, "fixed")
    fixed = {}
    for k, v in values({k: [v] if not isinstance(v, list) else v for k, v in fixed_table.items()},
                       where + ("fixed",), False).items():
        if len(v) != 1:
            raise c.fail(where + ("fixed", k), f"takes one number, got {fixed_table[k]!r}")
        fixed[k] = v[0]

    def num(key: str, default, **kw):
        table, where = src(key)
        return c.number(table, where, key, default, **kw)

    kwargs = dict(
        parameters=params, fixed=fixed, sampling=sampling,
        vehicle=c.string(data, (), "vehicle", "fmav"),
        aero=c.string(data, (), "aero", "quasi_steady", choices=AERO_TIERS),
        structure=c.string(data, (), "structure", "rigid", choices=STRUCTURES),
        mode=c.string(data, (), "mode", "clamped", choices=MODES),
        base=c.string(data, (), "base", "nominal", choices=("nominal", "trim")),
        engine=c.string(data, (), "engine", "local", choices=ENGINES),
        scheduler=c.string(data, (), "scheduler", "") or None,
        settle=num("settle", 1, lo=0, integer=True),
        wingbeats=num("wingbeats", 1, lo=1, integer=True),
        seed=num("seed", 0, lo=0, integer=True),
        offset=num("offset", 0.01, lo=0.0), tilt_deg=num("tilt_deg", 5.0, lo=0.0, hi=90.0),
        max_error=num("max_error", 0.1, positive=True), max_tilt_deg=num("max_tilt_deg", 60.0, positive=True),
    )
    if sampling == "lhs":
        if "samples" not in data and not (ci and "samples" in over):
            raise c.fail(("sampling",), "lhs sampling needs samples = N (the number of points)")
        kwargs["samples"] = num("samples", None, lo=1, integer=True)
    elif "samples" in data or (ci and "samples" in over):
        table, where = src("samples")
        raise c.fail(where + ("samples",), "only for sampling = \"lhs\"")
    try:
        spec = SweepSpec(**kwargs)
    except ValueError as exc:  # a cross-key rule (e.g. stiffness_scale without a flexible wing)
        msg = str(exc)
        key = next((k for k in ("stiffness_scale",) + tuple(params) if repr(k) in msg), None)
        table, where = src("parameters")
        raise c.fail(where + ("parameters", key) if key else (), msg) from None
    return c.string(data, (), "name", Path(path).stem), spec


def load_sweep(path: str | Path, ci: bool = False) -> tuple[str, SweepSpec]:
    """Read and validate a sweep file (see :func:`parse_sweep`)."""
    from .scenario import ScenarioError

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(str(path), None, None, f"cannot read: {exc.strerror}") from None
    return parse_sweep(text, str(path), ci=ci)


def shipped_sweeps() -> list[Path]:
    """The example sweep files shipped with the package."""
    return sorted((Path(__file__).parent / "scenarios" / "sweeps").glob("*.toml"))


# ------------------------------------------------------------------------------------ command line
def add_arguments(ap) -> None:
    """The options of ``fmav sweep`` / ``python -m fmav_mujoco.experiments.sweep``."""
    ap.add_argument("sweep", help="sweep file (.toml), see fmav_mujoco/experiments/sweep.py")
    ap.add_argument("--out", default=None, metavar="DIR", help="results folder (default sweeps/<name>)")
    ap.add_argument("--workers", type=int, default=MAX_WORKERS,
                    help=f"local processes (1 to {MAX_WORKERS}) or LocalCluster workers (default {MAX_WORKERS})")
    ap.add_argument("--engine", choices=ENGINES, default=None, help="local process pool or dask (default: the file's)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="Dask scheduler address (default: start a LocalCluster)")
    ap.add_argument("--aero", choices=AERO_TIERS, default=None, help="override the file's aero tier")
    ap.add_argument("--ci", action="store_true", help="the file's short [ci] form")


def run_cli(args, prog: str = "fmav sweep") -> int:
    """Run a sweep from parsed arguments: progress on stderr, the results table on stdout; Ctrl-C
    returns 130 and says how to resume."""
    progress = ProgressLine(sys.stderr)
    name, spec = load_sweep(args.sweep, ci=args.ci)
    if args.aero:
        spec = replace(spec, aero=args.aero)
    out = Path(args.out) if args.out else Path("sweeps") / name
    engine = args.engine or ("dask" if args.scheduler else spec.engine)
    try:
        report = run_sweep(spec, out, workers=args.workers, progress=progress, engine=engine, scheduler=args.scheduler)
    except KeyboardInterrupt:
        done = len([p for p in out.glob("*.json") if p.name != "sweep.json"])
        resume = " ".join([prog, str(args.sweep), "--out", str(out)] + (["--ci"] if args.ci else [])
                          + ([f"--aero {args.aero}"] if args.aero else [])
                          + ([f"--engine {args.engine}"] if args.engine else [])
                          + ([f"--scheduler {args.scheduler}"] if args.scheduler else []))
        print(f"\ninterrupted: {done} finished point{'s' if done != 1 else ''} kept in {out}; resume (only the "
              f"missing points are computed) with:\n  {resume}", file=sys.stderr, flush=True)
        return 130
    names = list(spec.parameters)
    cols = [("lift/weight", "mean_lift_over_weight", ".4f"), ("power, W", "mean_power", ".4g"),
            ("lift/power, N/W", "lift_per_power", ".4g")]
    if spec.mode == "free":
        cols += [("trim ampl., deg", "trim.stroke_amplitude_deg", ".2f"), ("max error, m", "max_position_error", ".3g"),
                 ("max tilt, deg", "max_tilt_deg", ".2f"), ("diverged", "diverged", "")]
    print("  ".join(f"{n:>22}" for n in names) + "".join(f"  {h:>15}" for h, _, _ in cols))
    for r in report.results:
        cells = []
        for _, key, fmt in cols:
            v = r
            for part in key.split("."):
                v = v.get(part) if isinstance(v, dict) else None
            cells.append(f"  {'-' if v is None else format(v, fmt) if fmt else str(v):>15}")
        print("  ".join(f"{r['values'][n]:>22.6g}" for n in names) + "".join(cells))
    print(f"{len(report.computed)} computed, {len(report.skipped)} reused, {report.wall_time:.1f} s; results in {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m fmav_mujoco.experiments.sweep SWEEP.toml [--out DIR] [--workers 2] [--engine local|dask] [--ci]``."""
    import argparse

    prog = "python -m fmav_mujoco.experiments.sweep"
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0])
    add_arguments(ap)
    args = ap.parse_args(argv)
    try:
        return run_cli(args, prog=prog)
    except (ValueError, RuntimeError) as exc:
        print(f"sweep: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
