"""The hover flight: trim, then fly closed loop from a small initial disturbance (what ``fmav demo`` runs)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .control.controllers import HoverController, HoverGains
from .control.trim import TrimResult, control_derivatives, trim_for_tier
from .sim import Simulator
from .vehicles import VehicleSpec, load

__all__ = ["HoverResult", "fly_hover", "disturbed_start"]


@dataclass
class HoverResult:
    """Outcome of a closed-loop hover.

    Attributes:
        sim: the simulator after the flight; controller: the :class:`HoverController`; trim.
        setpoint_world: (3,) m. duration: simulated s; wall_time: s (flight only).
        max_deviation, rms_deviation: position error from the set point, m.
        mean_lift_over_weight: mean vertical aerodynamic force over the flight / weight.
        max_tilt: largest roll or pitch, rad.
        log: the :class:`~fmav_mujoco.viz.flightlog.FlightLog` if one was kept; recorder: the
            recorder made by ``recorder_factory`` (not closed), if any.
    """

    sim: Simulator
    controller: HoverController
    trim: TrimResult
    setpoint_world: np.ndarray
    duration: float
    wall_time: float
    max_deviation: float
    rms_deviation: float
    mean_lift_over_weight: float
    max_tilt: float
    log: object = field(default=None)
    recorder: object = field(default=None)

    @property
    def wingbeats(self) -> int:
        return self.sim.wingbeat

    @property
    def wingbeats_per_second(self) -> float:
        return self.sim.wingbeat / self.wall_time if self.wall_time > 0 else math.inf


def disturbed_start(offset_m: float = 0.01, tilt_deg: float = 5.0, direction=(1.0, 0.0, 0.0),
                    tilt_axis=(1.0, 1.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """(position offset (3,) m, quaternion wxyz) of a start ``offset_m`` away and tilted ``tilt_deg``."""
    d = np.asarray(direction, dtype=float)
    ax = np.asarray(tilt_axis, dtype=float)
    ang = math.radians(tilt_deg)
    return (offset_m * d / np.linalg.norm(d),
            np.concatenate([[math.cos(ang / 2)], math.sin(ang / 2) * ax / np.linalg.norm(ax)]))


def fly_hover(
    vehicle: VehicleSpec | str = "fmav",
    duration: float = 5.0,
    aero: str = "quasi_steady",
    offset_m: float = 0.01,
    tilt_deg: float = 5.0,
    direction=(1.0, 0.0, 0.0),
    tilt_axis=(1.0, 1.0, 0.0),
    gains: HoverGains | None = None,
    trim_result: TrimResult | None = None,
    log_every: int | None = None,
    progress: Callable[[str], None] | None = None,
    structure=None,
    recorder_factory: Callable[[Simulator], object] | None = None,
) -> HoverResult:
    """Trim the vehicle (clamped), then hover closed loop for ``duration`` s from a disturbed start.

    log_every: keep a :class:`FlightLog` sample every k steps (None: no log).
    progress: callable(str) receiving progress lines.
    structure: None/"rigid" or "flexible" wings (used for the trim too, unless trim_result is given).
    recorder_factory: f(sim) -> recorder (e.g. a :class:`~fmav_mujoco.viz.recorder.FlightRecorder`),
        called once the vehicle sits at its disturbed start; its ``record()`` runs then and after every
        physics step. The caller closes it (``result.recorder``); on an exception it is closed here.
    """
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration = {duration!r} s must be positive")
    vehicle = vehicle if isinstance(vehicle, VehicleSpec) else load(vehicle)
    say = progress or (lambda s: None)
    if trim_result is None:
        tiers = "quasi_steady, then vortex" if aero == "vortex" else aero
        say(f"trimming {vehicle.name} ({tiers}) with the body clamped, then its control derivatives ...")
        trim_result = trim_for_tier(vehicle, aero=aero, structure=structure, progress=say)
    elif trim_result.derivatives is None:
        control_derivatives(trim_result, vehicle)
    sim = Simulator(vehicle, aero=aero, kinematics=trim_result.kinematics.replace(), structure=structure)
    setpoint = sim.data.xpos[sim.root_body_id].copy()
    offset, quat = disturbed_start(offset_m, tilt_deg, direction, tilt_axis)
    sim.reset(position_world=setpoint + offset, quat_wxyz=quat)
    ctl = HoverController(sim, trim_result, setpoint_world=setpoint, yaw_setpoint=0.0, gains=gains)
    log = None
    if log_every:
        from .viz.flightlog import FlightLog

        log = FlightLog(sim, every=log_every)
        log.record()
    recorder = recorder_factory(sim) if recorder_factory is not None else None
    if recorder is not None:
        recorder.record()
    n_total = int(round(duration / sim.dt))
    chunk = max(1, sim.steps_per_wingbeat)
    dev_max = 0.0
    dev_sq = 0.0
    n_dev = 0
    lift_sum = 0.0
    tilt = 0.0
    report_every = max(1, n_total // 10)
    next_report = report_every
    t0 = time.perf_counter()
    done = 0
    root = sim.root_body_id
    try:
        while done < n_total:
            n = min(chunk, n_total - done)
            for _ in range(n):
                sim.step()
                lift_sum += sim.loads.wing_array[:, 2].sum()
                if log is not None:
                    log.record()
                if recorder is not None:
                    recorder.record()
            done += n
            err = np.linalg.norm(sim.data.xpos[root] - setpoint)
            dev_max = max(dev_max, err)
            dev_sq += err * err
            n_dev += 1
            e = sim.body.euler
            tilt = max(tilt, abs(e[0]), abs(e[1]))
            if done >= next_report or done == n_total:
                wall = time.perf_counter() - t0
                say(f"  t = {sim.time:5.2f} s  {100 * done / n_total:5.1f} %  wingbeats {sim.wingbeat:4d}  "
                    f"|error| {100 * err:5.2f} cm  ({sim.wingbeat / wall:6.1f} wingbeats/s)")
                next_report += report_every
    except BaseException:
        if recorder is not None:
            recorder.close()  # keep what was recorded up to the failure
        raise
    wall = time.perf_counter() - t0
    return HoverResult(sim=sim, controller=ctl, trim=trim_result, setpoint_world=setpoint, duration=sim.time,
                       wall_time=wall, max_deviation=dev_max, rms_deviation=math.sqrt(dev_sq / max(n_dev, 1)),
                       mean_lift_over_weight=lift_sum / n_total / vehicle.weight, max_tilt=tilt, log=log,
                       recorder=recorder)
