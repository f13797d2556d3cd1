"""The composer task base for FMAV flight: the Simulator's per-step force injection inside dm-control.

Integration design (DESIGN 5 and 8)
-----------------------------------
* **One model, one data.** The root entity (:class:`~.arenas.FlightArena`) is the vehicle's own scene
  MJCF plus task sensors and obstacles, compiled once by ``composer.Environment`` into an
  ``mjcf.Physics``. After compilation (``after_compile``) the task builds a
  :class:`~fmav_mujoco.sim.Simulator` on that Physics' ``model.ptr`` / ``data.ptr`` (the raw
  ``mujoco.MjModel`` / ``mujoco.MjData``), so the Simulator's numba kinematics, aerodynamics and
  load kernels act directly on the composer physics; nothing is copied per step.
* **The step.** composer with ``legacy_step=True`` (the default, and required here) runs each
  physics step as ``before_substep -> mj_step2 -> mj_step1 -> after_substep``, so ``mj_step1`` has
  always been run on the current state when ``before_substep`` is called. ``before_substep`` is
  :meth:`Simulator.inject_loads` (servo targets from the wingbeat law, plus the residual joint
  targets of the residual interface; aero and structure loads; ``qfrc_applied``) and
  ``after_substep`` is :meth:`Simulator.finish_step` (wingbeat phase, stroke-reversal latches,
  wingbeat means). This is the body of :meth:`Simulator.step` cut at ``mj_step2``
  (``tests/test_tasks.py`` checks that both give the same trajectory). The environment
  (:class:`~.environment.FlightEnvironment`, a ``composer.Environment``) keeps composer's hook order
  but trims its per-step overhead: with no other substep hooks it calls :meth:`FlightTask.physics_substep`,
  which is exactly these two hooks around ``mj_step2`` / ``mj_step1``.
* **No recompilation per episode.** Episode randomisation (initial state, targets, corridor widths,
  pillar and doorway positions, gusts) writes the compiled model's geom poses and the data only;
  ``recompile_mjcf_every_episode=False`` is always passed to the environment.
* **Divergence.** :class:`~fmav_mujoco.sim.SimulationDiverged` from the hooks becomes dm-control's
  ``PhysicsError``; the environment is built with ``raise_exception_on_physics_error=False``, so the
  episode ends with reward 0 and discount 0.

Action interfaces (task kwarg ``action_interface``)
---------------------------------------------------
* ``"wingbeat"`` (default): control step = one nominal wingbeat; action (5,) in [-1, 1]:
  stroke amplitude (thrust), left-right amplitude difference (roll), mean stroke offset (pitch),
  split cycle (yaw), wingbeat frequency. Scaled by :attr:`FlightTask.ACTION_SCALES` (rad, rad, rad,
  downstroke fraction, relative frequency) around the hover trim. An action is latched at the next
  start of a downstroke (immediately when the control step begins there, which it does at the
  nominal frequency); each wing then takes up amplitude and offset at its stroke reversals.
* ``"residual"``: control step = 1/``control_substeps`` of a wingbeat (16-25, default 20); action (6,)
  in [-1, 1] times ``residual_scale`` (rad): joint-target residuals [stroke, deviation, pitch] x
  [left, right] added to the servo targets of the trimmed pattern generator (the wingbeat law).

Sensors (observables; noise by corruptors drawing from the environment's random state)
------------------------------------------------------------------------------------
All vehicle sensors are sampled ``samples_per_wingbeat`` times per nominal wingbeat and returned as the
mean of the last wingbeat's samples (wingbeat-averaged signals), body frame unless named otherwise:

* ``haltere`` (3,) rad/s: gyro with a MuJoCo sensor delay of ``haltere_delay_wingbeats`` wingbeats
  (with the one-wingbeat mean, about one wingbeat of effective latency);
* ``ocelli`` (3,) dimensionless: three photoreceptors looking forward-up, left-up and right-up (45 deg
  elevation), intensity ``0.2 + 0.8 max(0, n_i . z_world)``; no rendering;
* ``optic_flow`` (9,) rad/s: horizontal image motion at nine azimuths from -120 to 120 deg (body
  horizontal plane), analytic from a ray fan (``mj_multiRay`` against the arena's obstacles),
  velocimeter and gyro: ``e_i . (-(v - (v.d_i) d_i) / D_i - omega x d_i)`` with ``e_i = z x d_i``;
* ``ventral_flow`` (2,) rad/s: image motion of the floor below (the downward ray) along body x and
  y, ``-(v_x, v_y) / D + (omega_y, -omega_x)``: ground speed over height, as insects use it;
* ``proximity`` (9,) 1/m: inverse ray distances of the same fan (0 for no hit), only in arenas with
  walls;
* ``airspeed`` (3,) m/s: velocimeter minus the wind (antennae);
* ``wing_load`` (4,) N m: RMS over the wingbeat of the stroke and pitch servo torques (left, right);
* ``altitude`` (1,) m: downward (body -z) ray distance to the floor;
* ``accelerometer`` (3,) m/s^2 and ``compass`` (3,) (magnetometer, field units of the model).

Task inputs (``target_body``, ``landmark_body``, ``command``...) are added by each task;
``privileged=True`` adds the true state: ``position_world``, ``quat_wxyz``, ``velocity_world``,
``angular_velocity_body`` (instantaneous) and the current reward terms.

Rewards and terminations
------------------------
Rewards are products of ``dm_control.utils.rewards.tolerance`` factors in [0, 1] with margins in body
lengths ``L`` (the wing length) and wingbeats; :meth:`FlightTask.reward_terms` returns each factor.
Failure (discount 0): contact of the body or the wing envelope with anything, tilt beyond 90 deg,
distance beyond ``leash_lengths`` (10) L from the task's reference path, divergence.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import mujoco
import numpy as np
from dm_control import composer
from dm_control.composer.observation import observable
from dm_control.rl import control
from dm_control.utils import rewards
from dm_env import specs

from fmav_mujoco.control.wingbeat import apply_channels
from fmav_mujoco.sim import SimulationDiverged, Simulator
from fmav_mujoco.vehicles import JOINTS, VehicleSpec, load

from .arenas import ArenaSpec, FlightArena

__all__ = ["FlightTask", "cached_trim", "ACTION_INTERFACES", "FAN_AZIMUTHS_DEG"]

ACTION_INTERFACES = ("wingbeat", "residual")
FAN_AZIMUTHS_DEG = (-120.0, -90.0, -60.0, -30.0, 0.0, 30.0, 60.0, 90.0, 120.0)
_OCELLI_DIRECTIONS = np.array([[math.cos(math.radians(45)), 0.0, math.sin(math.radians(45))],
                               [0.0, math.cos(math.radians(45)), math.sin(math.radians(45))],
                               [0.0, -math.cos(math.radians(45)), math.sin(math.radians(45))]])
OCELLI_AMBIENT, OCELLI_GAIN = 0.2, 0.8
RAY_CUTOFF = 3.0

_TRIMS: dict = {}


def cached_trim(vehicle: VehicleSpec, aero: str = "quasi_steady", structure=None):
    """The vehicle's clamped hover trim with control derivatives, computed once per process and key."""
    key = (str(vehicle.path), vehicle.name, aero, structure)
    if key not in _TRIMS:
        from fmav_mujoco.control.trim import control_derivatives, trim

        result = trim(vehicle, aero=aero, structure=structure)
        control_derivatives(result, vehicle)
        _TRIMS[key] = result
    return _TRIMS[key]


def _noise(sigma: float):
    """An observable corruptor adding zero-mean Gaussian noise of standard deviation sigma."""
    if sigma <= 0:
        return None

    def corrupt(value, random_state):
        return value + random_state.normal(0.0, sigma, np.shape(value))

    return corrupt


def _rms(buffer):
    return np.sqrt(np.mean(np.square(buffer), axis=0))


class FlightTask(composer.Task):
    """Base of the FMAV flight tasks (hover and manoeuvre).

    Args:
        vehicle: preset name or MJCF path of a free-flying vehicle (default ``"fmav"``).
        aero: aerodynamic tier name passed to :class:`~fmav_mujoco.sim.Simulator` (``"quasi_steady"``
            default; ``"vortex"`` once it exists).
        structure: wing structure model: None/``"rigid"`` or ``"flexible"``.
        action_interface: ``"wingbeat"`` or ``"residual"`` (see the module docstring).
        control_substeps: control steps per wingbeat of the residual interface (16-25).
        residual_scale: joint-target residual per unit action, rad.
        sensor_noise: multiplier of the default sensor noise levels (0 switches noise off).
        haltere_delay_wingbeats: haltere transport delay, wingbeats.
        samples_per_wingbeat: sensor samples averaged per wingbeat (divides the steps per wingbeat).
        privileged: add the true state and the reward terms to the observations.
        trim_aero: aerodynamic tier for the hover trim (default ``"quasi_steady"``: cheap, and the
            vortex tier hovers close to it).
        leash_lengths: failure distance from the task's reference path, body lengths.
        arena: an :class:`~.arenas.ArenaSpec` (default: the open floor).
        start_height: nominal start height above the floor, m.
    """

    #: per-unit action scales of the wingbeat interface: amplitude (rad), roll amplitude difference
    #: (rad), stroke offset (rad), split-cycle difference (downstroke fraction), frequency (relative)
    ACTION_SCALES = np.array([0.5, 0.5, 0.5, 0.15, 0.05])
    WINGBEAT_ACTIONS = ("amplitude", "roll", "pitch", "yaw", "frequency")
    #: sensor layout (read by the baseline controllers): ocelli directions (body frame), photoreceptor
    #: model I = ambient + gain max(0, n . z_world), ray-fan azimuths (deg, body horizontal plane)
    ocelli_directions = _OCELLI_DIRECTIONS
    ocelli_ambient, ocelli_gain = OCELLI_AMBIENT, OCELLI_GAIN
    fan_azimuths_deg = FAN_AZIMUTHS_DEG
    #: default sensor noise standard deviations (multiplied by ``sensor_noise``)
    NOISE = {"haltere": 0.05, "ocelli": 0.005, "optic_flow": 0.05, "ventral_flow": 0.05, "proximity": 0.02,
             "airspeed": 0.01, "wing_load": 1e-6, "altitude": 0.002, "accelerometer": 0.05, "compass": 0.002}

    def __init__(self, vehicle: str = "fmav", aero: str = "quasi_steady", structure: str | None = None,
                 action_interface: str = "wingbeat", control_substeps: int = 20, residual_scale: float = 0.1,
                 sensor_noise: float = 1.0, haltere_delay_wingbeats: float = 0.5, samples_per_wingbeat: int = 4,
                 privileged: bool = False, trim_aero: str = "quasi_steady", leash_lengths: float = 10.0,
                 arena: ArenaSpec | None = None, start_height: float = 0.3) -> None:
        if action_interface not in ACTION_INTERFACES:
            raise ValueError(f"action_interface = {action_interface!r}; available: {ACTION_INTERFACES}")
        if not isinstance(aero, str):
            raise TypeError(f"aero must be a tier name (str), got {type(aero).__name__}")
        for name, value in (("sensor_noise", sensor_noise), ("haltere_delay_wingbeats", haltere_delay_wingbeats),
                            ("residual_scale", residual_scale)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value!r} must be finite and >= 0")
        if not (math.isfinite(leash_lengths) and leash_lengths > 0):
            raise ValueError(f"leash_lengths = {leash_lengths!r} must be positive")
        self.vehicle = load(vehicle) if not isinstance(vehicle, VehicleSpec) else vehicle
        if not self.vehicle.free:
            raise ValueError(f"vehicle {self.vehicle.name!r} has no free body: it cannot fly a task")
        self.aero_name = aero
        self.structure_name = structure
        self.action_interface = action_interface
        self._is_residual = action_interface == "residual"
        self.privileged = bool(privileged)
        self.trim = cached_trim(self.vehicle, trim_aero, structure)
        self.length = float(self.vehicle.planform.length)
        self.frequency = float(self.trim.kinematics.frequency)
        dt = float(self.vehicle.model.opt.timestep)
        self.steps_per_wingbeat = int(round(1.0 / (self.frequency * dt)))
        if abs(self.steps_per_wingbeat * self.frequency * dt - 1.0) > 1e-9:
            raise ValueError(f"the physics step {dt} s does not divide the wingbeat 1/{self.frequency} s")
        n = self.steps_per_wingbeat
        if action_interface == "residual":
            ok = [k for k in range(16, 26) if n % k == 0]
            if control_substeps not in ok:
                raise ValueError(f"control_substeps = {control_substeps!r}: must divide the {n} physics steps per "
                                 f"wingbeat and lie in 16-25; possible: {ok}")
            control_steps = n // control_substeps
        else:
            control_steps = n
        if samples_per_wingbeat < 1 or n % samples_per_wingbeat:
            raise ValueError(f"samples_per_wingbeat = {samples_per_wingbeat!r} must divide the {n} physics steps "
                             f"per wingbeat")
        self.samples_per_wingbeat = int(samples_per_wingbeat)
        self.residual_scale = float(residual_scale)
        self.sensor_noise = float(sensor_noise)
        self.leash = leash_lengths * self.length
        self.start_height = float(start_height)
        self.half_span = float(abs(self.vehicle.model.body("wing_left").pos[1]) + self.length)
        self._arena = FlightArena(spec=arena or ArenaSpec(), haltere_delay=haltere_delay_wingbeats / self.frequency,
                                  physics_timestep=dt, envelope_radius=self.half_span)
        self.set_timesteps(control_timestep=control_steps * dt, physics_timestep=dt)
        self.sim: Simulator | None = None
        self._residual = np.zeros(6)
        self._pending = np.zeros(5)
        self._have_pending = False
        self._diverged = False
        self._contact = False
        self._t_before = 0.0
        self._terms: dict = {}
        self._success = False
        self._failure = ""
        self._last_action = np.zeros(self.n_actions)
        self._fan_body = np.array([[math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0]
                                   for a in FAN_AZIMUTHS_DEG])
        self._fan_e_body = np.cross([0.0, 0.0, 1.0], self._fan_body)
        self._observables = self._build_observables()

    # -------------------------------------------------------------------------------- composer API
    @property
    def root_entity(self):
        return self._arena

    @property
    def task_observables(self):
        return self._observables

    @property
    def n_actions(self) -> int:
        return 5 if self.action_interface == "wingbeat" else 6

    def action_spec(self, physics):
        if self.action_interface == "wingbeat":
            names = self.WINGBEAT_ACTIONS
        else:
            names = tuple(f"residual_{j}_{s}" for s in self.vehicle.sides for j in JOINTS)
        return specs.BoundedArray((self.n_actions,), np.float64, -np.ones(self.n_actions), np.ones(self.n_actions),
                                  name="\t".join(names))

    def after_compile(self, physics, random_state):
        m, d = physics.model.ptr, physics.data.ptr
        base = self.trim.kinematics
        kin = base.replace()
        self.sim = Simulator(self.vehicle, aero=self.aero_name, kinematics=kin, structure=self.structure_name,
                             model=m, data=d)
        self._base_params = base.params.copy()
        self._m, self._d = m, d
        sim = self.sim
        self._root = sim.root_body_id
        self._act_ids = sim._act.reshape(-1)
        lo, hi = int(self._act_ids.min()), int(self._act_ids.max()) + 1
        if hi - lo != self._act_ids.size or np.any(np.diff(self._act_ids) != 1):
            raise ValueError("the wing actuators must be declared contiguously (stroke, deviation, pitch per wing)")
        self._ctrl_wings = d.ctrl[lo:hi]
        self._sensor = {}
        for name in ("gyro", "accelerometer", "velocimeter", "haltere", "compass"):
            sid = m.sensor(name).id
            self._sensor[name] = d.sensordata[m.sensor_adr[sid]:m.sensor_adr[sid] + m.sensor_dim[sid]]
        self._xmat_root = d.xmat[self._root]
        self._xpos_root = d.xpos[self._root]
        self._com = d.subtree_com[self._root]
        self._act_force = d.actuator_force
        self._load_ids = np.array([sim._act[w, j] for w in range(len(sim.sides)) for j in (0, 2)])
        self._env_geom = m.geom("envelope").id
        self._obstacle_ids = np.array([m.geom(g.name).id for g in self._arena.obstacles], dtype=int)
        self._ray_vec = np.zeros(3 * len(FAN_AZIMUTHS_DEG))
        self._ray_dist = np.zeros(len(FAN_AZIMUTHS_DEG))
        self._ray_geom = np.zeros(len(FAN_AZIMUTHS_DEG), dtype=np.int32)
        self._down_dist = np.zeros(1)
        self._down_geom = np.zeros(1, dtype=np.int32)
        self._groups = np.array([1, 1, 0, 0, 0, 0], dtype=np.uint8)
        self._cache_time = -1.0
        sim.on_wingbeat.append(self._on_wingbeat)

    # -------------------------------------------------------------------------------- episodes
    def initialize_episode(self, physics, random_state):
        """Reset the trim wingbeat, then let the task place the vehicle (:meth:`_initialize`)."""
        sim = self.sim
        sim.kinematics.params[:] = self._base_params
        sim.kinematics.frequency = self.frequency
        sim.wind_world[:] = 0.0
        self._d.xfrc_applied[:] = 0.0
        self._residual[:] = 0.0
        self._have_pending = False
        self._diverged = False
        self._contact = False
        self._success = False
        self._failure = ""
        self._last_action[:] = 0.0
        self._cache_time = -1.0
        self._initialize(physics, random_state)
        self._terms = {}

    def _initialize(self, physics, random_state) -> None:
        """Task-specific episode set-up; the default starts near hover at the nominal point."""
        self.reset_vehicle(random_state, self.nominal_start())

    def nominal_start(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.start_height])

    def reset_vehicle(self, random_state, position_world, yaw: float = 0.0, position_noise: float | None = None,
                      tilt_deg: float = 5.0, yaw_noise_deg: float = 10.0, speed_noise: float = 0.02,
                      velocity_world=None) -> None:
        """Reset the Simulator to the trim wingbeat with a randomised pose near ``position_world`` (m).

        position_noise: uniform offset per axis, m (default a quarter body length); tilt_deg: largest
        random tilt, deg; yaw_noise_deg: uniform heading noise around ``yaw`` (rad); speed_noise:
        uniform velocity per axis, m/s, added to ``velocity_world`` (m/s, default zero).
        """
        pn = 0.25 * self.length if position_noise is None else position_noise
        pos = np.asarray(position_world, dtype=float) + random_state.uniform(-pn, pn, 3)
        axis = random_state.normal(size=3)
        axis[2] = 0.0
        axis /= max(np.linalg.norm(axis), 1e-12)
        tilt = math.radians(tilt_deg) * random_state.uniform(0.0, 1.0)
        q_tilt = np.concatenate([[math.cos(tilt / 2)], math.sin(tilt / 2) * axis])
        psi = yaw + math.radians(yaw_noise_deg) * random_state.uniform(-1.0, 1.0)
        q_yaw = np.array([math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)])
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, q_yaw, q_tilt)
        vel = np.zeros(3) if velocity_world is None else np.asarray(velocity_world, dtype=float)
        vel = vel + random_state.uniform(-speed_noise, speed_noise, 3)
        self.sim.reset(position_world=pos, quat_wxyz=quat, velocity_world=vel)

    # -------------------------------------------------------------------------------- stepping hooks
    def before_step(self, physics, action, random_state):
        a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        if a.shape != (self.n_actions,):
            raise ValueError(f"action has shape {a.shape}; expected ({self.n_actions},) for the "
                             f"{self.action_interface!r} interface")
        self._last_action[:] = a
        if self.action_interface == "residual":
            self._residual[:] = self.residual_scale * a
        else:
            self._pending[:] = a * self.ACTION_SCALES
            self._have_pending = True
            frac = self.sim.phase - math.floor(self.sim.phase)
            if frac < 1e-9 or frac > 1 - 1e-9:
                self._apply_pending()
        self._before_control_step(physics, random_state)

    def _before_control_step(self, physics, random_state) -> None:
        """Task hook at each control step (disturbances)."""

    def _on_wingbeat(self, sim) -> None:
        if self._have_pending:
            self._apply_pending()

    def _apply_pending(self) -> None:
        p = self._pending
        kin = self.sim.kinematics
        apply_channels(self._base_params, kin.params, p[0], p[1], p[2], p[3])
        kin.frequency = self.frequency * (1.0 + p[4])
        self._have_pending = False

    def before_substep(self, physics, action, random_state):
        try:
            self.sim.inject_loads()
        except SimulationDiverged as exc:
            self._diverged = True
            raise control.PhysicsError(str(exc)) from None
        if self._is_residual:
            self._ctrl_wings += self._residual
        self._t_before = self._d.time

    def after_substep(self, physics, random_state):
        try:
            self.sim.finish_step(self._t_before)
        except SimulationDiverged as exc:
            self._diverged = True
            raise control.PhysicsError(str(exc)) from None
        if self._d.ncon:
            self._contact = True  # any contact, however brief (all contacts involve the vehicle)

    def physics_substep(self) -> None:
        """``before_substep``, ``mj_step2``, ``mj_step1``, ``after_substep`` in one call (what
        :class:`~.environment.FlightEnvironment` runs when no other substep hooks exist)."""
        sim, d = self.sim, self._d
        try:
            sim.inject_loads()
        except SimulationDiverged as exc:
            self._diverged = True
            raise control.PhysicsError(str(exc)) from None
        if self._is_residual:
            self._ctrl_wings += self._residual
        t = d.time
        mujoco.mj_step2(self._m, d)
        mujoco.mj_step1(self._m, d)
        try:
            sim.finish_step(t)
        except SimulationDiverged as exc:
            self._diverged = True
            raise control.PhysicsError(str(exc)) from None
        if d.ncon:
            self._contact = True

    # -------------------------------------------------------------------------------- state helpers
    def position(self) -> np.ndarray:
        """Vehicle CoM (body and wings), m, world frame: the wingbeat mean once one exists."""
        st = self.sim.wingbeat_mean
        if st is not None:
            return st.position_world
        return self._xpos_root.copy()

    def velocity(self) -> np.ndarray:
        """Body velocity, m/s, world frame: the wingbeat mean once one exists."""
        st = self.sim.wingbeat_mean
        if st is not None:
            return st.velocity_world
        da = self.sim._free_dadr
        return self._d.qvel[da:da + 3].copy()

    def rates(self) -> np.ndarray:
        """Body angular velocity, rad/s, body frame: the wingbeat mean once one exists."""
        st = self.sim.wingbeat_mean
        if st is not None:
            return st.angular_velocity_body
        da = self.sim._free_dadr
        return self._d.qvel[da + 3:da + 6].copy()

    def up_cosine(self) -> float:
        """cos of the angle between the body z axis and world z (instantaneous)."""
        return float(self._xmat_root[8])

    def heading(self) -> float:
        """Yaw of the body x axis about world z, rad (instantaneous)."""
        return math.atan2(self._xmat_root[3], self._xmat_root[0])

    def rotation(self) -> np.ndarray:
        """(3, 3) body-to-world rotation (a copy)."""
        return self._xmat_root.reshape(3, 3).copy()

    def to_body(self, v_world) -> np.ndarray:
        return self._xmat_root.reshape(3, 3).T @ np.asarray(v_world, dtype=float)

    def _cast_rays(self) -> None:
        """The horizontal ray fan and the downward ray from the body origin (cached per physics time)."""
        t = self._d.time
        if t == self._cache_time:
            return
        self._cache_time = t
        R = self._xmat_root.reshape(3, 3)
        self._ray_vec[:] = (self._fan_body @ R.T).reshape(-1)
        m, d = self._m, self._d
        mujoco.mj_multiRay(m, d, self._xpos_root, self._ray_vec, self._groups, 1, self._root, self._ray_geom,
                           self._ray_dist, None, len(FAN_AZIMUTHS_DEG), RAY_CUTOFF)
        down = -R[:, 2].copy()
        mujoco.mj_multiRay(m, d, self._xpos_root, down, self._groups, 1, self._root, self._down_geom,
                           self._down_dist, None, 1, 10.0)

    # -------------------------------------------------------------------------------- sensors
    def _obs_haltere(self, physics):
        return self._sensor["haltere"].copy()

    def _obs_ocelli(self, physics):
        z_body = self._xmat_root.reshape(3, 3)[2, :]  # world z in body coordinates (row 2 of R)
        return OCELLI_AMBIENT + OCELLI_GAIN * np.maximum(0.0, _OCELLI_DIRECTIONS @ z_body)

    def _obs_optic_flow(self, physics):
        self._cast_rays()
        v = self._sensor["velocimeter"]
        inv = np.where(self._ray_geom >= 0, 1.0 / np.maximum(self._ray_dist, 1e-3), 0.0)
        # rays in the body's horizontal plane: e_i is perpendicular to d_i, so (v_perp . e_i) = v . e_i,
        # and (omega x d_i) . e_i = omega . (d_i x e_i) = omega_z
        return -(self._fan_e_body @ v) * inv - self._sensor["gyro"][2]

    def _obs_ventral_flow(self, physics):
        self._cast_rays()
        v = self._sensor["velocimeter"]
        w = self._sensor["gyro"]
        inv = 1.0 / max(self._down_dist[0], 1e-3) if self._down_geom[0] >= 0 else 0.0
        # d = -z_body: flow = -(v - (v.d) d) / D - omega x d, image-plane components along body x, y
        return np.array([-v[0] * inv + w[1], -v[1] * inv - w[0]])

    def _obs_proximity(self, physics):
        self._cast_rays()
        return np.where(self._ray_geom >= 0, 1.0 / np.maximum(self._ray_dist, 1e-3), 0.0)

    def _obs_airspeed(self, physics):
        return self._sensor["velocimeter"] - self._xmat_root.reshape(3, 3).T @ self.sim.wind_world

    def _obs_wing_load(self, physics):
        return self._act_force[self._load_ids].copy()

    def _obs_altitude(self, physics):
        self._cast_rays()
        return np.array([self._down_dist[0] if self._down_geom[0] >= 0 else 10.0])

    def _obs_accelerometer(self, physics):
        return self._sensor["accelerometer"].copy()

    def _obs_compass(self, physics):
        return self._sensor["compass"].copy()

    def _build_observables(self) -> OrderedDict:
        n = self.steps_per_wingbeat
        k = self.samples_per_wingbeat
        interval = n // k
        obs = OrderedDict()
        names = ["haltere", "ocelli", "optic_flow", "ventral_flow", "airspeed", "wing_load", "altitude",
                 "accelerometer", "compass"]
        if self._arena.spec.kind != "open":
            names.insert(3, "proximity")
        for name in names:
            agg = _rms if name == "wing_load" else "mean"
            o = observable.Generic(getattr(self, f"_obs_{name}"), update_interval=interval, buffer_size=k,
                                   aggregator=agg, corruptor=_noise(self.sensor_noise * self.NOISE[name]))
            o.enabled = True
            obs[name] = o
        for name, fn in self._task_inputs().items():
            o = observable.Generic(fn)
            o.enabled = True
            obs[name] = o
        if self.privileged:
            def qpos(sl):
                def f(physics):
                    qa = self.sim._free_qadr
                    return self._d.qpos[qa + sl.start:qa + sl.stop].copy()
                return f

            def qvel(sl):
                def f(physics):
                    da_ = self.sim._free_dadr
                    return self._d.qvel[da_ + sl.start:da_ + sl.stop].copy()
                return f

            for name, fn in (("position_world", qpos(slice(0, 3))), ("quat_wxyz", qpos(slice(3, 7))),
                             ("velocity_world", qvel(slice(0, 3))), ("angular_velocity_body", qvel(slice(3, 6))),
                             ("reward_terms", lambda physics: np.array(list(self.reward_terms(physics).values())))):
                o = observable.Generic(fn)
                o.enabled = True
                obs[name] = o
        return obs

    def _task_inputs(self) -> dict:
        """Task-input observables {name: callable(physics)}; overridden by the tasks."""
        return {}

    # -------------------------------------------------------------------------------- rewards
    def upright(self) -> float:
        """tolerance of the tilt angle: 1 within 5 deg, 0.1 at 90 deg (gaussian)."""
        tilt = math.acos(max(-1.0, min(1.0, self.up_cosine())))
        return float(rewards.tolerance(tilt, bounds=(0.0, math.radians(5.0)), margin=math.radians(85.0)))

    def calm(self) -> float:
        """(1 + tolerance(|mean body rate|, margin 0.5 rad per wingbeat)) / 2."""
        w = float(np.linalg.norm(self.rates()))
        return 0.5 * (1.0 + float(rewards.tolerance(w, bounds=(0.0, 0.0), margin=0.5 * self.frequency)))

    def effort(self) -> float:
        """(4 + tolerance(|action| / sqrt(n), margin 1, quadratic)) / 5."""
        a = float(np.linalg.norm(self._last_action)) / math.sqrt(self.n_actions)
        return (4.0 + float(rewards.tolerance(a, bounds=(0.0, 0.0), margin=1.0, sigmoid="quadratic"))) / 5.0

    def reward_terms(self, physics=None) -> "OrderedDict[str, float]":
        """The reward factors of the current state, each in [0, 1] (their product is the reward)."""
        return OrderedDict()

    def get_reward(self, physics):
        self._terms = self.reward_terms(physics)
        r = 1.0
        for v in self._terms.values():
            r *= v
        return float(min(1.0, max(0.0, r)))

    # -------------------------------------------------------------------------------- termination
    def reference_distance(self) -> float:
        """Distance from the task's reference path, m (default: from the nominal start)."""
        return float(np.linalg.norm(self._com - self.nominal_start()))

    def mark_diverged(self, message: str = "") -> None:
        """Record a divergence found by the environment (a MuJoCo warning): the episode failed."""
        self._diverged = True
        self._failure = "divergence"

    def failure(self) -> str:
        """The failure reason of the current state, or "" (contact, tilt, leash, divergence)."""
        if self._diverged:
            return "divergence"
        if not (np.all(np.isfinite(self._d.qpos)) and np.all(np.isfinite(self._d.qvel))):
            return "divergence"
        if self._contact or self._d.ncon > 0:
            return "contact"
        for g in self._obstacle_ids:
            if mujoco.mj_geomDistance(self._m, self._d, self._env_geom, int(g), 0.05, None) < 0.0:
                return "contact"
        if self.up_cosine() < 0.0:
            return "tilt"
        if self.reference_distance() > self.leash:
            return "distance"
        return ""

    def succeeded(self) -> bool:
        """Task completed (ends the episode with discount 1); default never."""
        return False

    def after_step(self, physics, random_state):
        """Evaluate failure and success once per control step (composer asks for the discount first)."""
        self._failure = self.failure()
        if not self._failure and self.succeeded():
            self._success = True

    def should_terminate_episode(self, physics):
        return bool(self._failure) or self._success

    def get_discount(self, physics):
        return 0.0 if self._failure else 1.0

    @property
    def failure_reason(self) -> str:
        """Why the last episode ended in failure ("" if it did not)."""
        return self._failure

    @property
    def success(self) -> bool:
        return self._success
