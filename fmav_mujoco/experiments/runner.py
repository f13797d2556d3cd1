"""Fly a :class:`~.scenario.Scenario` and write its results folder (``fmav run``).

Results folder: ``states.csv`` (time, position, euler, velocity, body rates, set point),
``loads.csv`` (time, total aerodynamic force, per-wing vertical force, applied gust force and
torque), ``summary.json`` and ``flight.png``. All SI (m, rad, s, N, N m).
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..control.controllers import HoverController, HoverGains
from ..control.trim import TrimResult, control_derivatives, refine_trim, trim
from ..hover import disturbed_start
from ..kinematics import (I_PITCH_AMP, I_PITCH_OFF, I_PITCH_PHASE, I_SPLIT, I_STROKE_AMP, I_STROKE_OFF,
                          WingStroke)
from ..sim import Simulator
from ..vehicles import load
from ..control.wingbeat import MAX_REACH
from .scenario import Event, Scenario, ScenarioError

__all__ = ["ScenarioResult", "run_scenario", "PARAM_INDEX"]

#: WingStroke field -> column of Harmonic.params
PARAM_INDEX = {"stroke_amplitude": I_STROKE_AMP, "stroke_offset": I_STROKE_OFF, "split_cycle": I_SPLIT,
               "pitch_amplitude": I_PITCH_AMP, "pitch_phase": I_PITCH_PHASE, "pitch_offset": I_PITCH_OFF}
STATE_COLUMNS = ["t", "x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "p", "q", "r",
                 "setpoint_x", "setpoint_y", "setpoint_z", "setpoint_yaw"]
LOAD_COLUMNS = ["t", "fx", "fy", "fz", "fz_left", "fz_right", "gust_fx", "gust_fy", "gust_fz",
                "gust_tx", "gust_ty", "gust_tz"]


@dataclass
class ScenarioResult:
    """summary: the dict written to summary.json; out_dir: the results folder (or None)."""

    summary: dict
    out_dir: Path | None
    states: np.ndarray
    loads: np.ndarray


class _Timeline:
    """Applies the scenario's events: set points at their time (next half wingbeat update reads them),
    gusts at every physics step, kinematic changes from the first downstroke start at or after their time."""

    def __init__(self, sim: Simulator, ctl: HoverController | None, events: list[Event], base: np.ndarray) -> None:
        self.sim, self.ctl = sim, ctl
        self.pending = [e for e in events if e.kind == "kinematics"]
        self.setpoint_events = [e for e in events if e.kind == "setpoint"]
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
        """Set-point events due by now (called before every physics step)."""
        sim = self.sim
        while self.setpoint_events and self.setpoint_events[0].time <= sim.time + 1e-12:
            e = self.setpoint_events.pop(0)
            if e.position is not None:
                self.ctl.setpoint = self.setpoint0 + np.asarray(e.position)
            if e.yaw is not None:
                self.ctl.yaw_setpoint = e.yaw
            self.log.append({"type": "setpoint", "time": e.time, "applied_at": sim.time})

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
    if s.aero == "vortex":
        start = trim(vehicle, aero="quasi_steady")
        result = refine_trim(start, vehicle, aero="vortex", progress=progress)
        control_derivatives(result, vehicle, step=math.radians(4.0), settle=2, wingbeats=2)
    else:
        result = trim(vehicle, aero=s.aero)
        control_derivatives(result, vehicle)
    return result


def run_scenario(s: Scenario, out_dir: str | Path | None = None, trim_result: TrimResult | None = None,
                 progress: Callable[[str], None] | None = None, plot: bool = True) -> ScenarioResult:
    """Trim (unless ``trim_result`` is given: it must be for the scenario's vehicle and tier), then fly.

    Deterministic: the same scenario and trim give the same numbers.
    """
    say = progress or (lambda msg: None)
    vehicle = load(s.vehicle)
    if trim_result is None:
        trim_result = _trim_for(s, say)
    elif getattr(trim_result, "aero", s.aero) != s.aero:
        raise ValueError(f"the trim given is for the {trim_result.aero!r} tier, the scenario flies {s.aero!r}")
    elif trim_result.derivatives is None:
        control_derivatives(trim_result, vehicle)
    sim = Simulator(vehicle, aero=s.aero, kinematics=trim_result.kinematics.replace())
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
    report = max(1, n_total // 10)
    t0 = time.perf_counter()

    def sample(gust: np.ndarray) -> None:
        b = sim.body
        sp = setpoint if ctl is None else ctl.setpoint
        yaw_sp = 0.0 if ctl is None else ctl.yaw_setpoint
        states.append([sim.time, *b.position_world, *b.euler, *b.velocity_world, *b.angular_velocity_body,
                       *sp, yaw_sp])
        f = wa[:, 0:3].sum(axis=0)
        loads.append([sim.time, *f, wa[0, 2], wa[1, 2], *gust])

    gust = np.zeros(6)
    sample(gust)
    for k in range(n_total):
        tl.setpoints()
        gust = tl.gust(sim.time)
        d.xfrc_applied[root] = gust
        sim.step()
        lift_sum += wa[:, 2].sum()
        if (k + 1) % s.sample_every == 0 or k + 1 == n_total:
            sample(gust)
            sp = setpoint if ctl is None else ctl.setpoint
            b = sim.body
            dev_max = max(dev_max, float(np.linalg.norm(b.position_world - sp)))
            e = b.euler
            tilt_max = max(tilt_max, abs(float(e[0])), abs(float(e[1])))
        if (k + 1) % report == 0:
            say(f"  t = {sim.time:5.2f} s  {100 * (k + 1) / n_total:5.1f} %  wingbeats {sim.wingbeat}")
    d.xfrc_applied[root] = 0.0
    wall = time.perf_counter() - t0
    S = np.array(states)
    L = np.array(loads)
    final_sp = setpoint if ctl is None else ctl.setpoint
    summary = {
        "name": s.name, "source": Path(s.source).name, "vehicle": vehicle.name, "aero": s.aero,
        "controller": s.controller, "duration_s": sim.time, "wingbeats": sim.wingbeat, "physics_steps": n_total,
        "wall_time_s": wall, "wingbeats_per_second": sim.wingbeat / wall if wall > 0 else None,
        "final_position_error_m": float(np.linalg.norm(S[-1, 1:4] - final_sp)),
        "max_position_error_m": dev_max, "max_tilt_rad": tilt_max,
        "final_velocity_m_s": float(np.linalg.norm(S[-1, 7:10])),
        "mean_lift_over_weight": lift_sum / max(n_total, 1) / vehicle.weight,
        "start_setpoint_m": setpoint.tolist(), "final_setpoint_m": np.asarray(final_sp).tolist(),
        "events": tl.log + [{"type": "gust", "time": e.time, "duration": e.duration, "force": list(e.force),
                             "torque": list(e.torque)} for e in tl.gusts],
        "trim": {"parameters": {k: float(v) for k, v in trim_result.parameters.items()},
                 "lift_to_weight": trim_result.lift_to_weight},
    }
    out = None
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        for name, cols, arr in (("states.csv", STATE_COLUMNS, S), ("loads.csv", LOAD_COLUMNS, L)):
            with open(out / name, "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(cols)
                w.writerows([[f"{v:.9g}" for v in row] for row in arr])
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        if plot:
            _plot(S, L, s, out / "flight.png", vehicle.weight)
    return ScenarioResult(summary=summary, out_dir=out, states=S, loads=L)


def _plot(S: np.ndarray, L: np.ndarray, s: Scenario, path: Path, weight: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = S[:, 0]
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for i, (lab, col) in enumerate(zip("xyz", ("C0", "C1", "C2"))):
        ax[0].plot(t, 100 * (S[:, 1 + i] - S[0, 13 + i]), col, label=lab)
        ax[0].plot(t, 100 * (S[:, 13 + i] - S[0, 13 + i]), col, ls="--", lw=0.8)
    ax[0].set_ylabel("position from start set point, cm\n(-- set point)")
    ax[0].legend(loc="upper right")
    for i, lab in enumerate(("roll", "pitch", "yaw")):
        ax[1].plot(t, np.degrees(S[:, 4 + i]), label=lab)
    ax[1].set_ylabel("attitude, deg")
    ax[1].legend(loc="upper right")
    ax[2].plot(L[:, 0], L[:, 3] / weight, lw=0.6, label="F_z / weight")
    gust = np.linalg.norm(L[:, 6:9], axis=1)
    if gust.any():
        ax[2].plot(L[:, 0], gust / weight, label="|gust| / weight")
    ax[2].set_ylabel("force / weight")
    ax[2].set_xlabel("t, s")
    ax[2].legend(loc="upper right")
    for e in s.events:
        for a in ax:
            a.axvline(e.time, color="0.6", lw=0.6, ls=":")
    fig.suptitle(f"{s.name} ({s.aero})")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
