"""One rerun recorder for every flight: Simulator runs, dm-control tasks and experiments (DESIGN 9).

Usage::

    sim = Simulator("fmav", aero="vortex", clamp_body=True)
    with FlightRecorder(sim, "flight.rrd") as rec:   # the path is checked here, before any flying
        rec.record()                                 # the initial state
        for _ in range(400):
            sim.step()
            rec.record()                             # or rec.step(400)

In a dm-control task, :func:`record_environment` calls ``rec.record()`` after every physics sub-step
(composer's ``after_substep`` extra hook) and ``rec.add_scalars({"reward/upright": ..., ...})`` after
every control step.

Frames and units: SI throughout; ``world`` is MuJoCo's world frame (z up). ``world/body`` carries the
root body's pose (MuJoCo body frame: x forward, y left, z up), ``world/body/wing_<side>`` each wing
frame relative to the body (origin at the hinge, x_w along the span, y_w toward the leading edge),
so the geometry logged once under them (MJCF geoms as primitives, wing outline and strip chords in
the wing frame) moves with them.

Entities (timelines ``sim_time`` (duration), ``step`` (physics step index, ``round(time / dt)``) and
``wingbeat`` (sequence) on every row):

* ``world/body``, ``world/body/wing_<side>``: Transform3D; ``.../geometry/<geom>``: Ellipsoids3D,
  Boxes3D, Capsules3D or Cylinders3D (static); ``world/body/wing_<side>/outline``, ``/strips`` (each
  strip's chord, an arc about the hinge for radial strips) and, with the vortex tier, ``/sections``
  (the straight 2-D plates it solves, through each strip's mid-chord point): LineStrips3D (static,
  wing frame).
* ``world/wake/<side>``: Points3D of every free vortex of the vortex tier (world frame, m), mapped
  from its section plane back to 3-D (``VortexAero.wake_world``); class ids bin the circulation on a
  diverging scale (blue clockwise, white ~0, red counter-clockwise in the section plane, i.e. about
  minus the span axis) clipped at +-``gamma_ref``, the legend is the AnnotationContext on
  ``world/wake`` and the ``legend`` TextDocument; radius grows with sqrt(|Gamma|). The exact
  circulations ride along as an ``AnyValues`` ``gamma`` column (m^2/s, float32).
* ``section/vortices`` (Points2D) and ``section/plate`` (LineStrips2D): one chosen strip's section
  (seed Figure 4), origin at the plate's mid-chord, u = X along the stroke arc (direction of
  increasing stroke angle) and v = -Z (Z the in-plane perpendicular, the stroke-plane normal for a
  planar stroke), metres; v is negated so that up is up in rerun's 2-D view, whose y points down.
* ``world/forces/wing_<side>`` (from the hinge), ``world/forces/total`` (from the CoM),
  ``world/forces/strips_<side>`` (from each strip's load point): Arrows3D, world frame, scaled by
  ``force_scale`` m/N.
* ``plots/...``: Scalars: ``position``, ``attitude`` (deg), ``forces`` (N and lift/weight), ``joints``
  and ``tracking_error`` (deg; reference minus actual), ``sensors`` (the MJCF sensors, SI),
  ``structure`` (F1, F2, A of the flexible wing, N), ``wake`` (vortex counts) and any extra scalars
  passed to :meth:`FlightRecorder.record` (reward terms, controller channels, ...).

Decimation: the state and plots are kept on every ``every``-th call of :meth:`FlightRecorder.record`,
the wake on every ``wake_every``-th call, and of each wing's vortices every ``wake_stride``-th (then
at most ``max_wake_points`` per wing, by a coarser deterministic stride). Rows are buffered and go to
the file through ``send_columns`` in blocks (``flush_rows`` state rows or ``flush_points`` wake
points), so memory stays bounded over long flights. Log time and the automatic wall-clock start-time
property are disabled and the recording id is deterministic (vehicle, aero tier, file name), so the
same flight gives the same logged values (``rerun rrd compare`` agrees; the bytes still differ in
rerun's internal row and chunk ids, which are time-based).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Callable

import mujoco
import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from ..sim import Simulator
from .rerun_log import _quat_mul, _quat_rotate, check_writable, xyzw

__all__ = ["FlightRecorder", "gamma_classes", "gamma_palette", "record_environment", "read_recording",
           "Recording", "default_decimation", "section_rotation"]

#: bins per sign of the circulation colour scale (2 K + 1 classes in all)
GAMMA_BINS = 8
_BLUE = np.array([33.0, 102.0, 172.0])
_RED = np.array([178.0, 24.0, 43.0])
_WHITE = np.array([247.0, 247.0, 247.0])
_JOINTS = ("stroke", "deviation", "pitch")


def default_decimation(steps_per_wingbeat: int) -> tuple[int, int]:
    """(every, wake_every) defaults: ~50 state samples and ~10 wake frames per wingbeat.

    At these defaults a default-FMAV vortex-tier flight with its wake at the managed size (2 x 16
    strips x 160 vortices) takes about 1 MB per wingbeat (22 bytes per logged vortex: position,
    class id, radius, circulation), so 100 wingbeats stay near 100 MB; ``wake_stride`` or
    ``max_wake_points`` thin it further.
    """
    spw = max(1, int(steps_per_wingbeat))
    return max(1, spw // 50), max(1, int(round(spw / 10)))


def gamma_palette(bins: int = GAMMA_BINS) -> np.ndarray:
    """(2 bins + 1, 3) uint8 diverging colours: class 0 = -gamma_ref (blue), class bins = 0 (white),
    class 2 bins = +gamma_ref (red)."""
    t = np.linspace(-1.0, 1.0, 2 * bins + 1)[:, None]
    rgb = np.where(t < 0, _WHITE + (-t) * (_BLUE - _WHITE), _WHITE + t * (_RED - _WHITE))
    return np.round(rgb).astype(np.uint8)


def gamma_classes(gamma: np.ndarray, gamma_ref: float, bins: int = GAMMA_BINS) -> np.ndarray:
    """Class ids (uint16) of circulations gamma (m^2/s) on the scale of :func:`gamma_palette`."""
    u = np.clip(np.asarray(gamma, dtype=float) / gamma_ref, -1.0, 1.0)
    return np.rint((u + 1.0) * bins).astype(np.uint16)


def _annotation(gamma_ref: float, bins: int = GAMMA_BINS) -> rr.AnnotationContext:
    pal = gamma_palette(bins)
    step = gamma_ref / bins
    infos = []
    for k in range(2 * bins + 1):
        centre = (k - bins) * step
        if k == 0:
            label = f"Gamma <= {centre + 0.5 * step:+.3g} m^2/s (clockwise)"
        elif k == 2 * bins:
            label = f"Gamma >= {centre - 0.5 * step:+.3g} m^2/s (counter-clockwise)"
        else:
            label = f"Gamma {centre - 0.5 * step:+.3g} .. {centre + 0.5 * step:+.3g} m^2/s"
        infos.append(rr.AnnotationInfo(id=k, label=label, color=tuple(int(c) for c in pal[k])))
    return rr.AnnotationContext(infos)


class _Buffer:
    """Rows of named arrays, stacked on flush."""

    def __init__(self) -> None:
        self.rows: dict[str, list] = {}
        self.n = 0

    def add(self, **values) -> None:
        for k, v in values.items():
            self.rows.setdefault(k, []).append(v)
        self.n += 1

    def take(self) -> dict[str, list]:
        rows, self.rows, self.n = self.rows, {}, 0
        return rows


class FlightRecorder:
    """Records a :class:`~fmav_mujoco.sim.Simulator` flight to an .rrd file (entities in the module docstring).

    Args:
        sim: the simulator (any aero tier; the wake needs the vortex tier's ``wake_world``).
        path: the .rrd file; checked for writability at once (ValueError with a clear message).
        every: keep the state on every k-th :meth:`record` call (default ~50 per wingbeat).
        wake_every: keep the wake on every k-th call (default ~10 per wingbeat); 0 = no wake.
        wake_stride: keep every k-th vortex of each wing (1 = all).
        max_wake_points: at most this many vortices per wing and frame (None = no cap).
        section: (side, strip index) of the strip shown in the 2-D section view (default the left
            wing's strip nearest 0.7 R); None for no section view.
        force_scale: arrow length per force, m/N (default: the vehicle's weight is half a wing length;
            for a weightless rig, 0.5 rho (2 pi f R)^2 S is).
        gamma_ref: circulation (m^2/s) at the ends of the colour scale (default a quarter of the
            largest u_ref c over the strips, u_ref the vortex tier's reference speed).
        strip_forces: log the per-strip force arrows too.
        application_id, recording_id: rerun store identity (by default the recording id is made of
            the vehicle, the aero tier and the file name: reproducible, and distinct per file).
        description: markdown shown in the ``legend`` TextDocument (after the colour legend).
        flush_rows, flush_points: buffered state rows / wake points that trigger a write.
    """

    def __init__(self, sim: Simulator, path: str | Path, *, every: int | None = None, wake_every: int | None = None,
                 wake_stride: int = 1, max_wake_points: int | None = None,
                 section: tuple[str, int] | None | str = "default", force_scale: float | None = None,
                 gamma_ref: float | None = None, strip_forces: bool = True, application_id: str = "fmav_mujoco",
                 recording_id: str | None = None, description: str = "", flush_rows: int = 2000,
                 flush_points: int = 500_000) -> None:
        self.path = check_writable(path)
        d_every, d_wake = default_decimation(sim.steps_per_wingbeat)
        self.every = _positive("every", d_every if every is None else every)
        self.wake_stride = _positive("wake_stride", wake_stride)
        has_wake = hasattr(sim.aero, "wake_world")
        wake_every = d_wake if wake_every is None else wake_every
        if int(wake_every) != wake_every or wake_every < 0:
            raise ValueError(f"wake_every = {wake_every!r} must be a non-negative integer (0: no wake)")
        self.wake_every = int(wake_every) if has_wake else 0
        if max_wake_points is not None and (int(max_wake_points) != max_wake_points or max_wake_points < 1):
            raise ValueError(f"max_wake_points = {max_wake_points!r} must be a positive integer or None")
        self.max_wake_points = None if max_wake_points is None else int(max_wake_points)
        self.sim = sim
        self.sides = tuple(sim.sides)
        n = sim.strips.n
        if section == "default":
            section = (self.sides[0], int(np.argmin(np.abs(sim.strips.radius - 0.7 * sim.vehicle.planform.length))))
        if section is not None and has_wake:
            side, strip = section
            if side not in self.sides:
                raise ValueError(f"section side {side!r}; the vehicle has {self.sides}")
            if not (0 <= int(strip) < n):
                raise ValueError(f"section strip {strip!r} must lie in [0, {n - 1}]")
            self.section: tuple[str, int] | None = (side, int(strip))
        else:
            self.section = None
        R = float(sim.vehicle.planform.length)
        weight = float(sim.vehicle.weight)
        if weight > 0:
            f_ref = weight
        else:  # a vehicle without weight (the Robofly on its rig): a dynamic-pressure force of the wing
            u = 2.0 * math.pi * sim.kinematics.frequency * R
            f_ref = 0.5 * float(sim.vehicle.fluid_density) * u * u * float(np.sum(sim.strips.area))
        self.force_scale = float(force_scale) if force_scale is not None else 0.5 * R / f_ref
        if gamma_ref is None:
            u_ref = getattr(sim.aero, "u_ref", None)
            if u_ref is not None:
                gamma_ref = 0.25 * float(np.max(np.asarray(u_ref)[:n] * sim.strips.chord))
            else:
                gamma_ref = 1.0
        if not (math.isfinite(gamma_ref) and gamma_ref > 0):
            raise ValueError(f"gamma_ref = {gamma_ref!r} m^2/s must be positive")
        self.gamma_ref = float(gamma_ref)
        self.radius_range = (0.002 * R, 0.01 * R)
        self.strip_forces = bool(strip_forces)
        self.flush_rows = _positive("flush_rows", flush_rows)
        self.flush_points = _positive("flush_points", flush_points)
        self._calls = 0
        self._state = _Buffer()
        self._wake = _Buffer()
        self._extra: dict[str, _Buffer] = {}
        self._wake_points_buffered = 0
        self.rows_written = 0
        self.wake_frames_written = 0
        self.closed = False
        m = sim.model
        self._sensors = [(m.sensor(i).name or f"sensor{i}", int(m.sensor_adr[i]), int(m.sensor_dim[i]))
                         for i in range(m.nsensor)]
        self._has_split = sim.structure is not None and hasattr(sim.structure, "split")
        # deterministic, and distinct per file name (the viewer merges stores that share an id)
        rid = recording_id or f"{application_id}-{sim.vehicle.name}-{sim.aero.name}-{self.path.stem}"
        # no wall-clock anywhere: no log_time column, and no automatic start-time property
        self.rec = rr.RecordingStream(application_id, recording_id=rid, send_properties=False)
        self.rec.set_log_time_enabled(False)
        self.rec.send_recording_name(f"{sim.vehicle.name}, {sim.aero.name} aerodynamics")
        self.rec.save(str(self.path), default_blueprint=self.blueprint())
        self._log_static(description)

    # ------------------------------------------------------------------------------------ set-up
    def blueprint(self) -> rrb.Blueprint:
        """The default layout: 3-D view, the section view (vortex tier) and the time series in tabs."""
        plots = [rrb.TimeSeriesView(origin="/plots/forces", name="forces"),
                 rrb.TimeSeriesView(origin="/plots/joints", name="joints"),
                 rrb.TimeSeriesView(origin="/plots/tracking_error", name="tracking error"),
                 rrb.TimeSeriesView(origin="/plots/position", name="position"),
                 rrb.TimeSeriesView(origin="/plots/attitude", name="attitude"),
                 rrb.TimeSeriesView(origin="/plots/sensors", name="sensors"),
                 rrb.TimeSeriesView(origin="/plots/reward", name="reward"),
                 rrb.TimeSeriesView(origin="/plots", name="all plots")]
        if self._has_split:
            plots.insert(1, rrb.TimeSeriesView(origin="/plots/structure", name="F1 / F2 / A"))
        if self.wake_every:
            plots.insert(1, rrb.TimeSeriesView(origin="/plots/wake", name="vortex counts"))
        right = [rrb.Tabs(*plots)]
        if self.section is not None:
            right.insert(0, rrb.Spatial2DView(origin="/section", name=f"section: wing_{self.section[0]} "
                                                                     f"strip {self.section[1]}"))
        right.append(rrb.TextDocumentView(origin="/legend", name="legend"))
        shares = [3] * (len(right) - 1) + [1]
        return rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(origin="/world", name="3-D"),
                                            rrb.Vertical(*right, row_shares=shares),
                                            column_shares=[3, 2]),
                             collapse_panels=False)

    def _log_static(self, description: str) -> None:
        rec, sim, m = self.rec, self.sim, self.sim.model
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        root = sim.root_body_id
        entity_of = {root: "world/body"}
        for i, side in enumerate(self.sides):
            entity_of[int(sim.wing_body_ids[i])] = f"world/body/wing_{side}"
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            if b not in entity_of or m.geom_group[g] == 3:  # collision duplicates live in group 3
                continue
            name = m.geom(g).name or f"geom{g}"
            arch = _geom_archetype(int(m.geom_type[g]), m.geom_size[g], m.geom_pos[g], m.geom_quat[g],
                                   m.geom_rgba[g])
            if arch is not None:
                rec.log(f"{entity_of[b]}/geometry/{name}", arch, static=True)
        outline = sim.vehicle.planform.outline
        o3 = np.column_stack([outline, np.zeros(len(outline))])
        o3 = np.vstack([o3, o3[:1]])
        st = sim.strips
        chords = _strip_chords(st)
        # the 2-D plates the vortex tier solves: mid-chord point +- c/2 along the wing's y axis
        plates = [np.stack([m + [0.0, 0.5 * c, 0.0], m - [0.0, 0.5 * c, 0.0]])
                  for m, c in zip(st.mid_chord_point, st.chord)]
        for side in self.sides:
            rec.log(f"world/body/wing_{side}/outline", rr.LineStrips3D([o3], colors=[[80, 140, 230]], radii=[0.0003]),
                    static=True)
            rec.log(f"world/body/wing_{side}/strips",
                    rr.LineStrips3D(chords, colors=[[160, 190, 240]], radii=[0.00015]), static=True)
            if self.wake_every:
                rec.log(f"world/body/wing_{side}/sections",
                        rr.LineStrips3D(plates, colors=[[120, 120, 120]], radii=[0.0001]), static=True)
        ann = _annotation(self.gamma_ref)
        if self.wake_every:
            rec.log("world/wake", ann, static=True)
        if self.section is not None:
            rec.log("section", ann, static=True)
        legend = [f"# {sim.vehicle.name}: {sim.aero.name} aerodynamics",
                  f"{sim.steps_per_wingbeat} physics steps per wingbeat (dt = {1e6 * sim.dt:g} us); state every "
                  f"{self.every} step(s), wake every {self.wake_every or '-'} step(s), "
                  f"vortex stride {self.wake_stride}.",
                  f"Force arrows: {self.force_scale:.3g} m per N (world frame)."]
        if self.wake_every:
            legend += ["", "## Wake colour (circulation, counter-clockwise in the section plane = about minus the "
                       "span axis)", "", "| class | colour (RGB) | range |", "|---|---|---|"]
            for info_id, info in enumerate(_annotation_rows(self.gamma_ref)):
                legend.append(f"| {info_id} | {info[0]} | {info[1]} |")
            legend.append(f"\nPoint radius: {1e3 * self.radius_range[0]:.2g} mm + sqrt(|Gamma| / {self.gamma_ref:.3g} "
                          f"m^2/s) x {1e3 * (self.radius_range[1] - self.radius_range[0]):.2g} mm (capped).")
        if description:
            legend += ["", description]
        rec.log("legend", rr.TextDocument("\n".join(legend), media_type=rr.MediaType.MARKDOWN), static=True)

    # ----------------------------------------------------------------------------------- record
    @property
    def step_index(self) -> int:
        """The simulator's physics step index, round(time / dt)."""
        return int(round(self.sim.data.time / self.sim.dt))

    def record(self, scalars: Mapping[str, float] | None = None) -> None:
        """Sample the current state (kept on every ``every``-th call; the wake on every ``wake_every``-th).

        scalars: extra time series {name under plots/: value}, e.g. ``{"reward/upright": 0.97}``; kept
        on the same calls as the state.
        """
        if self.closed:
            raise RuntimeError(f"the recorder of {self.path} is closed")
        call = self._calls
        self._calls += 1
        keep_state = call % self.every == 0
        keep_wake = bool(self.wake_every) and call % self.wake_every == 0
        if not (keep_state or keep_wake):
            return
        sim, d = self.sim, self.sim.data
        idx = (d.time, self.step_index, sim.wingbeat)
        if keep_state:
            self._sample_state(idx)
            if scalars:
                for name, value in scalars.items():
                    self._extra.setdefault(name, _Buffer()).add(t=idx[0], s=idx[1], w=idx[2], v=float(value))
        if keep_wake:
            self._sample_wake(idx)
        if self._state.n >= self.flush_rows or self._wake_points_buffered >= self.flush_points:
            self.flush()

    def add_scalars(self, scalars: Mapping[str, float]) -> None:
        """Log extra time series {name under plots/: value} at the current step, whatever the decimation
        (e.g. a task's reward terms once per control step)."""
        if self.closed:
            raise RuntimeError(f"the recorder of {self.path} is closed")
        d = self.sim.data
        for name, value in scalars.items():
            self._extra.setdefault(name, _Buffer()).add(t=d.time, s=self.step_index, w=self.sim.wingbeat,
                                                        v=float(value))

    def step(self, n: int = 1, scalars: Callable[[Simulator], Mapping[str, float]] | None = None) -> None:
        """Advance the simulator n physics steps, recording after each (scalars: optional f(sim) -> dict)."""
        for _ in range(int(n)):
            self.sim.step()
            self.record(scalars(self.sim) if scalars is not None else None)

    def _sample_state(self, idx) -> None:
        sim, d = self.sim, self.sim.data
        root = sim.root_body_id
        wb = sim.wing_body_ids
        loads = sim.loads
        q = sim.joint_angles
        q_ref = sim.reference()[0]
        row = dict(t=idx[0], s=idx[1], w=idx[2], body_pos=d.xpos[root].copy(), body_quat=d.xquat[root].copy(),
                   wing_pos=d.xpos[wb].copy(), wing_quat=d.xquat[wb].copy(), wing_force=loads.wing_array[:, 0:3].copy(),
                   com=d.subtree_com[root].copy(), q=q, q_ref=q_ref, sensors=d.sensordata.copy())
        if self.strip_forces:
            row["strip_force"] = np.stack([w.strip_force_world for w in loads.wings])
            row["strip_point"] = np.stack([w.strip_point_world for w in loads.wings])
        if self._has_split:
            row["split"] = np.array(sim.structure.split, dtype=float)
        if self.wake_every:
            row["n_vortices"] = np.asarray(sim.aero.n_vortices).sum(axis=1)
        self._state.add(**row)

    def _sample_wake(self, idx) -> None:
        sim = self.sim
        wake = sim.aero.wake_world()
        row: dict[str, Any] = dict(t=idx[0], s=idx[1], w=idx[2])
        for i, side in enumerate(self.sides):
            sel = np.flatnonzero(wake["wing"] == i)
            if self.wake_stride > 1:
                sel = sel[::self.wake_stride]
            if self.max_wake_points is not None and sel.size > self.max_wake_points:
                sel = sel[::int(math.ceil(sel.size / self.max_wake_points))]
            row[f"p_{side}"] = wake["points"][sel].astype(np.float32)
            row[f"g_{side}"] = wake["gamma"][sel].astype(np.float32)
            self._wake_points_buffered += sel.size
        if self.section is not None:
            side, strip = self.section
            w = self.sides.index(side)
            zh, gam, _ = sim.aero.section_vortices(w, strip)
            rot = section_rotation(sim, w, strip)
            z = zh * rot
            row["sec_p"] = np.column_stack([z.real, -z.imag]).astype(np.float32)
            row["sec_g"] = gam.astype(np.float32)
            half = 0.5 * float(sim.strips.chord[strip]) * rot
            row["plate"] = np.array([[-half.real, half.imag], [half.real, -half.imag]], dtype=np.float32)
        self._wake.add(**row)

    # ------------------------------------------------------------------------------------ write
    def _radii(self, gamma: np.ndarray) -> np.ndarray:
        r0, r1 = self.radius_range
        return (r0 + (r1 - r0) * np.sqrt(np.minimum(np.abs(gamma) / self.gamma_ref, 1.0))).astype(np.float32)

    @staticmethod
    def _index(rows: dict[str, list]) -> list:
        return [rr.TimeColumn("sim_time", duration=np.asarray(rows["t"], dtype=float)),
                rr.TimeColumn("step", sequence=np.asarray(rows["s"], dtype=np.int64)),
                rr.TimeColumn("wingbeat", sequence=np.asarray(rows["w"], dtype=np.int64))]

    def flush(self) -> None:
        """Write the buffered rows (send_columns)."""
        if self._state.n:
            self._write_state(self._state.take())
        if self._wake.n:
            self._write_wake(self._wake.take())
            self._wake_points_buffered = 0
        for name, buf in self._extra.items():
            if buf.n:
                rows = buf.take()
                self.rec.send_columns(f"plots/{name}", indexes=self._index(rows),
                                      columns=rr.Scalars.columns(scalars=np.asarray(rows["v"], dtype=float)))

    def _write_state(self, rows: dict[str, list]) -> None:
        rec, sim = self.rec, self.sim
        idx = self._index(rows)
        n = len(rows["t"])
        a = {k: np.asarray(v) for k, v in rows.items() if k not in ("t", "s", "w")}
        rec.send_columns("world/body", indexes=idx,
                         columns=rr.Transform3D.columns(translation=a["body_pos"], quaternion=xyzw(a["body_quat"])))
        inv = a["body_quat"] * np.array([1.0, -1.0, -1.0, -1.0])
        fs = self.force_scale
        for i, side in enumerate(self.sides):
            rel_q = _quat_mul(inv, a["wing_quat"][:, i])
            rel_p = _quat_rotate(inv, a["wing_pos"][:, i] - a["body_pos"])
            rec.send_columns(f"world/body/wing_{side}", indexes=idx,
                             columns=rr.Transform3D.columns(translation=rel_p, quaternion=xyzw(rel_q)))
            rec.send_columns(f"world/forces/wing_{side}", indexes=idx,
                             columns=rr.Arrows3D.columns(origins=a["wing_pos"][:, i],
                                                         vectors=a["wing_force"][:, i] * fs,
                                                         colors=np.tile([[230, 120, 40]], (n, 1))))
            if self.strip_forces:
                ns = a["strip_point"].shape[2]
                rec.send_columns(f"world/forces/strips_{side}", indexes=idx,
                                 columns=rr.Arrows3D.columns(origins=a["strip_point"][:, i].reshape(-1, 3),
                                                             vectors=a["strip_force"][:, i].reshape(-1, 3) * fs,
                                                             colors=np.tile([[240, 200, 60]], (n * ns, 1))
                                                             ).partition(np.full(n, ns)))
        total = a["wing_force"].sum(axis=1)
        rec.send_columns("world/forces/total", indexes=idx,
                         columns=rr.Arrows3D.columns(origins=a["com"], vectors=total * fs,
                                                     colors=np.tile([[220, 40, 40]], (n, 1))))
        series: dict[str, np.ndarray] = {
            "position/x": a["body_pos"][:, 0], "position/y": a["body_pos"][:, 1],
            "position/altitude": a["body_pos"][:, 2],
            "forces/total_x": total[:, 0], "forces/total_y": total[:, 1], "forces/total_z": total[:, 2],
        }
        if sim.vehicle.weight > 0:
            series["forces/lift_over_weight"] = total[:, 2] / sim.vehicle.weight
        eul = _euler(a["body_quat"])
        for j, name in enumerate(("roll", "pitch", "yaw")):
            series[f"attitude/{name}_deg"] = np.degrees(eul[:, j])
        for i, side in enumerate(self.sides):
            for j, ax in enumerate("xyz"):
                series[f"forces/wing_{side}_{ax}"] = a["wing_force"][:, i, j]
            for j, name in enumerate(_JOINTS):
                series[f"joints/{name}_{side}_deg"] = np.degrees(a["q"][:, i, j])
                series[f"joints/{name}_{side}_ref_deg"] = np.degrees(a["q_ref"][:, i, j])
                series[f"tracking_error/{name}_{side}_deg"] = np.degrees(a["q_ref"][:, i, j] - a["q"][:, i, j])
            if self._has_split:
                for j, name in enumerate(("F1", "F2", "A")):
                    series[f"structure/{name}_{side}"] = a["split"][:, i, j]
            if self.wake_every:
                series[f"wake/n_vortices_{side}"] = a["n_vortices"][:, i].astype(float)
        for name, adr, dim in self._sensors:
            for k in range(dim):
                suffix = "xyz"[k] if dim == 3 else ("wxyz"[k] if dim == 4 else str(k))
                series[f"sensors/{name}_{suffix}" if dim > 1 else f"sensors/{name}"] = a["sensors"][:, adr + k]
        for name, values in series.items():
            rec.send_columns(f"plots/{name}", indexes=idx, columns=rr.Scalars.columns(scalars=values))
        self.rows_written += n

    def _write_wake(self, rows: dict[str, list]) -> None:
        rec = self.rec
        idx = self._index(rows)
        for side in self.sides:
            lengths = np.array([len(p) for p in rows[f"p_{side}"]], dtype=np.int64)
            pos = np.concatenate(rows[f"p_{side}"]) if lengths.sum() else np.zeros((0, 3), np.float32)
            gam = np.concatenate(rows[f"g_{side}"]) if lengths.sum() else np.zeros(0, np.float32)
            rec.send_columns(f"world/wake/{side}", indexes=idx,
                             columns=[*rr.Points3D.columns(positions=pos, class_ids=gamma_classes(gam, self.gamma_ref),
                                                           radii=self._radii(gam)).partition(lengths),
                                      *rr.AnyValues.columns(gamma=pa.array(gam)).partition(lengths)])
        if self.section is not None:
            lengths = np.array([len(p) for p in rows["sec_p"]], dtype=np.int64)
            pos = np.concatenate(rows["sec_p"]) if lengths.sum() else np.zeros((0, 2), np.float32)
            gam = np.concatenate(rows["sec_g"]) if lengths.sum() else np.zeros(0, np.float32)
            chord = float(self.sim.strips.chord[self.section[1]])
            r = (0.01 + 0.03 * np.sqrt(np.minimum(np.abs(gam) / self.gamma_ref, 1.0))) * chord
            rec.send_columns("section/vortices", indexes=idx,
                             columns=[*rr.Points2D.columns(positions=pos, class_ids=gamma_classes(gam, self.gamma_ref),
                                                           radii=r.astype(np.float32)).partition(lengths),
                                      *rr.AnyValues.columns(gamma=pa.array(gam)).partition(lengths)])
            plates = np.stack(rows["plate"])
            rec.send_columns("section/plate", indexes=idx,
                             columns=rr.LineStrips2D.columns(strips=list(plates),
                                                             colors=np.tile([[40, 40, 40]], (len(plates), 1)),
                                                             radii=np.full(len(plates), 0.02 * chord, np.float32)))
        self.wake_frames_written += len(rows["t"])

    def add_series(self, name: str, times: np.ndarray, values: np.ndarray) -> None:
        """Log a whole time series at once under ``plots/<name>`` (times s on ``sim_time`` only, e.g.
        a controller's channels sampled once per update)."""
        if self.closed:
            raise RuntimeError(f"the recorder of {self.path} is closed")
        t = np.asarray(times, dtype=float)
        v = np.asarray(values, dtype=float)
        if t.shape != v.shape or t.ndim != 1:
            raise ValueError(f"series {name!r}: times {t.shape} and values {v.shape} must be equal 1-D shapes")
        if t.size:
            self.rec.send_columns(f"plots/{name}", indexes=[rr.TimeColumn("sim_time", duration=t)],
                                  columns=rr.Scalars.columns(scalars=v))

    def close(self) -> Path:
        """Write what is buffered and close the file; returns its path."""
        if not self.closed:
            self.flush()
            self.rec.flush()
            self.rec.disconnect()
            self.closed = True
        return self.path

    def __enter__(self) -> "FlightRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ---------------------------------------------------------------------------------------- helpers
def _positive(name: str, value) -> int:
    if int(value) != value or value < 1:
        raise ValueError(f"{name} = {value!r} must be a positive integer")
    return int(value)


def _annotation_rows(gamma_ref: float, bins: int = GAMMA_BINS) -> list[tuple[str, str]]:
    """(colour, range) rows of the colour legend, class 0 first."""
    pal = gamma_palette(bins)
    step = gamma_ref / bins
    rows = []
    for k in range(2 * bins + 1):
        c = (k - bins) * step
        tail = " and below" if k == 0 else " and above" if k == 2 * bins else ""
        rows.append((str(tuple(int(x) for x in pal[k])), f"{c - 0.5 * step:+.3g} .. {c + 0.5 * step:+.3g} m^2/s{tail}"))
    return rows


def section_rotation(sim: Simulator, wing: int, strip: int) -> complex:
    """Unit complex number taking a section's plate-relative coordinates (x from the leading to the
    trailing edge, y along the plate normal) to display axes: X along the stroke arc (direction of
    increasing stroke angle at the strip), Z the in-plane perpendicular (the stroke-plane normal for
    a planar stroke). A pure rotation, so counter-clockwise circulation stays positive.
    """
    d = sim.data
    R = d.xmat[sim.wing_body_ids[wing]].reshape(3, 3)
    axis = d.xaxis[sim.wing_joint_ids[wing, 0]]
    tw = float(sim.strip_flex[wing, strip, 0])
    chord = -(math.cos(tw) * R[:, 1] + math.sin(tw) * R[:, 2])
    normal = -math.sin(tw) * R[:, 1] + math.cos(tw) * R[:, 2]
    tangent = np.cross(axis, R[:, 0])
    beta = math.atan2(float(tangent @ normal), float(tangent @ chord))
    return complex(math.cos(beta), -math.sin(beta))


def _strip_chords(strips, n_points: int = 9) -> list[np.ndarray]:
    """Each strip's representative chord in the wing frame (m): an arc about the hinge for radial
    strips (leading to trailing edge at constant radius), a straight segment for straight ones."""
    out = []
    for le, te in zip(strips.leading_edge_point, strips.trailing_edge_point):
        if strips.kind == "radial":
            r = float(np.hypot(le[0], le[1]))
            a0, a1 = math.atan2(le[1], le[0]), math.atan2(te[1], te[0])
            a = np.linspace(a0, a1, n_points)
            out.append(np.column_stack([r * np.cos(a), r * np.sin(a), np.zeros(n_points)]))
        else:
            out.append(np.stack([le, te]))
    return out


def _euler(quat_wxyz: np.ndarray) -> np.ndarray:
    """(n, 3) roll, pitch, yaw (rad, z-y-x intrinsic) of (n, 4) wxyz quaternions."""
    q = quat_wxyz / np.linalg.norm(quat_wxyz, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.column_stack([np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
                            np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0)),
                            np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))])


def _geom_archetype(gtype: int, size: np.ndarray, pos: np.ndarray, quat_wxyz: np.ndarray, rgba: np.ndarray):
    """A MuJoCo geom (in its body's frame) as a rerun primitive, or None (planes, meshes, height fields)."""
    colour = [int(round(255 * c)) for c in rgba]
    rot = rr.Quaternion(xyzw=xyzw(np.asarray(quat_wxyz, dtype=float)))
    G = mujoco.mjtGeom
    if gtype in (G.mjGEOM_ELLIPSOID, G.mjGEOM_SPHERE):
        half = [size[0]] * 3 if gtype == G.mjGEOM_SPHERE else list(size[:3])
        return rr.Ellipsoids3D(half_sizes=[half], centers=[pos], quaternions=[rot], colors=[colour], fill_mode="solid")
    if gtype == G.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size[:3]], centers=[pos], quaternions=[rot], colors=[colour], fill_mode="solid")
    if gtype == G.mjGEOM_CAPSULE:
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[pos], quaternions=[rot],
                             colors=[colour])
    if gtype == G.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], centers=[pos], quaternions=[rot], colors=[colour])
    return None


# ------------------------------------------------------------------------------------ dm-control tasks
def record_environment(env, path: str | Path, n_steps: int, policy: Callable | None = None,
                       **recorder_kwargs) -> FlightRecorder:
    """Run a dm-control task environment (``tasks.load(...)``) for n_steps control steps and record it.

    The task must expose its :class:`Simulator` as ``env.task.sim``. The flight is recorded at physics
    step resolution through the composer environment's ``after_substep`` extra hook (after the
    task's own, so the simulator's bookkeeping is done), decimated as any Simulator run; the reward
    terms (``env.task.reward_terms(physics)``), the reward and the small numeric observations go to
    ``plots/reward/...`` and ``plots/observations/...`` once per control step. policy(time_step) ->
    action (default zeros, i.e. the trim wingbeat). Environments without ``add_extra_hook`` are
    recorded once per control step. Returns the closed recorder.
    """
    check_writable(path)
    ts = env.reset()
    sim = getattr(env.task, "sim", None)
    if sim is None:
        raise ValueError("the environment's task has no Simulator (env.task.sim)")
    spec = env.action_spec()
    kwargs = {k: v for k, v in recorder_kwargs.items() if v is not None}
    rec = FlightRecorder(sim, path, **kwargs)
    per_substep = hasattr(env, "add_extra_hook")
    if per_substep:
        def hook(physics, random_state) -> None:
            if not rec.closed:  # the hook stays registered (composer has no removal): a no-op afterwards
                rec.record()

        env.add_extra_hook("after_substep", hook)
    try:
        rec.record()
        rec.add_scalars(_task_scalars(env, ts))
        for _ in range(int(n_steps)):
            action = policy(ts) if policy is not None else np.zeros(spec.shape, dtype=spec.dtype)
            ts = env.step(action)
            if not per_substep:
                rec.record()
            rec.add_scalars(_task_scalars(env, ts))
            if ts.last():
                break
    finally:
        rec.close()
    return rec


def _task_scalars(env, ts) -> dict[str, float]:
    out: dict[str, float] = {}
    terms = getattr(env.task, "reward_terms", None)
    if callable(terms):
        for k, v in terms(env.physics).items():
            out[f"reward/{k}"] = float(v)
    if ts.reward is not None:
        out["reward/total"] = float(ts.reward)
    for k, v in (ts.observation or {}).items():
        arr = np.asarray(v, dtype=float).ravel()
        if arr.size == 1:
            out[f"observations/{k}"] = float(arr[0])
        elif arr.size <= 12:
            for j, x in enumerate(arr):
                out[f"observations/{k}_{j}"] = float(x)
    return out


# ------------------------------------------------------------------------------------------ reading
class Recording:
    """An .rrd file read back (``rerun.chunk.RrdReader``, chunk level, no extra dependencies).

    ``entities``: sorted entity paths; :meth:`static` the static components of an entity;
    :meth:`column` a temporal component as a list of per-row numpy arrays, rows sorted by ``step``
    (then ``sim_time``); :meth:`index` a timeline's values on those rows.
    """

    def __init__(self, path: str | Path) -> None:
        from rerun.chunk import RrdReader

        reader = RrdReader(str(path))
        self.application_ids = [r.application_id for r in reader.recordings()]
        self.n_blueprints = len(reader.blueprints())
        self._temporal: dict[str, list] = {}
        self._static: dict[str, dict[str, list]] = {}
        self.timelines: set[str] = set()
        for chunk in reader.stream().to_chunks():
            self.timelines.update(chunk.timeline_names)
            rb = chunk.to_record_batch()
            cols = {n: rb.column(n) for n in rb.schema.names if n != "rerun.controls.RowId"}
            if chunk.is_static:
                for n, c in cols.items():
                    self._static.setdefault(chunk.entity_path, {}).setdefault(n, []).extend(c.to_pylist())
            else:
                self._temporal.setdefault(chunk.entity_path, []).append(cols)
        self.entities = sorted(set(self._temporal) | set(self._static))

    def static(self, entity: str) -> dict[str, list]:
        return self._static.get(_norm(entity), {})

    def _rows(self, entity: str, component: str) -> list[tuple[int, float, Any]]:
        out = []
        for cols in self._temporal.get(_norm(entity), []):
            if component not in cols:
                continue
            steps = cols["step"].to_numpy() if "step" in cols else np.zeros(len(cols[component]), np.int64)
            times = cols["sim_time"].cast("int64").to_numpy() * 1e-9 if "sim_time" in cols else np.zeros(len(steps))
            arr = cols[component]
            for r in range(len(arr)):
                out.append((int(steps[r]), float(times[r]), arr[r]))
        out.sort(key=lambda x: (x[0], x[1]))
        return out

    def column(self, entity: str, component: str) -> list[np.ndarray]:
        """Per-row values of ``component`` (e.g. ``"Points3D:positions"``, ``"Scalars:scalars"``, ``"gamma"``)."""
        return [_to_numpy(v) for _, _, v in self._rows(entity, component)]

    def values(self, entity: str, component: str) -> list:
        """Per-row values of ``component`` as plain Python objects (exact, any nesting)."""
        return [v.as_py() for _, _, v in self._rows(entity, component)]

    def index(self, entity: str, component: str, timeline: str = "step") -> np.ndarray:
        rows = self._rows(entity, component)
        return np.array([r[0] for r in rows]) if timeline == "step" else np.array([r[1] for r in rows])

    def components(self, entity: str) -> set[str]:
        """Component columns (temporal and static) of an entity, without the timelines."""
        temporal = {n for cols in self._temporal.get(_norm(entity), []) for n in cols} - self.timelines
        return temporal | set(self.static(entity))


def _norm(entity: str) -> str:
    return entity if entity.startswith("/") else "/" + entity


def _to_numpy(scalar) -> np.ndarray:
    """One cell (a pyarrow list scalar) as numpy: (n,) for scalars, (n, k) for fixed-size vectors."""
    v = scalar.values
    if v is None:
        return np.zeros(0)
    width = getattr(v.type, "list_size", None)
    if width:
        return np.asarray(v.flatten().to_numpy(zero_copy_only=False)).reshape(-1, width)
    return np.asarray(v.to_numpy(zero_copy_only=False))


def read_recording(path: str | Path) -> Recording:
    """Read an .rrd file back (see :class:`Recording`)."""
    return Recording(path)
