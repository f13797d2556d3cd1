"""Write a flight to a rerun recording (.rrd), entity layout of DESIGN 9.

Entities: ``world`` (z up), ``world/body`` (Transform3D + ellipsoid), ``world/body/wing_<side>``
(Transform3D relative to the body, outline and strip chords as LineStrips3D in the wing frame),
``world/forces/wing_<side>`` and ``world/forces/total`` (Arrows3D from each hinge / the CoM, scaled
by ``force_scale`` m/N), ``plots/...`` (Scalars: altitude, roll/pitch/yaw, lift/weight, per-wing
vertical force, joint angles and tracking error). Timelines ``sim_time`` (duration) and ``step``,
``wingbeat`` as a sequence. Log time is disabled, so the same flight gives the same file contents.
Bulk data go through ``send_columns``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..sim import Simulator
from .flightlog import FlightLog

__all__ = ["write_rrd", "xyzw", "check_writable"]


def xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo's wxyz quaternions (..., 4) as rerun's xyzw."""
    q = np.asarray(quat_wxyz)
    return np.concatenate([q[..., 1:4], q[..., 0:1]], axis=-1)


def check_writable(path: str | Path) -> Path:
    """Fail early, with a clear message, if ``path`` cannot be written."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"cannot write {path}: folder {parent} does not exist")
    if path.is_dir():
        raise ValueError(f"cannot write {path}: it is a folder")
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ValueError(f"cannot write {path}: permission denied")
    return path


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def _quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    qv = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)
    conj = q * np.array([1.0, -1.0, -1.0, -1.0])
    return _quat_mul(_quat_mul(q, qv), conj)[..., 1:4]


def write_rrd(log: FlightLog, path: str | Path, application_id: str = "fmav_mujoco", force_scale: float = 1.0,
              extra_scalars: dict[str, tuple[np.ndarray, np.ndarray]] | None = None) -> Path:
    """Write the logged flight to ``path``; returns the path.

    extra_scalars: {entity under plots/: (times s, values)} logged as further time series (for
    example controller channels sampled once per update).
    """
    path = check_writable(path)
    sim: Simulator = log.sim
    a = log.arrays()
    if len(log) == 0:
        raise ValueError("the flight log is empty: nothing to write")
    rec = rr.RecordingStream(application_id, recording_id=f"{application_id}-{sim.vehicle.name}")
    rec.set_log_time_enabled(False)
    blueprint = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="3-D"),
            rrb.Vertical(rrb.TimeSeriesView(origin="/plots/position", name="altitude"),
                         rrb.TimeSeriesView(origin="/plots/attitude", name="attitude"),
                         rrb.TimeSeriesView(origin="/plots/forces", name="forces"),
                         rrb.TimeSeriesView(origin="/plots/joints", name="joints")),
            column_shares=[3, 2],
        )
    )
    rec.save(str(path), default_blueprint=blueprint)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    m = sim.model
    body_geom = [g for g in range(m.ngeom) if m.geom_bodyid[g] == sim.root_body_id and m.geom_type[g] == 4]
    if body_geom:
        rec.log("world/body/geometry", rr.Ellipsoids3D(half_sizes=[m.geom_size[body_geom[0]]],
                                                          centers=[m.geom_pos[body_geom[0]]],
                                                          colors=[[110, 95, 80]], fill_mode="solid"), static=True)
    outline = sim.vehicle.planform.outline
    outline3 = np.column_stack([outline, np.zeros(len(outline))])
    outline3 = np.vstack([outline3, outline3[:1]])
    strips = sim.strips
    chords = [np.stack([le, te]) for le, te in zip(strips.leading_edge_point, strips.trailing_edge_point)]
    for side in sim.sides:
        rec.log(f"world/body/wing_{side}/outline", rr.LineStrips3D([outline3], colors=[[80, 140, 230]],
                                                                   radii=[0.0004]), static=True)
        rec.log(f"world/body/wing_{side}/strips", rr.LineStrips3D(chords, colors=[[160, 190, 240]], radii=[0.0002]),
                static=True)
    idx = [rr.TimeColumn("sim_time", duration=a["time"]), rr.TimeColumn("step", sequence=a["step"]),
           rr.TimeColumn("wingbeat", sequence=a["wingbeat"])]
    rec.send_columns("world/body", indexes=idx,
                     columns=rr.Transform3D.columns(translation=a["body_pos"], quaternion=xyzw(a["body_quat"])))
    # wing transforms relative to the body
    inv = a["body_quat"] * np.array([1.0, -1.0, -1.0, -1.0])
    for i, side in enumerate(sim.sides):
        rel_q = _quat_mul(inv, a["wing_quat"][:, i])
        rel_p = _quat_rotate(inv, a["wing_pos"][:, i] - a["body_pos"])
        rec.send_columns(f"world/body/wing_{side}", indexes=idx,
                         columns=rr.Transform3D.columns(translation=rel_p, quaternion=xyzw(rel_q)))
        rec.send_columns(f"world/forces/wing_{side}", indexes=idx,
                         columns=rr.Arrows3D.columns(origins=a["wing_pos"][:, i],
                                                     vectors=a["wing_force"][:, i] * force_scale,
                                                     colors=np.tile([[230, 120, 40]], (len(log), 1))))
    rec.send_columns("world/forces/total", indexes=idx,
                     columns=rr.Arrows3D.columns(origins=a["body_pos"], vectors=a["total_force"] * force_scale,
                                                 colors=np.tile([[220, 40, 40]], (len(log), 1))))
    weight = sim.vehicle.weight
    series = {
        "position/altitude": a["body_pos"][:, 2],
        "position/x": a["body_pos"][:, 0],
        "position/y": a["body_pos"][:, 1],
        "attitude/roll_deg": np.degrees(a["euler"][:, 0]),
        "attitude/pitch_deg": np.degrees(a["euler"][:, 1]),
        "attitude/yaw_deg": np.degrees(a["euler"][:, 2]),
        "forces/lift_over_weight": a["total_force"][:, 2] / weight,
    }
    for i, side in enumerate(sim.sides):
        series[f"forces/vertical_{side}_N"] = a["wing_force"][:, i, 2]
        for j, name in enumerate(("stroke", "deviation", "pitch")):
            series[f"joints/{name}_{side}_deg"] = np.degrees(a["joint"][:, i, j])
            series[f"joints/{name}_{side}_error_deg"] = np.degrees(a["joint_ref"][:, i, j] - a["joint"][:, i, j])
    for name, values in series.items():
        rec.send_columns(f"plots/{name}", indexes=idx, columns=rr.Scalars.columns(scalars=values))
    for name, (times, values) in (extra_scalars or {}).items():
        rec.send_columns(f"plots/{name}", indexes=[rr.TimeColumn("sim_time", duration=np.asarray(times))],
                         columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))
    rec.flush()
    rec.disconnect()
    return path
