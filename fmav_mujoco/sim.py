"""The MuJoCo stepping loop with per-step aerodynamic force injection (DESIGN 5).

Every physics step: evaluate the wing kinematics at the current wingbeat phase and set the servo
targets -> ``mj_step1`` (positions, velocities) -> the aero model computes strip loads from the wing
bodies' state -> ``qfrc_applied`` is overwritten with the generalised forces of each wing's
resultant (strip loads summed about the hinge: for a rigid wing the same as one ``mj_applyFT`` per
strip, and computed in numba exactly as ``mj_applyFT`` does, which a test checks) -> ``mj_step2``.
No process-global MuJoCo callbacks are used, so any number of simulators can live in one process.

Servo targets carry velocity and inertia feed-forward: a position actuator gives
``kp (ctrl - q) - kv qdot``, so ``ctrl = q_ref + (kv/kp) qdot_ref + (M0/kp) qddot_ref`` (M0 the joint's
diagonal inertia at the reference configuration) turns it into ``kp e + kv edot + M0 qddot_ref``.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Callable

import mujoco
import numpy as np
from numba import njit

from .aero.quasi_steady import (QuasiSteadyAero, STRIP_COLUMNS, S_ALPHA, S_FORCE_WING, S_FORCE_WORLD,
                                S_MOMENT_WORLD, S_POINT_WORLD, S_SPEED, W_FORCE_WING, W_FORCE_WORLD, W_MOMENT_WING,
                                W_MOMENT_WORLD, WING_COLUMNS)
from .kinematics import I_SPLIT, I_STROKE_AMP, I_STROKE_OFF, N_PARAMS, Harmonic, Kinematics, harmonic_eval
from .vehicles import JOINTS, VehicleSpec, load
from . import _numba_cache
from . import kinematics as _kinematics

_numba_cache.invalidate_stale_cache(__file__, (_kinematics.__file__,))

__all__ = ["Simulator", "SimulationDiverged", "WingLoads", "Loads", "AERO_MODELS", "BodyState"]


class SimulationDiverged(RuntimeError):
    """The simulation produced non-finite values or MuJoCo raised a warning."""


class NoAero:
    """Aerodynamics switched off (zero loads)."""

    name = "none"

    def bind(self, sim) -> None:
        self._arrays = (sim.loads.strip_array, sim.loads.wing_array)

    def reset(self) -> None:
        for arr in self._arrays:
            arr[:] = 0.0

    def step(self, sim) -> bool:
        if sim.structure is not None:  # the structure tier adds its fluid loads into them: zero every step
            for arr in self._arrays:
                arr.fill(0.0)
        return True


def _vortex_aero(**kwargs):
    from .aero.vortex_strips import VortexAero  # imported on use: the vortex modules import this one

    return VortexAero(**kwargs)


AERO_MODELS: dict[str, Callable] = {"quasi_steady": QuasiSteadyAero, "vortex": _vortex_aero, "none": NoAero}


class WingLoads:
    """Loads of one wing for the current step (views into the simulator's buffers, updated in place).

    Attributes:
        force_world, moment_world: (3,) resultant aerodynamic force (N) and moment about the hinge
            (N m), world frame.
        force_wing, moment_wing: the same in the wing frame.
        strip_force_world: (n, 3) per-strip force, N, world frame.
        strip_point_world: (n, 3) quarter-chord point of each strip, m, world frame.
        strip_moment_world: (n, 3) each strip's moment about the hinge, N m, world frame (its
            circulatory force acts at the quarter chord, its added-mass force at mid-chord).
        strip_force_wing: (n, 3) per-strip force, N, wing frame.
        strip_alpha: (n,) angle of attack folded into [0, pi/2], rad.
        strip_speed: (n,) in-plane speed of the strip's pitch-axis point, m/s.
    """

    def __init__(self, strip: np.ndarray, wing: np.ndarray) -> None:
        self.force_world = wing[W_FORCE_WORLD:W_FORCE_WORLD + 3]
        self.moment_world = wing[W_MOMENT_WORLD:W_MOMENT_WORLD + 3]
        self.force_wing = wing[W_FORCE_WING:W_FORCE_WING + 3]
        self.moment_wing = wing[W_MOMENT_WING:W_MOMENT_WING + 3]
        self.strip_force_world = strip[:, S_FORCE_WORLD:S_FORCE_WORLD + 3]
        self.strip_point_world = strip[:, S_POINT_WORLD:S_POINT_WORLD + 3]
        self.strip_moment_world = strip[:, S_MOMENT_WORLD:S_MOMENT_WORLD + 3]
        self.strip_force_wing = strip[:, S_FORCE_WING:S_FORCE_WING + 3]
        self.strip_alpha = strip[:, S_ALPHA]
        self.strip_speed = strip[:, S_SPEED]


class Loads:
    """Aerodynamic loads of all wings: ``wing_left``, ``wing_right`` (:class:`WingLoads`), ``total_force_world``."""

    def __init__(self, sides: tuple[str, ...], n_strips: int) -> None:
        self.strip_array = np.zeros((len(sides), n_strips, STRIP_COLUMNS))
        self.wing_array = np.zeros((len(sides), WING_COLUMNS))
        self.wings = [WingLoads(self.strip_array[i], self.wing_array[i]) for i in range(len(sides))]
        for side, w in zip(sides, self.wings):
            setattr(self, f"wing_{side}", w)

    def strip_moment_wing(self, sim: "Simulator", side: str) -> np.ndarray:
        """(n, 3) per-strip moments about the hinge in the wing frame, N m (a new array)."""
        b = sim.wing_body_ids[sim.sides.index(side)]
        R = sim.data.xmat[b].reshape(3, 3)
        return getattr(self, f"wing_{side}").strip_moment_world @ R

    @property
    def total_force_world(self) -> np.ndarray:
        return self.wing_array[:, W_FORCE_WORLD:W_FORCE_WORLD + 3].sum(axis=0)


@dataclass
class BodyState:
    """Body state (world frame unless named otherwise).

    position_world (3,) m; quat_wxyz (4,); velocity_world (3,) m/s; angular_velocity_body (3,) rad/s;
    euler (3,) roll, pitch, yaw in rad (z-y-x intrinsic).
    """

    position_world: np.ndarray
    quat_wxyz: np.ndarray
    velocity_world: np.ndarray
    angular_velocity_body: np.ndarray

    @property
    def euler(self) -> np.ndarray:
        return quat_to_euler(self.quat_wxyz)


def vehicle_inertia(sim: "Simulator") -> np.ndarray:
    """(3, 3) inertia of the whole vehicle about its CoM in the body frame, kg m^2 (current pose)."""
    m, d = sim.model, sim.data
    root = sim.root_body_id
    com = d.subtree_com[root]
    out = np.zeros((3, 3))
    for b in range(m.nbody):
        if m.body_rootid[b] != root:
            continue
        R = d.ximat[b].reshape(3, 3)
        r = d.xipos[b] - com
        out += R @ np.diag(m.body_inertia[b]) @ R.T + m.body_mass[b] * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    Rb = d.xmat[root].reshape(3, 3)
    return Rb.T @ out @ Rb


def quat_to_euler(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad, z-y-x intrinsic) of a wxyz quaternion."""
    w, x, y, z = (float(v) for v in q / np.linalg.norm(q))
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


@njit(cache=True, fastmath=False)
def wrench_to_qfrc(wing_out, xpos, xmat, xaxis, xanchor, wing_body, jnt, dof, base_body, base_dof, qfrc):
    """qfrc[:] = generalised forces of each wing's force and moment about its hinge (world frame).

    The same as zeroing qfrc and calling ``mj_applyFT`` once per wing at its hinge: a hinge joint
    j gets a_j . (M + (o - anchor_j) x F); a free joint gets F (world) on its linear DOFs and
    R^T (M + (o - p_base) x F) on its angular DOFs (body frame), o being the hinge.
    """
    qfrc[:] = 0.0
    for w in range(wing_body.shape[0]):
        b = wing_body[w]
        fx, fy, fz = wing_out[w, 0], wing_out[w, 1], wing_out[w, 2]
        mx, my, mz = wing_out[w, 3], wing_out[w, 4], wing_out[w, 5]
        ox, oy, oz = xpos[b, 0], xpos[b, 1], xpos[b, 2]
        for j in range(3):
            jj = jnt[w, j]
            rx, ry, rz = ox - xanchor[jj, 0], oy - xanchor[jj, 1], oz - xanchor[jj, 2]
            tx = mx + ry * fz - rz * fy
            ty = my + rz * fx - rx * fz
            tz = mz + rx * fy - ry * fx
            qfrc[dof[w, j]] += xaxis[jj, 0] * tx + xaxis[jj, 1] * ty + xaxis[jj, 2] * tz
        if base_dof >= 0:
            R = xmat[base_body]
            rx, ry, rz = ox - xpos[base_body, 0], oy - xpos[base_body, 1], oz - xpos[base_body, 2]
            tx = mx + ry * fz - rz * fy
            ty = my + rz * fx - rx * fz
            tz = mz + rx * fy - ry * fx
            qfrc[base_dof] += fx
            qfrc[base_dof + 1] += fy
            qfrc[base_dof + 2] += fz
            qfrc[base_dof + 3] += R[0] * tx + R[3] * ty + R[6] * tz
            qfrc[base_dof + 4] += R[1] * tx + R[4] * ty + R[7] * tz
            qfrc[base_dof + 5] += R[2] * tx + R[5] * ty + R[8] * tz


@njit(cache=True, fastmath=False)
def _servo_ctrl(q, qd, qdd, ffv, ffa, act_index, ctrl):
    """ctrl[act_index[w, j]] = q + ffv qd + ffa qdd for every wing w and joint j."""
    for w in range(act_index.shape[0]):
        for j in range(3):
            ctrl[act_index[w, j]] = q[w, j] + ffv[w, j] * qd[w, j] + ffa[w, j] * qdd[w, j]


@njit(cache=True, fastmath=False)
def _harmonic_servo(params, p, freq, latch, q, qd, qdd, ffv, ffa, act_index, ctrl):
    """The harmonic kinematics and the servo targets in one call (one dispatch per step)."""
    harmonic_eval(params, p, freq, latch, q, qd, qdd)
    _servo_ctrl(q, qd, qdd, ffv, ffa, act_index, ctrl)


_NO_PARAMS = np.zeros((2, N_PARAMS))  # stands in for the harmonic parameters of other kinematics


@njit(cache=True, fastmath=False)
def _phase_step(phase, f_dt, params, harmonic, down, latch):
    """Advance the wingbeat phase by f_dt (cycles) and latch each wing's half-stroke at its reversal.

    The phase snaps to half-wingbeats so that a whole number of steps per wingbeat stays exact despite
    round-off (the kernels see the same phase, so their half-stroke test agrees with this one). At a
    reversal the half-stroke just ended has reached its target and starts the next one, whose target
    comes from the parameters now in force (params (2, N) harmonic rows; down (2,) bool; latch (2, 2)
    stroke start and end, rad): amplitude or offset changes never make the stroke angle jump.
    """
    p = phase + f_dt
    snapped = round(2.0 * p) * 0.5
    if abs(p - snapped) < 1e-9:
        p = snapped
    frac = p - math.floor(p)
    for w in range(2):
        split = params[w, I_SPLIT] if harmonic else 0.5
        d = frac < split
        if d != down[w]:
            down[w] = d
            if harmonic:
                half = 0.5 * params[w, I_STROKE_AMP]
                off = params[w, I_STROKE_OFF]
                start = latch[w, 1]
                if math.isnan(start):
                    start = off - half if d else off + half
                latch[w, 0] = start
                latch[w, 1] = off + half if d else off - half
    return p


class _DataViews:
    """numpy views of MjData arrays, made once (each attribute access of MjData builds a new view)."""

    NAMES = ("xpos", "xmat", "xaxis", "xanchor", "cvel", "subtree_com", "qvel", "qacc", "qfrc_applied", "ctrl")

    def __init__(self, data: mujoco.MjData) -> None:
        for name in self.NAMES:
            setattr(self, name, getattr(data, name))


class Simulator:
    """A vehicle stepped in MuJoCo with aerodynamic loads injected at every physics step.

    Args:
        vehicle: a :class:`~fmav_mujoco.vehicles.VehicleSpec`, or a preset name / MJCF path.
        aero: "quasi_steady" (default), "vortex" (:class:`~fmav_mujoco.aero.vortex_strips.VortexAero`
            with its defaults), "none", or an object with ``bind(sim)``, ``reset()`` and
            ``step(sim) -> bool`` that fills ``sim.loads`` (strip and wing arrays) from ``sim.data``.
        kinematics: the wingbeat law; default the vehicle's nominal one.
        n_strips: strips per wing (default from the vehicle); strip_kind "radial" or "straight".
        clamp_body: hold the vehicle body fixed at its reset pose (trim, force measurements), or,
            with ``body_twist``, move it at that constant velocity (stability derivatives).
        body_twist: (6,) prescribed body velocity for a clamped body: linear (m/s, world frame) and
            angular (rad/s, body frame).
        structure: None or "rigid" (rigid wings), "flexible" (the vehicle's lumped beams, see
            :mod:`fmav_mujoco.structure.wing`), or an object with ``bind``, ``reset``, ``step(sim) -> bool``.
        wind_world: (3,) uniform wind velocity, m/s, world frame.
        model, data: optional shared ``mujoco.MjModel`` and ``mujoco.MjData`` to step instead of the
            simulator's own copy (e.g. a dm-control Physics' ``model.ptr`` and ``data.ptr``); the model
            must contain the vehicle's bodies, joints and actuators under their plain names. Stepping
            such a pair from outside goes through :meth:`inject_loads` and :meth:`finish_step`.

    Attributes:
        model, data: this simulator's own MuJoCo model and data.
        loads: :class:`Loads` of the current step.
        phase: wingbeat phase in cycles (integrated as ``f dt`` per step); ``wingbeat``: whole
            wingbeats completed.
        on_half_wingbeat: callbacks ``f(sim)`` run each time the phase crosses a multiple of 1/2.
            Stroke amplitude and offset may be changed there (each wing takes them up at its next
            stroke reversal, so the angles never jump).
        on_wingbeat: callbacks ``f(sim)`` run when the phase crosses a whole number (the start of
            the downstroke); the split cycle may only be changed there.
        wingbeat_mean: :class:`BodyState` averaged over the last whole wingbeat, updated every half
            wingbeat (free vehicles).
    """

    def __init__(
        self,
        vehicle: VehicleSpec | str = "fmav",
        aero="quasi_steady",
        kinematics: Kinematics | None = None,
        n_strips: int | None = None,
        strip_kind: str = "radial",
        clamp_body: bool = False,
        wind_world=(0.0, 0.0, 0.0),
        body_twist=None,
        structure=None,
        model: mujoco.MjModel | None = None,
        data: mujoco.MjData | None = None,
    ) -> None:
        self.vehicle = vehicle if isinstance(vehicle, VehicleSpec) else load(vehicle)
        if (model is None) != (data is None):
            raise ValueError("model and data must be given together (a shared MjModel and its MjData) or not at all")
        self.model = copy.copy(self.vehicle.model) if model is None else model
        self.data = mujoco.MjData(self.model) if data is None else data
        self.views = _DataViews(self.data)
        self._qpos_free = self._qvel_free = None
        m = self.model
        self.sides = self.vehicle.sides
        self.strips = self.vehicle.planform.strips(n_strips or self.vehicle.n_strips, kind=strip_kind)
        self.wing_body_ids = np.array([m.body(f"wing_{s}").id for s in self.sides], dtype=np.int64)
        self.root_body_id = int(m.body_rootid[self.wing_body_ids[0]])
        self._wing_quat0 = m.body_quat[self.wing_body_ids].copy()
        self._jnt = np.array([[m.joint(f"{j}_{s}").id for j in JOINTS] for s in self.sides])
        self._qadr = m.jnt_qposadr[self._jnt]
        self._dadr = m.jnt_dofadr[self._jnt]
        self._act = np.array([[m.actuator(f"{j}_{s}").id for j in JOINTS] for s in self.sides], dtype=np.int64)
        kp = m.actuator_gainprm[self._act, 0]
        kv = -m.actuator_biasprm[self._act, 2]
        self._ffv = np.ascontiguousarray(kv / kp)
        self._ffa = np.ascontiguousarray(m.dof_M0[self._dadr] / kp)
        self.wing_joint_ids = np.ascontiguousarray(self._jnt, dtype=np.int64)
        self.wing_dof_ids = np.ascontiguousarray(self._dadr, dtype=np.int64)
        self._free_qadr = self._free_dadr = None
        self.base_body_id, self.base_dof = self.root_body_id, -1
        if self.vehicle.free:
            fj = int(np.flatnonzero(m.jnt_type == mujoco.mjtJoint.mjJNT_FREE)[0])
            self._free_qadr, self._free_dadr = int(m.jnt_qposadr[fj]), int(m.jnt_dofadr[fj])
            self.base_body_id, self.base_dof = int(m.jnt_bodyid[fj]), self._free_dadr
            qa, da = self._free_qadr, self._free_dadr
            self._qpos_free = self.data.qpos[qa:qa + 7]  # views, made once
            self._qvel_free = self.data.qvel[da:da + 6]
        self.clamp_body = bool(clamp_body)
        self.body_twist = np.zeros(6) if body_twist is None else np.array(body_twist, dtype=float)
        if self.body_twist.shape != (6,) or not np.all(np.isfinite(self.body_twist)):
            raise ValueError(f"body_twist must be six finite numbers (m/s, rad/s), got {body_twist!r}")
        self.wind_world = np.array(wind_world, dtype=float)
        if self.wind_world.shape != (3,) or not np.all(np.isfinite(self.wind_world)):
            raise ValueError(f"wind_world must be three finite numbers (m/s), got {wind_world!r}")
        self.loads = Loads(self.sides, self.strips.n)
        #: (n_wings, n_strips, 3) elastic twist (rad), normal velocity (m/s), twist rate (rad/s) per strip
        self.strip_flex = np.zeros((len(self.sides), self.strips.n, 3))
        self._q = np.zeros((2, 3))
        self._qd = np.zeros((2, 3))
        self._qdd = np.zeros((2, 3))
        #: prescribed joint rates and accelerations of the current step (n_wings, 3), rad/s, rad/s^2
        self.reference_qd = self._qd
        self.reference_qdd = self._qdd
        self._phi_latch = np.full((2, 2), np.nan)
        self.on_half_wingbeat: list[Callable[["Simulator"], None]] = []
        self.on_wingbeat: list[Callable[["Simulator"], None]] = []
        if isinstance(aero, str):
            if aero not in AERO_MODELS:
                raise ValueError(f"aero = {aero!r}; available tiers: {sorted(AERO_MODELS)}")
            aero = AERO_MODELS[aero]()
        self.aero = aero
        self.aero.bind(self)
        if structure in (None, "rigid"):
            structure = None
        elif structure == "flexible":
            from .structure.wing import FlexibleWings

            if self.vehicle.structure is None:
                raise ValueError(f"vehicle {self.vehicle.name!r} defines no wing structure "
                                 "(wing_EI_root, wing_GJ_root)")
            structure = FlexibleWings(self.vehicle.structure)
        elif isinstance(structure, str):
            raise ValueError(f"structure = {structure!r}; available: 'rigid', 'flexible'")
        self.structure = structure
        if structure is not None:
            structure.bind(self)
        # the wrench handed to qfrc_applied: the structure's (aero plus elastic root reaction) if it has one
        self._hinge_wrench = getattr(structure, "hinge_wrench", None)
        if self._hinge_wrench is None:
            self._hinge_wrench = self.loads.wing_array
        self.kinematics = kinematics or self.vehicle.default_kinematics
        self.set_kinematics(self.kinematics)
        self.reset()

    # ----------------------------------------------------------------------------------- set-up
    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def steps_per_wingbeat(self) -> int:
        return int(round(1.0 / (self.kinematics.frequency * self.dt)))

    def set_kinematics(self, kinematics: Kinematics) -> None:
        """Use a new wingbeat law; the stroke-plane angle is applied to the wing mounts."""
        if not isinstance(kinematics, Kinematics):
            raise TypeError(f"kinematics must be a fmav_mujoco.kinematics.Kinematics, got {type(kinematics).__name__}")
        self.kinematics = kinematics
        beta = kinematics.stroke_plane_angle
        tilt = np.array([math.cos(beta / 2), 0.0, math.sin(beta / 2), 0.0])
        for i, b in enumerate(self.wing_body_ids):
            out = np.zeros(4)
            mujoco.mju_mulQuat(out, tilt, self._wing_quat0[i])
            self.model.body_quat[b] = out

    def reset(self, keyframe: str | None = "hover", position_world=None, quat_wxyz=None,
              velocity_world=None, angular_velocity_body=None) -> None:
        """Reset to a keyframe (if the model has it) with the wings on their reference trajectory at
        phase 0, optionally overriding the body pose and velocity.

        position_world and quat_wxyz set the body pose. For a free vehicle, velocity_world (m/s) and
        angular_velocity_body (rad/s) are those of the whole vehicle: the body's own velocity is
        chosen so that the vehicle's linear momentum is M v and its angular momentum about its CoM
        is I omega (default zero), so the moving wings do not kick the body at the start.
        """
        m, d = self.model, self.data
        kid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, keyframe) if keyframe else -1
        if kid >= 0:
            mujoco.mj_resetDataKeyframe(m, d, kid)
        else:
            mujoco.mj_resetData(m, d)
        if self._free_qadr is not None:
            qa, da = self._free_qadr, self._free_dadr
            for name, value, target, sl, n in (("position_world", position_world, d.qpos, slice(qa, qa + 3), 3),
                                               ("quat_wxyz", quat_wxyz, d.qpos, slice(qa + 3, qa + 7), 4),
                                               ("velocity_world", velocity_world, d.qvel, slice(da, da + 3), 3),
                                               ("angular_velocity_body", angular_velocity_body, d.qvel,
                                                slice(da + 3, da + 6), 3)):
                if value is None:
                    continue
                arr = np.asarray(value, dtype=float)
                if arr.shape != (n,) or not np.all(np.isfinite(arr)):
                    raise ValueError(f"{name} must be {n} finite numbers, got {value!r}")
                if name == "quat_wxyz":
                    if np.linalg.norm(arr) == 0:
                        raise ValueError("quat_wxyz must not be zero")
                    arr = arr / np.linalg.norm(arr)
                target[sl] = arr
            self._clamp_qpos = d.qpos[qa:qa + 7].copy()
            if self.clamp_body:
                d.qvel[da:da + 6] = self.body_twist
        self.phase = 0.0
        self.wingbeat = 0
        self._phi_latch[:] = np.nan
        self._down = np.ones(2, dtype=bool)
        self._half = 0
        self.kinematics.evaluate(0.0, self._q, self._qd, self._qdd)
        for w in range(len(self.sides)):
            d.qpos[self._qadr[w]] = self._q[w]
            d.qvel[self._dadr[w]] = self._qd[w]
        if self._free_qadr is not None and not self.clamp_body:
            v = np.zeros(3) if velocity_world is None else d.qvel[self._free_dadr:self._free_dadr + 3].copy()
            w = np.zeros(3) if angular_velocity_body is None else d.qvel[self._free_dadr + 3:self._free_dadr + 6].copy()
            self._match_momentum(v, w)
        self.aero.reset()
        self.strip_flex[:] = 0.0
        if self.structure is not None:
            self.structure.reset()
        self._sum_qpos = np.zeros(7)
        self._sum_qvel = np.zeros(6)
        self._n_sum = 0
        self._halves: list = []
        self.wingbeat_mean: BodyState | None = None
        mujoco.mj_forward(m, d)
        self._warnings0 = np.array([w.number for w in d.warning])

    def _match_momentum(self, v_world: np.ndarray, w_body: np.ndarray) -> None:
        """Set the free joint's velocity so the vehicle's momenta are M v and I w (w in the body frame)."""
        m, d = self.model, self.data
        da, root = self._free_dadr, self.root_body_id
        for _ in range(3):  # the angular correction moves the CoM velocity a little: iterate
            mujoco.mj_forward(m, d)
            mujoco.mj_subtreeVel(m, d)
            R = d.xmat[root].reshape(3, 3)
            inertia_world = R @ vehicle_inertia(self) @ R.T
            d.qvel[da + 3:da + 6] += R.T @ np.linalg.solve(inertia_world, inertia_world @ (R @ w_body)
                                                            - d.subtree_angmom[root])
            mujoco.mj_forward(m, d)
            mujoco.mj_subtreeVel(m, d)
            d.qvel[da:da + 3] += v_world - d.subtree_linvel[root]

    # ----------------------------------------------------------------------------------- stepping
    def step(self, n: int = 1) -> None:
        """Advance n physics steps: ``mj_step1`` -> :meth:`inject_loads` -> ``mj_step2`` ->
        :meth:`finish_step` (servo targets are only read by ``mj_step2``, so setting them after
        ``mj_step1`` is the same as before it)."""
        m, d = self.model, self.data
        for _ in range(n):
            mujoco.mj_step1(m, d)
            self.inject_loads()
            t_before = d.time
            mujoco.mj_step2(m, d)
            self.finish_step(t_before)

    # ------------------------------------------------------------------- split step (dm-control hooks)
    # The two halves of :meth:`step` around mj_step2, also for a caller that runs mj_step1 / mj_step2
    # itself (dm-control's composer calls mj_step2 then mj_step1 in Physics.step).
    def inject_loads(self) -> None:
        """Servo targets, aerodynamic (and structural) loads into ``qfrc_applied``; call after ``mj_step1``.

        Raises:
            SimulationDiverged: if the loads become non-finite.
        """
        kin = self.kinematics
        if isinstance(kin, Harmonic):
            _harmonic_servo(kin.params, self.phase, kin.frequency, self._phi_latch, self._q, self._qd, self._qdd,
                            self._ffv, self._ffa, self._act, self.views.ctrl)
        else:
            kin.evaluate(self.phase, self._q, self._qd, self._qdd, self._phi_latch)
            _servo_ctrl(self._q, self._qd, self._qdd, self._ffv, self._ffa, self._act, self.views.ctrl)
        if not self.aero.step(self):
            raise SimulationDiverged(
                f"aerodynamic loads became non-finite at step time {self.data.time:.6f} s (wingbeat {self.wingbeat})")
        if self.structure is not None and not self.structure.step(self):
            raise SimulationDiverged(
                f"the wing structure became non-finite at step time {self.data.time:.6f} s (wingbeat {self.wingbeat})")
        v = self.views
        wrench_to_qfrc(self._hinge_wrench, v.xpos, v.xmat, v.xaxis, v.xanchor, self.wing_body_ids,
                       self.wing_joint_ids, self.wing_dof_ids, self.base_body_id, self.base_dof, v.qfrc_applied)

    def finish_step(self, time_before: float) -> None:
        """Bookkeeping after ``mj_step2`` (wingbeat means, phase, callbacks); time_before is ``data.time`` before it.

        Raises:
            SimulationDiverged: if MuJoCo reset an unstable state or reported a warning.
        """
        if self.data.time < time_before:
            raise SimulationDiverged(
                f"MuJoCo found an unstable state and reset itself at time {time_before:.6f} s "
                f"(wingbeat {self.wingbeat}, warnings {self.warnings() or 'none'})")
        if self._free_qadr is not None:
            if self.clamp_body:
                self._prescribe_body(self._free_qadr, self._free_dadr)
            self._sum_qpos += self._qpos_free
            self._sum_qvel += self._qvel_free
            self._n_sum += 1
        self._advance_phase(self.kinematics.frequency * self.model.opt.timestep)

    def _prescribe_body(self, qa: int, da: int) -> None:
        d = self.data
        tw = self.body_twist
        t = d.time
        d.qpos[qa:qa + 3] = self._clamp_qpos[0:3] + tw[0:3] * t
        if np.any(tw[3:6]):
            turn = np.zeros(4)
            mujoco.mju_axisAngle2Quat(turn, tw[3:6] / np.linalg.norm(tw[3:6]), np.linalg.norm(tw[3:6]) * t)
            q = np.zeros(4)
            mujoco.mju_mulQuat(q, self._clamp_qpos[3:7], turn)
            d.qpos[qa + 3:qa + 7] = q
        else:
            d.qpos[qa + 3:qa + 7] = self._clamp_qpos[3:7]
        d.qvel[da:da + 6] = tw

    def _advance_phase(self, f_dt: float) -> None:
        kin = self.kinematics
        harmonic = isinstance(kin, Harmonic)
        p = _phase_step(self.phase, f_dt, kin.params if harmonic else _NO_PARAMS, harmonic, self._down,
                        self._phi_latch)
        self.phase = p
        half_index = math.floor(2.0 * p)
        if half_index != self._half:
            self._half = half_index
            whole = half_index % 2 == 0
            if whole:
                self.wingbeat += 1
                self._check_health()
            self._update_mean()
            for cb in self.on_half_wingbeat:
                cb(self)
            if whole:
                for cb in self.on_wingbeat:
                    cb(self)

    def _check_health(self) -> None:
        d = self.data
        numbers = np.array([w.number for w in d.warning])
        new = np.flatnonzero(numbers > self._warnings0)
        if new.size or not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            names = [mujoco.mjtWarning(int(i)).name for i in new]
            raise SimulationDiverged(
                f"MuJoCo reported {names or 'non-finite state'} by time {d.time:.6f} s (wingbeat {self.wingbeat})"
            )

    def _update_mean(self) -> None:
        """Sliding mean over the last whole wingbeat (two half-wingbeat sums), set every half wingbeat."""
        if not self._n_sum:
            return
        self._halves.append((self._sum_qpos.copy(), self._sum_qvel.copy(), self._n_sum))
        self._sum_qpos[:] = 0.0
        self._sum_qvel[:] = 0.0
        self._n_sum = 0
        if len(self._halves) > 2:
            self._halves.pop(0)
        if len(self._halves) < 2:
            return
        n = sum(h[2] for h in self._halves)
        qm = sum(h[0] for h in self._halves) / n
        vm = sum(h[1] for h in self._halves) / n
        self.wingbeat_mean = BodyState(qm[0:3], qm[3:7] / np.linalg.norm(qm[3:7]), vm[0:3], vm[3:6])

    # ----------------------------------------------------------------------------------- outputs
    @property
    def body(self) -> BodyState:
        """Instantaneous body state (a copy)."""
        if self._free_qadr is None:
            raise AttributeError(f"vehicle {self.vehicle.name!r} has no free body")
        qa, da = self._free_qadr, self._free_dadr
        d = self.data
        return BodyState(d.qpos[qa:qa + 3].copy(), d.qpos[qa + 3:qa + 7].copy(), d.qvel[da:da + 3].copy(),
                         d.qvel[da + 3:da + 6].copy())

    @property
    def com_world(self) -> np.ndarray:
        """Centre of mass of the whole vehicle (body and wings), m, world frame."""
        return self.data.subtree_com[self.root_body_id].copy()

    @property
    def joint_angles(self) -> np.ndarray:
        """(n_wings, 3) [phi, theta, psi] joint angles, rad."""
        return self.data.qpos[self._qadr].copy()

    def reference(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference joint angles, rates and accelerations at the current phase, each (n_wings, 3)."""
        q, qd, qdd = np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3))
        self.kinematics.evaluate(self.phase, q, qd, qdd, self._phi_latch)
        n = len(self.sides)
        return q[:n], qd[:n], qdd[:n]

    @property
    def tracking_error(self) -> np.ndarray:
        """(n_wings, 3) reference minus actual joint angle, rad."""
        return self.reference()[0] - self.joint_angles

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised since the last reset, by name, and the aero tier's safeguards that
        acted (e.g. ``vortex_section_restarts``)."""
        out = {mujoco.mjtWarning(i).name: int(w.number - self._warnings0[i])
               for i, w in enumerate(self.data.warning) if w.number > self._warnings0[i]}
        if hasattr(self.aero, "warnings"):
            out.update(self.aero.warnings())
        return out
