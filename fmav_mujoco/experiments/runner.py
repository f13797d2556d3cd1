"""Fly a :class:`~.scenario.Scenario` and write its results folder (``fmav run``).

Results folder: ``states.csv`` (time, position, euler, velocity, body rates, set point, velocity set
point, and with obstacles the wing envelope's clearance), ``loads.csv`` (time, total aerodynamic
force, per-wing vertical force, applied gust force and torque), the same two tables as ``.parquet``
when pyarrow is importable (and ``[output] parquet`` is not false), ``summary.json``, ``flight.png``
and, with ``[output] rerun = true`` (or ``record=``), the rerun recording ``flight.rrd``. All SI (m,
rad, s, N, N m), world frame (z up), positions absolute (the start set point is in the summary).

Obstacles (``[arena]``, ``[[obstacles]]``) are added to a copy of the vehicle's MJCF (``mujoco.MjSpec``)
at positions relative to the start set point; a massless, non-colliding sphere of the wing's reach
(the task suite's wing envelope) rides on the body, and its distance to every obstacle
(``mj_geomDistance``) is the clearance; contacts of the body with obstacles are counted too.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import mujoco
import numpy as np

from ..control.controllers import HoverController, HoverGains
from ..control.trim import TrimResult, control_derivatives, trim_for_tier
from ..hover import disturbed_start
from ..kinematics import (I_PITCH_AMP, I_PITCH_OFF, I_PITCH_PHASE, I_SPLIT, I_STROKE_AMP, I_STROKE_OFF,
                          WingStroke)
from ..sim import Simulator
from ..vehicles import load
from ..control.wingbeat import MAX_REACH
from .scenario import Event, Scenario, ScenarioError

try:  # optional: Parquet copies of the tables
    import pyarrow as _pa
    import pyarrow.parquet as _pq
except ImportError:  # pragma: no cover - pyarrow ships with rerun-sdk, but stay optional
    _pa = _pq = None

__all__ = ["ScenarioResult", "run_scenario", "build_arena", "PARAM_INDEX", "STATE_COLUMNS", "LOAD_COLUMNS"]

#: WingStroke field -> column of Harmonic.params
PARAM_INDEX = {"stroke_amplitude": I_STROKE_AMP, "stroke_offset": I_STROKE_OFF, "split_cycle": I_SPLIT,
               "pitch_amplitude": I_PITCH_AMP, "pitch_phase": I_PITCH_PHASE, "pitch_offset": I_PITCH_OFF}
STATE_COLUMNS = ["t", "x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "p", "q", "r",
                 "setpoint_x", "setpoint_y", "setpoint_z", "setpoint_yaw", "setpoint_vx", "setpoint_vy",
                 "setpoint_vz"]
LOAD_COLUMNS = ["t", "fx", "fy", "fz", "fz_left", "fz_right", "gust_fx", "gust_fy", "gust_fz",
                "gust_tx", "gust_ty", "gust_tz"]


@dataclass
class ScenarioResult:
    """summary: the dict written to summary.json; out_dir: the results folder (or None); states, loads:
    the tables (columns ``state_columns`` / ``LOAD_COLUMNS``); recording: the .rrd file or None."""

    summary: dict
    out_dir: Path | None
    states: np.ndarray
    loads: np.ndarray
    state_columns: tuple[str, ...] = tuple(STATE_COLUMNS)
    recording: Path | None = None

    def column(self, name: str) -> np.ndarray:
        """One column of the states (or, failing that, the loads) table by name."""
        if name in self.state_columns:
            return self.states[:, self.state_columns.index(name)]
        if name in LOAD_COLUMNS:
            return self.loads[:, LOAD_COLUMNS.index(name)]
        raise ValueError(f"no column {name!r}; states: {self.state_columns}, loads: {LOAD_COLUMNS}")


class _Timeline:
    """Applies the scenario's events: set points at their time (next half wingbeat update reads them),
    gusts at every physics step, kinematic changes from the first downstroke start at or after their time."""

    def __init__(self, sim: Simulator, ctl: HoverController | None, events: list[Event], base: np.ndarray) -> None:
        self.sim, self.ctl = sim, ctl
        self.pending = [e for e in events if e.kind == "kinematics"]
        self.setpoint_events = [e for e in events if e.kind in ("setpoint", "velocity")]
        self._pos_ramp = self._yaw_ramp = self._vel_ramp = None  # (t0, duration, from, to)
        self.gusts = [e for e in events if e.kind == "gust"]
        self.base = base.copy()
        self.delta = np.zeros_like(base)
        self.active: list[tuple[Event, int]] = []  # (event, wingbeat it ends at, 0 = never)
        self.log: list[dict] = []
        self.setpoint0 = None if ctl is None else ctl.setpoint.copy()
        self._written: np.ndarray | None = None  # params as this callback left them
        self._added = np.zeros_like(base)
        for e in self.pending:
            row = base.copy()
            row[self._wings(e), PARAM_INDEX[e.parameter]] += e.change
            for w in self._wings(e):
                try:
                    WingStroke.from_row(row[w])
                except ValueError as exc:
                    raise ScenarioError(e.source, e.line, e.key,
                                        f"this change takes the trim wingbeat out of range: {exc}") from None
        sim.on_half_wingbeat.append(self)  # after the controller's callback
        if self.pending and self.pending[0].time <= 0.0:
            self._update(sim, True)  # changes at t = 0 fly from the first wingbeat

    def _wings(self, e: Event) -> list[int]:
        return {"left": [0], "right": [1], "both": [0, 1]}[e.wing]

    def setpoints(self) -> None:
        """Set-point and velocity events due by now, and the ramps under way (called before every
        physics step): the controller's position, yaw and velocity set points at this step's time."""
        sim, ctl = self.sim, self.ctl
        if ctl is None:
            return
        t = sim.time
        while self.setpoint_events and self.setpoint_events[0].time <= t + 1e-12:
            e = self.setpoint_events.pop(0)
            entry = {"type": e.kind, "time": e.time, "applied_at": t}
            if e.kind == "velocity":
                self._vel_ramp = (t, max(e.ramp, 0.0), ctl.velocity_setpoint.copy(), np.asarray(e.velocity, float))
                self._pos_ramp = None
                entry.update(velocity=list(e.velocity), ramp=e.ramp)
            else:
                if e.position is not None:
                    target = self.setpoint0 + np.asarray(e.position)
                    self._pos_ramp = (t, e.ramp, ctl.setpoint.copy(), target)
                    self._vel_ramp = None
                    ctl.velocity_setpoint[:] = 0.0
                    entry.update(position=list(e.position))
                if e.yaw is not None:
                    # the short way round (the controller wraps its heading error too): 170 -> -170 deg
                    # turns 20 deg, not 340
                    a = ctl.yaw_setpoint
                    self._yaw_ramp = (t, e.ramp, a, a + math.remainder(e.yaw - a, 2.0 * math.pi))
                    entry.update(yaw=e.yaw)
                entry.update(ramp=e.ramp)
            self.log.append(entry)
        dt = sim.dt
        if self._pos_ramp is not None:
            t0, T, a, b = self._pos_ramp
            u = 1.0 if T <= 0 else min(max((t - t0) / T, 0.0), 1.0)
            ctl.setpoint = a + u * (b - a)
            ctl.velocity_setpoint[:] = (b - a) / T if 0.0 < u < 1.0 else 0.0
            if u >= 1.0:
                self._pos_ramp = None
                ctl.velocity_setpoint[:] = 0.0
        if self._yaw_ramp is not None:
            t0, T, a, b = self._yaw_ramp
            u = 1.0 if T <= 0 else min(max((t - t0) / T, 0.0), 1.0)
            ctl.yaw_setpoint = a + u * (b - a)
            if u >= 1.0:
                self._yaw_ramp = None
        if self._vel_ramp is not None:
            t0, T, a, b = self._vel_ramp
            u = 1.0 if T <= 0 else min(max((t - t0) / T, 0.0), 1.0)
            ctl.velocity_setpoint[:] = a + u * (b - a)
        if self._vel_ramp is not None or (self._pos_ramp is None and np.any(ctl.velocity_setpoint)):
            ctl.setpoint = ctl.setpoint + ctl.velocity_setpoint * dt  # the point moves with its velocity

    def gust(self, t: float) -> np.ndarray:
        w = np.zeros(6)
        for e in self.gusts:
            if e.time <= t < e.time + e.duration:
                w[:3] += e.force
                w[3:] += e.torque
        return w

    def __call__(self, sim: Simulator) -> None:
        self._update(sim, round(2.0 * sim.phase) % 2 == 0)

    def _update(self, sim: Simulator, whole: bool) -> None:
        if whole:
            for e, end in list(self.active):
                if end and sim.wingbeat >= end:
                    self.active.remove((e, end))
                    self.delta[self._wings(e), PARAM_INDEX[e.parameter]] -= e.change
                    self.log.append({"type": "kinematics_end", "parameter": e.parameter, "wing": e.wing,
                                     "time": sim.time, "wingbeat": sim.wingbeat})
            while self.pending and self.pending[0].time <= sim.time + 1e-12:
                e = self.pending.pop(0)
                self.delta[self._wings(e), PARAM_INDEX[e.parameter]] += e.change
                self.active.append((e, sim.wingbeat + e.wingbeats if e.wingbeats else 0))
                self.log.append({"type": "kinematics", "parameter": e.parameter, "wing": e.wing, "change": e.change,
                                 "time": e.time, "applied_at": sim.time, "wingbeat": sim.wingbeat,
                                 "wingbeats": e.wingbeats})
        params = sim.kinematics.params
        if self.ctl is None:
            params[:] = self.base
        elif self._written is not None and np.array_equal(params, self._written):
            params -= self._added  # the controller skipped this update: do not add the change twice
        params += self.delta
        self._added = self.delta.copy()
        amp = np.clip(params[:, I_STROKE_AMP], 0.2, math.pi)
        lim = MAX_REACH - 0.5 * amp
        params[:, I_STROKE_AMP] = amp
        params[:, I_STROKE_OFF] = np.clip(params[:, I_STROKE_OFF], -lim, lim)
        params[:, I_SPLIT] = np.clip(params[:, I_SPLIT], 0.3, 0.7)
        self._written = params.copy()


def _trim_for(s: Scenario, progress: Callable[[str], None]) -> TrimResult:
    vehicle = load(s.vehicle)
    progress(f"trimming {vehicle.name} (body clamped) ...")
    return trim_for_tier(vehicle, aero=s.aero, progress=progress)


def _start_position(vehicle) -> np.ndarray:
    """The root body's position (m, world) at the vehicle's ``hover`` keyframe (the start set point)."""
    m = vehicle.model
    d = mujoco.MjData(m)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "hover")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(m, d, key)
    mujoco.mj_forward(m, d)
    root = int(m.body_rootid[m.body("wing_left").id])
    return d.xpos[root].copy()


@dataclass
class _ArenaModel:
    model: mujoco.MjModel
    data: mujoco.MjData
    obstacles: np.ndarray  # geom ids
    envelope: int          # geom id of the wing envelope sphere
    radius: float          # its radius, m


def build_arena(vehicle, s: Scenario, start: np.ndarray) -> _ArenaModel | None:
    """The vehicle's MJCF with the scenario's corridor walls and obstacles (positions relative to
    ``start``, m, world frame) and a wing-envelope sphere on the body; None without obstacles."""
    if s.arena.kind == "open" and not s.obstacles:
        return None
    spec = mujoco.MjSpec.from_file(str(vehicle.path))
    m0 = vehicle.model
    root_name = m0.body(int(m0.body_rootid[m0.body("wing_left").id])).name
    radius = float(abs(m0.body("wing_left").pos[1]) + vehicle.planform.length)  # the wing tip's reach
    spec.body(root_name).add_geom(name="scenario_envelope", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0],
                                  contype=0, conaffinity=0, group=5, density=0.0, rgba=[0, 0, 0, 0])
    names = []
    rgba = [0.55, 0.5, 0.45, 1.0]
    a = s.arena
    if a.kind == "corridor":
        for side, label in ((1.0, "left"), (-1.0, "right")):
            pos = start + np.array([a.entrance + 0.5 * a.length, a.centre_y + side * a.half_width, 0.0])
            pos[2] = 0.5 * a.height
            name = f"scenario_wall_{label}"
            spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos.tolist(),
                                    size=[0.5 * a.length, 0.5 * a.wall_thickness, 0.5 * a.height], rgba=rgba)
            names.append(name)
    kinds = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
             "sphere": mujoco.mjtGeom.mjGEOM_SPHERE}
    for i, o in enumerate(s.obstacles):
        name = f"scenario_obstacle_{i}"
        size = list(o.size) + [0.0] * (3 - len(o.size))
        spec.worldbody.add_geom(name=name, type=kinds[o.shape], pos=(start + np.asarray(o.position)).tolist(),
                                size=size, rgba=rgba)
        names.append(name)
    model = spec.compile()
    ids = np.array([model.geom(n).id for n in names], dtype=int)
    return _ArenaModel(model, mujoco.MjData(model), ids, model.geom("scenario_envelope").id, radius)


def _clearance(arena: _ArenaModel) -> tuple[float, bool]:
    """Smallest distance (m) from the wing envelope to any obstacle (negative: overlapping), and whether
    the body touches an obstacle (a MuJoCo contact)."""
    m, d = arena.model, arena.data
    best = math.inf
    for g in arena.obstacles:
        best = min(best, float(mujoco.mj_geomDistance(m, d, arena.envelope, int(g), 1.0, None)))
    touch = False
    if d.ncon:
        obs = set(arena.obstacles.tolist())
        for c in d.contact[:d.ncon]:
            if int(c.geom1) in obs or int(c.geom2) in obs:
                touch = True
                break
    return best, touch


def run_scenario(s: Scenario, out_dir: str | Path | None = None, trim_result: TrimResult | None = None,
                 progress: Callable[[str], None] | None = None, plot: bool = True,
                 record: str | Path | bool | None = None) -> ScenarioResult:
    """Trim (unless ``trim_result`` is given: it must be for the scenario's vehicle and tier), then fly.

    record: a rerun recording of the flight: a path, True (``flight.rrd`` in ``out_dir``), or None
    (the scenario's ``[output] rerun``). Deterministic: the same scenario and trim give the same numbers.
    """
    say = progress or (lambda msg: None)
    vehicle = load(s.vehicle)
    if record is None:
        record = s.rerun
    rrd = None
    if record:
        if record is True:
            if out_dir is None:
                raise ValueError("a rerun recording needs a results folder (out_dir) or a path")
            rrd = Path(out_dir) / "flight.rrd"
        else:
            rrd = Path(record)
        if out_dir is not None:
            Path(out_dir).mkdir(parents=True, exist_ok=True)
    if trim_result is None:
        trim_result = _trim_for(s, say)
    elif getattr(trim_result, "aero", s.aero) != s.aero:
        raise ValueError(f"the trim given is for the {trim_result.aero!r} tier, the scenario flies {s.aero!r}")
    elif trim_result.derivatives is None:
        control_derivatives(trim_result, vehicle)
    start = _start_position(vehicle)
    arena = build_arena(vehicle, s, start)
    shared = {} if arena is None else {"model": arena.model, "data": arena.data}
    sim = Simulator(vehicle, aero=s.aero, kinematics=trim_result.kinematics.replace(), **shared)
    setpoint = sim.data.xpos[sim.root_body_id].copy()
    _, quat = disturbed_start(0.0, math.degrees(s.tilt), tilt_axis=s.tilt_axis)
    sim.reset(position_world=setpoint + np.asarray(s.offset), quat_wxyz=quat)
    ctl = None
    if s.controller == "hover":
        ctl = HoverController(sim, trim_result, setpoint_world=setpoint, yaw_setpoint=0.0,
                              gains=HoverGains(**s.gains))
    tl = _Timeline(sim, ctl, s.events, trim_result.kinematics.params)
    root = sim.root_body_id
    d = sim.data
    n_total = int(round(s.duration / sim.dt))
    states: list[list[float]] = []
    loads: list[list[float]] = []
    wa = sim.loads.wing_array
    lift_sum = 0.0
    dev_max = tilt_max = 0.0
    min_clear, contact_steps, first_contact = math.inf, 0, None
    report = max(1, n_total // 10)
    rec = None
    if rrd is not None:
        from ..viz.recorder import FlightRecorder, _geom_archetype

        rec = FlightRecorder(sim, rrd, description=f"`fmav run`: scenario {s.name} ({s.aero}). {s.description}")
        if arena is not None:
            m = sim.model
            for g in arena.obstacles:
                arch = _geom_archetype(int(m.geom_type[g]), m.geom_size[g], m.geom_pos[g], m.geom_quat[g],
                                       m.geom_rgba[g])
                if arch is not None:
                    rec.rec.log(f"world/obstacles/{m.geom(int(g)).name}", arch, static=True)
    t0 = time.perf_counter()

    def sample(gust: np.ndarray, clear: float | None = None) -> None:
        """One row of states and loads; clear: this step's clearance if already computed."""
        b = sim.body
        sp = setpoint if ctl is None else ctl.setpoint
        yaw_sp = 0.0 if ctl is None else ctl.yaw_setpoint
        vsp = np.zeros(3) if ctl is None else ctl.velocity_setpoint
        row = [sim.time, *b.position_world, *b.euler, *b.velocity_world, *b.angular_velocity_body, *sp, yaw_sp, *vsp]
        if arena is not None:
            row.append(_clearance(arena)[0] if clear is None else clear)
        states.append(row)
        f = wa[:, 0:3].sum(axis=0)
        loads.append([sim.time, *f, wa[0, 2], wa[1, 2], *gust])

    def scalars() -> dict[str, float]:
        sp = setpoint if ctl is None else ctl.setpoint
        out = {f"setpoint/{a}": float(v) for a, v in zip("xyz", sp)}
        out["setpoint/yaw_deg"] = math.degrees(0.0 if ctl is None else ctl.yaw_setpoint)
        return out

    gust = np.zeros(6)
    sample(gust)
    if rec is not None:
        rec.record(scalars())
    for k in range(n_total):
        tl.setpoints()
        gust = tl.gust(sim.time)
        d.xfrc_applied[root] = gust
        sim.step()
        lift_sum += wa[:, 2].sum()
        clear = None
        if arena is not None:
            clear, touch = _clearance(arena)
            min_clear = min(min_clear, clear)
            if touch or clear < 0.0:
                contact_steps += 1
                if first_contact is None:
                    first_contact = sim.time
        if rec is not None:
            rec.record(scalars())
        if (k + 1) % s.sample_every == 0 or k + 1 == n_total:
            sample(gust, clear)
            sp = setpoint if ctl is None else ctl.setpoint
            b = sim.body
            dev_max = max(dev_max, float(np.linalg.norm(b.position_world - sp)))
            e = b.euler
            tilt_max = max(tilt_max, abs(float(e[0])), abs(float(e[1])))
        if (k + 1) % report == 0:
            say(f"  t = {sim.time:5.2f} s  {100 * (k + 1) / n_total:5.1f} %  wingbeats {sim.wingbeat}")
    d.xfrc_applied[root] = 0.0
    wall = time.perf_counter() - t0
    if rec is not None:
        rec.close()
    S = np.array(states)
    L = np.array(loads)
    cols = tuple(STATE_COLUMNS + (["clearance"] if arena is not None else []))
    final_sp = setpoint if ctl is None else ctl.setpoint
    period = 1.0 / sim.kinematics.frequency
    i0 = int(np.searchsorted(S[:, 0], S[-1, 0] - period - 1e-9))
    mean_v = (S[-1, 1:4] - S[i0, 1:4]) / max(S[-1, 0] - S[i0, 0], 1e-12)
    summary = {
        "name": s.name, "source": Path(s.source).name, "vehicle": vehicle.name, "aero": s.aero,
        "controller": s.controller, "duration_s": sim.time, "wingbeats": sim.wingbeat, "physics_steps": n_total,
        "wall_time_s": wall, "wingbeats_per_second": sim.wingbeat / wall if wall > 0 else None,
        "final_position_error_m": float(np.linalg.norm(S[-1, 1:4] - final_sp)),
        "max_position_error_m": dev_max, "max_tilt_rad": tilt_max,
        "final_velocity_m_s": float(np.linalg.norm(S[-1, 7:10])),
        "final_velocity_world_m_s": S[-1, 7:10].tolist(),
        "final_wingbeat_mean_velocity_m_s": mean_v.tolist(),
        "final_euler_rad": S[-1, 4:7].tolist(), "final_yaw_setpoint_rad": float(S[-1, 16]),
        "max_forward_speed_m_s": float(S[:, 7].max()),
        "mean_lift_over_weight": lift_sum / max(n_total, 1) / vehicle.weight,
        "start_setpoint_m": setpoint.tolist(), "final_setpoint_m": np.asarray(final_sp).tolist(),
        "final_position_m": S[-1, 1:4].tolist(),
        "events": tl.log + [{"type": "gust", "time": e.time, "duration": e.duration, "force": list(e.force),
                             "torque": list(e.torque)} for e in tl.gusts],
        "trim": {"parameters": {k: float(v) for k, v in trim_result.parameters.items()},
                 "lift_to_weight": trim_result.lift_to_weight},
    }
    if arena is not None:
        summary["arena"] = {"kind": s.arena.kind, "obstacles": int(arena.obstacles.size),
                            "envelope_radius_m": arena.radius, "min_clearance_m": min_clear,
                            "contact": contact_steps > 0, "contact_steps": contact_steps,
                            "first_contact_s": first_contact}
    out = None
    files: list[str] = []
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        for name, cols_, arr in (("states", cols, S), ("loads", tuple(LOAD_COLUMNS), L)):
            with open(out / f"{name}.csv", "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(cols_)
                w.writerows([[f"{v:.9g}" for v in row] for row in arr])
            files.append(f"{name}.csv")
            if s.parquet and _pq is not None:
                table = _pa.table({c: _pa.array(arr[:, i], type=_pa.float64()) for i, c in enumerate(cols_)})
                _pq.write_table(table, out / f"{name}.parquet")
                files.append(f"{name}.parquet")
        if plot:
            _plot(S, L, s, out / "flight.png", vehicle.weight, cols, period)
            files.append("flight.png")
        if rrd is not None:
            files.append(str(rrd.name if rrd.parent == out else rrd))
        summary["files"] = files
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    elif rrd is not None:
        summary["files"] = [str(rrd)]
    return ScenarioResult(summary=summary, out_dir=out, states=S, loads=L, state_columns=cols, recording=rrd)


def _plot(S: np.ndarray, L: np.ndarray, s: Scenario, path: Path, weight: float, cols=tuple(STATE_COLUMNS),
          period: float | None = None) -> None:
    """flight.png: position, attitude, velocity (its running mean over one wingbeat ``period``, s),
    each with its set point dashed, force / weight and, with obstacles, the wing envelope's clearance."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = S[:, 0]
    clear = "clearance" in cols
    fig, ax = plt.subplots(5 if clear else 4, 1, figsize=(8, 11 if clear else 9.5), sharex=True)
    for i, (lab, col) in enumerate(zip("xyz", ("C0", "C1", "C2"))):
        ax[0].plot(t, 100 * (S[:, 1 + i] - S[0, 13 + i]), col, label=lab)
        ax[0].plot(t, 100 * (S[:, 13 + i] - S[0, 13 + i]), col, ls="--", lw=0.8)
        ax[2].plot(t, _running_mean(S[:, 7 + i], t, period), col, label=f"v{lab}")
        ax[2].plot(t, S[:, 17 + i], col, ls="--", lw=0.8)
    ax[0].set_ylabel("position from start set point, cm\n(-- set point)")
    ax[0].legend(loc="upper right")
    for i, lab in enumerate(("roll", "pitch", "yaw")):
        ax[1].plot(t, np.degrees(S[:, 4 + i]), f"C{i}", label=lab)
    ax[1].plot(t, np.degrees(S[:, 16]), "C2", ls="--", lw=0.8)
    ax[1].set_ylabel("attitude, deg\n(-- yaw set point)")
    ax[1].legend(loc="upper right")
    ax[2].set_ylabel("wingbeat-mean velocity,\nm/s (world; -- set point)")
    ax[2].legend(loc="upper right")
    ax[3].plot(L[:, 0], L[:, 3] / weight, lw=0.6, label="F_z / weight")
    gust = np.linalg.norm(L[:, 6:9], axis=1)
    if gust.any():
        ax[3].plot(L[:, 0], gust / weight, label="|gust| / weight")
    ax[3].set_ylabel("force / weight")
    ax[3].legend(loc="upper right")
    if clear:
        ax[4].plot(t, 100 * S[:, cols.index("clearance")], "C3")
        ax[4].axhline(0.0, color="k", lw=0.8)
        ax[4].set_ylabel("wing envelope clearance\nto obstacles, cm")
    ax[-1].set_xlabel("t, s")
    for e in s.events:
        for a in ax:
            a.axvline(e.time, color="0.6", lw=0.6, ls=":")
    fig.suptitle(f"{s.name} ({s.aero})")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _running_mean(x: np.ndarray, t: np.ndarray, period: float | None) -> np.ndarray:
    """Centred running mean of x over one period (s) of the samples at times t; x itself without a period."""
    if not period or len(t) < 3:
        return x
    n = int(round(period / max(float(np.median(np.diff(t))), 1e-12)))
    if n < 2 or n > len(x):
        return x
    c = np.convolve(x, np.ones(n) / n, mode="same")
    h = n // 2
    c[:h], c[len(c) - h:] = np.nan, np.nan  # not a whole wingbeat there
    return c
