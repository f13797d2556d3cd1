"""Sensor-rich baseline controllers for the FMAV tasks: many simple loops, each fed by its own sensor.

The controller acts once per wingbeat through the wingbeat-level action interface of
:mod:`fmav_mujoco.tasks` and reads only the task's observations (wingbeat-averaged sensor signals and
the task inputs), never the simulator state. Estimates and loops, all on wingbeat means:

* **attitude** (roll, pitch): the up-vector in the body frame from the three **ocelli**
  intensities (inverting ``I_i = a + b n_i . z``), PD loops to body torques with the rate from the
  **halteres**;
* **heading**: the landmark direction (``landmark_body``) in the heading frame, PD with the haltere
  yaw rate;
* **height and climb rate**: the downward **altitude rangefinder** (height = range x cos tilt; rate =
  its change per wingbeat), a PI loop on height to the stroke-amplitude channel;
* **horizontal speed**: the **airspeed** (antennae) in the heading frame plus a slow wind estimate:
  the ground speed from the drift of the visual target (``target_body``) where there is one, else
  from the **ventral optic flow** (flow x height, derotated by the halteres), minus the airspeed; PI loops
  to tilt commands; the airspeed alone cancels the speed-induced moments with the trim's speed
  derivatives (indoors, where the ray fan sees walls, there is no wind and the estimate is off);
* **position**: the task's target (``target_body`` / ``waypoint_body``) sets a speed-limited velocity
  command (cascaded P -> PI);
* **centring** (corridor): lateral wall distances from the **optic flow** of the side rays
  (translational flow ``F + omega_z`` = v sin^2(a) / d_perp, with v from the airspeed and omega_z from
  the halteres); the vehicle steers toward the side with more room;
* **avoidance** (room): the ray fan's **proximity** pushes the velocity command away from obstacles
  closer than ``avoid_distance``.

Forces and torques become wingbeat-channel offsets through the trim's control derivatives (as in
:class:`~fmav_mujoco.control.controllers.HoverController`), so the gains are natural frequencies (rad/s)
and damping ratios.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..sim import vehicle_inertia

__all__ = ["BaselineGains", "BaselineController", "RandomController", "TASK_GAINS", "drag_derivatives"]

@dataclass(frozen=True)
class BaselineGains:
    """Loop gains: natural frequencies (rad/s), damping ratios, integral rates (1/s), limits (SI).

    Attributes:
        altitude_omega, altitude_zeta, altitude_integral: height loop.
        position_omega, position_zeta, position_integral: horizontal position/velocity loops.
        attitude_omega: roll/pitch loop; yaw_omega: heading loop.
        max_tilt: tilt command limit, rad; max_speed: horizontal speed command limit, m/s;
        max_climb: vertical speed command limit, m/s.
        centring_gain: lateral speed per metre of centring error, 1/s.
        avoid_distance: obstacle distance below which the avoidance pushes, m; avoid_gain: m/s per
            unit of (avoid_distance / distance - 1).
        rate_lead: wingbeats of linear extrapolation of the haltere rate (compensates its latency);
        attitude_lead: wingbeats of extrapolation of the ocelli attitude with that rate (the
            wingbeat mean lags by half a wingbeat).
        drag_feedforward: fraction of the wind's drag (drag derivatives x estimated wind) fed forward.
        avoid_lookahead: an obstacle ahead closer than avoid_lookahead x avoid_distance steers the
            vehicle sideways; avoid_corridor: half-width of the swept path, m; avoid_smoothing:
            per-wingbeat smoothing factor of the avoidance command.
        cruise_fraction: lowest speed toward a waypoint, as a fraction of max_speed (the task moves the
            waypoint on once it is passed).
        wind_filter: per-wingbeat gain of the wind estimate (ventral-flow ground speed minus
            airspeed), dimensionless in (0, 1]; wind_filter_visual: the same when the ground speed
            comes from the drift of a visual target (``target_body``).
    """

    altitude_omega: float = 5.0
    altitude_zeta: float = 0.9
    altitude_integral: float = 1.0
    position_omega: float = 3.0
    position_zeta: float = 1.8
    position_integral: float = 0.3
    attitude_omega: float = 8.0
    yaw_omega: float = 4.0
    max_tilt: float = math.radians(20.0)
    max_speed: float = 0.3
    max_climb: float = 0.3
    centring_gain: float = 1.0
    avoid_distance: float = 0.2
    avoid_gain: float = 0.15
    avoid_lookahead: float = 1.5
    avoid_corridor: float = 0.1
    avoid_smoothing: float = 0.5
    wind_filter: float = 0.1
    wind_filter_visual: float = 0.3
    cruise_fraction: float = 0.7
    rate_lead: float = 0.0
    drag_feedforward: float = 1.0
    attitude_lead: float = 0.0


_DRAG: dict = {}

#: per-task gain changes of the default gains (task class name -> BaselineGains fields)
#: (speed-tracking tasks keep a lighter-damped velocity loop; position-holding tasks under gusts need more)
TASK_GAINS: dict[str, dict] = {"RoomObstacles": {"max_speed": 0.15},
                               "ForwardFlight": {"position_zeta": 1.1},
                               "CorridorCentering": {"position_zeta": 1.1}}


def drag_derivatives(task, dv: float = 0.1) -> np.ndarray:
    """(3,) wingbeat-mean aerodynamic force derivatives dFx/du, dFy/dv, dFz/dw (N per m/s, body frame).

    From clamped-body runs of the trimmed wingbeat at a prescribed body velocity of +-dv (m/s) along
    each axis (the flapping counter-force), with the trim's aero tier; cached per vehicle and trim.
    """
    from ..sim import Simulator
    from .trim import measure_wrench

    aero = task.trim.aero  # the tier the trim and its control derivatives were computed with
    key = (str(task.vehicle.path), aero, id(task.trim))
    if key not in _DRAG:
        out = np.zeros(3)
        for j in range(3):
            f = []
            for sgn in (1.0, -1.0):
                twist = np.zeros(6)
                twist[j] = sgn * dv
                sim = Simulator(task.vehicle, aero=aero, kinematics=task.trim.kinematics.replace(),
                                clamp_body=True, body_twist=twist, structure=task.structure_name)
                f.append(measure_wrench(sim)[0][j])
            out[j] = (f[0] - f[1]) / (2 * dv)
        _DRAG[key] = out
    return _DRAG[key]


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


class BaselineController:
    """Sensor-fed per-axis loops for every FMAV task (wingbeat action interface).

    Args:
        env: an environment from :func:`fmav_mujoco.tasks.load` with ``action_interface="wingbeat"``;
            the controller reads the vehicle constants (mass, inertia, trim derivatives, action
            scales, wingbeat period) from ``env.task`` and the state only from observations.
        gains: :class:`BaselineGains` (default: the defaults with the :data:`TASK_GAINS` changes of the task).

    Call it with a ``dm_env.TimeStep`` to get the action; it resets itself on the first step of an
    episode.
    """

    def __init__(self, env, gains: BaselineGains | None = None) -> None:
        task = env.task
        if getattr(task, "action_interface", None) != "wingbeat":
            raise ValueError("BaselineController needs the 'wingbeat' action interface")
        self.task = task
        self.gains = gains or BaselineGains(**TASK_GAINS.get(type(task).__name__, {}))
        tr = task.trim
        self._diag = np.diag(tr.derivatives).copy()
        self._speed = tr.speed_derivatives.copy()
        damping = np.maximum(-np.diag(tr.rate_derivatives), 0.0)
        self.mass = task.vehicle.total_mass
        self.g = float(np.linalg.norm(task.vehicle.model.opt.gravity))
        self.inertia = np.diag(vehicle_inertia(task.sim)).copy()
        g = self.gains
        omegas = np.array([g.attitude_omega, g.attitude_omega, g.yaw_omega])
        p2 = np.maximum(omegas, damping / self.inertia)
        self.kp_att = self.inertia * omegas * p2
        self.kd_att = np.maximum(self.inertia * (omegas + p2) - damping, 0.0)
        self.period = 1.0 / task.frequency
        self._drag = drag_derivatives(task)
        self.scales = task.ACTION_SCALES
        # sensor layout (directions and photoreceptor model) as the task declares it
        self._ocelli_inv = np.linalg.inv(np.asarray(task.ocelli_directions))
        self._ocelli_ab = (float(task.ocelli_ambient), float(task.ocelli_gain))
        self._az = np.radians(np.asarray(task.fan_azimuths_deg))
        self.reset()

    def reset(self) -> None:
        self._int = np.zeros(3)
        self._h_prev: float | None = None
        self._vz = 0.0
        self._wind = np.zeros(2)
        self._omega_prev: np.ndarray | None = None
        self._h0: float | None = None
        self._e_prev: np.ndarray | None = None
        self._push = np.zeros(2)
        self._side = 0.0
        self._e_vis_prev: np.ndarray | None = None
        self.history: list[np.ndarray] = []

    # ------------------------------------------------------------------------------- estimates
    def _tilt(self, ocelli: np.ndarray) -> tuple[float, float, np.ndarray]:
        a, b = self._ocelli_ab
        z = self._ocelli_inv @ ((ocelli - a) / b)
        z /= max(np.linalg.norm(z), 1e-9)
        roll = math.atan2(z[1], z[2])
        pitch = math.atan2(-z[0], math.hypot(z[1], z[2]))
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
        return roll, pitch, Ry @ Rx

    def _centring(self, obs, v_forward: float, yaw_rate: float) -> float:
        """Lateral offset toward the roomier side (m, + left) from the side rays' optic flow."""
        if v_forward < 0.08 or "optic_flow" not in obs:
            return 0.0
        flow = np.asarray(obs["optic_flow"]) + yaw_rate
        left, right = [], []
        for a, f in zip(self._az, flow):
            s2 = math.sin(a) ** 2
            if s2 < 0.7:
                continue
            trans = f if a > 0 else -f
            if trans <= 1e-3:
                continue
            dist = v_forward * s2 / trans
            (left if a > 0 else right).append(min(dist, 1.0))
        if not left or not right:
            return 0.0
        return 0.5 * (float(np.mean(left)) - float(np.mean(right)))

    def _avoid(self, prox: np.ndarray, v_cmd: np.ndarray) -> np.ndarray:
        """Velocity correction (m/s, heading frame) away from near obstacles seen by the ray fan.

        Every ray closer than ``avoid_distance`` pushes straight back along itself; an obstacle in
        the swept path ahead (within ``avoid_corridor`` of the line of the commanded velocity) also
        steers the vehicle sideways, toward the side whose rays see less (smaller summed proximity).
        """
        g = self.gains
        push = np.zeros(2)
        heading = math.atan2(v_cmd[1], v_cmd[0]) if np.linalg.norm(v_cmd) > 1e-6 else 0.0
        front = 0.0
        left = right = 0.0
        for a, p in zip(self._az, prox):
            if p <= 0:
                continue
            over = g.avoid_distance * p - 1.0
            if over > 0:
                push -= g.avoid_gain * over * np.array([math.cos(a), math.sin(a)])
            rel = _wrap(a - heading)
            dist = 1.0 / p
            if abs(rel) < math.radians(60.0) and abs(dist * math.sin(rel)) < g.avoid_corridor:
                front = max(front, p)  # in the swept path ahead
            elif rel > 0:
                left += p
            else:
                right += p
        urgency = g.avoid_lookahead * g.avoid_distance * front - 1.0
        if urgency > 0:
            if self._side == 0.0:
                self._side = -1.0 if left > right else 1.0  # keep the chosen side until the way is clear
            push += g.max_speed * min(urgency, 1.0) * self._side * np.array([-math.sin(heading), math.cos(heading)])
        else:
            self._side = 0.0
        self._push = (1.0 - g.avoid_smoothing) * push + g.avoid_smoothing * self._push
        return self._push

    # ------------------------------------------------------------------------------- the law
    def __call__(self, timestep) -> np.ndarray:
        if timestep.first():
            self.reset()
        obs = timestep.observation
        g = self.gains
        T = self.period
        roll, pitch, Rh = self._tilt(np.asarray(obs["ocelli"]))
        omega_meas = np.asarray(obs["haltere"], dtype=float)
        omega = omega_meas.copy()
        if self._omega_prev is not None:
            omega += g.rate_lead * (omega_meas - self._omega_prev)
        self._omega_prev = omega_meas
        roll += g.attitude_lead * T * omega[0]
        pitch += g.attitude_lead * T * omega[1]
        air_b = np.asarray(obs["airspeed"])
        v_h = Rh @ air_b
        h = float(obs["altitude"][0]) * math.cos(roll) * math.cos(pitch)
        if self._h_prev is not None:
            self._vz = 0.5 * self._vz + 0.5 * (h - self._h_prev) / T
        self._h_prev = h
        # ground speed: airspeed plus a slowly estimated wind, the wind from the ventral optic flow
        # (ground speed / height, derotated with the halteres) minus the airspeed
        if g.wind_filter > 0 and "proximity" not in obs:  # indoors (walls in sight): no wind
            v_ground = None
            if "target_body" in obs:
                # a visual target: its drift in the heading frame over a wingbeat is the ground speed
                e_vis = Rh @ np.asarray(obs["target_body"])
                if self._e_vis_prev is not None:
                    v_ground = (self._e_vis_prev - e_vis) / T
                self._e_vis_prev = e_vis
                rate = g.wind_filter_visual
            elif "ventral_flow" in obs:
                D = float(obs["altitude"][0])
                fx, fy = (float(v) for v in obs["ventral_flow"])
                v_ground = Rh @ np.array([D * (omega[1] - fx), -D * (fy + omega[0]), air_b[2]])
                rate = g.wind_filter
            if v_ground is not None:
                self._wind += rate * (v_ground[:2] - v_h[:2] - self._wind)
            v_h = v_h.copy()
            v_h[:2] += self._wind
        lm = Rh @ np.asarray(obs["landmark_body"]) if "landmark_body" in obs else np.array([1.0, 0.0, 0.0])
        yaw_err = math.atan2(lm[1], lm[0])
        # velocity command (heading frame)
        v_cmd = np.zeros(3)
        e = None
        key = "target_body" if "target_body" in obs else ("waypoint_body" if "waypoint_body" in obs else None)
        kp_pos = g.position_omega / (2 * g.position_zeta)
        kp_alt = g.altitude_omega / (2 * g.altitude_zeta)
        if self._h0 is None:
            self._h0 = h
        if key is not None:
            e = Rh @ np.asarray(obs[key])
            if key == "waypoint_body":
                # far waypoints at the start height: hold that height with the rangefinder, since a
                # small attitude error would leak the waypoint's distance into its vertical component
                e[2] = self._h0 - h
            if self._e_prev is not None and np.linalg.norm(e[:2] - self._e_prev) > 0.1:
                self._int[:2] = 0.0  # the waypoint moved on: start its integral afresh
            self._e_prev = e[:2].copy()
            v_cmd[:2] = kp_pos * e[:2]
            v_cmd[2] = kp_alt * e[2]
            dist = float(np.linalg.norm(e[:2]))
            if key == "waypoint_body" and dist > 1e-6:
                # fly through intermediate waypoints at cruise speed; slow down only near the last
                v_cmd[:2] = e[:2] / dist * min(g.max_speed, max(kp_pos * dist, g.cruise_fraction * g.max_speed))
        command = np.asarray(obs.get("command", ()))
        task_name = type(self.task).__name__
        if task_name == "Climb":
            v_cmd[2] += command[0]
        elif task_name in ("ForwardFlight", "CorridorCentering"):
            v_star, h_star = float(command[0]), float(command[1])
            c, s = math.cos(yaw_err), math.sin(yaw_err)
            v_cmd[:2] = (c * v_star, -s * v_star)   # world +x expressed in the heading frame
            v_cmd[2] = kp_alt * (h_star - h)
            if task_name == "CorridorCentering":
                v_cmd[1] += g.centring_gain * self._centring(obs, float(air_b[0]), float(omega[2]))
        sp = float(np.linalg.norm(v_cmd[:2]))
        vmax = g.max_speed if task_name not in ("ForwardFlight", "CorridorCentering") else max(g.max_speed, 1.5 * sp)
        # the position loop is out of its linear range (speed-limited): no integration (anti-windup)
        saturated = sp > vmax or (e is not None and kp_pos * float(np.linalg.norm(e[:2])) > vmax)
        if saturated:
            v_cmd[:2] *= vmax / sp
        if "proximity" in obs and task_name == "RoomObstacles":
            v_cmd[:2] += self._avoid(np.asarray(obs["proximity"]), v_cmd[:2])
        v_cmd[2] = float(np.clip(v_cmd[2], -g.max_climb, g.max_climb))
        # velocity loops -> accelerations (heading frame)
        wp, zp = g.position_omega, g.position_zeta
        wz, zz = g.altitude_omega, g.altitude_zeta
        err_v = np.array([v_cmd[0] - v_h[0], v_cmd[1] - v_h[1], v_cmd[2] - self._vz])
        kv = np.array([2 * zp * wp, 2 * zp * wp, 2 * zz * wz])
        # integral action: on the position error where there is a target (so a biased airspeed, e.g.
        # in wind, leaves no offset), else on the speed error; rates in 1/s times omega^2
        if e is not None:
            # no horizontal integration while the speed command saturates (anti-windup)
            self._int += np.array([0.0 if saturated else e[0], 0.0 if saturated else e[1], e[2]]) * T
            ki = np.array([g.position_integral * wp * wp, g.position_integral * wp * wp,
                           g.altitude_integral * wz * wz])
        else:
            self._int += err_v * T
            ki = kv * np.array([g.position_integral, g.position_integral, g.altitude_integral])
        if task_name in ("ForwardFlight", "CorridorCentering"):
            # the height has a set point but no target point: integrate the height error
            self._int[2] += (float(command[1]) - h) * T - err_v[2] * T
            ki[2] = g.altitude_integral * wz * wz
        a_h = kv * err_v + ki * self._int
        # cancel the flapping counter-force of the airspeed (drag derivatives), so that the loops act
        # on the ground speed alone; in still air this is the vehicle's own damping
        air_h = Rh @ air_b
        a_h[:2] -= g.drag_feedforward * self._drag[:2] * (air_h[:2] - v_h[:2]) / self.mass
        pitch_d = float(np.clip(a_h[0] / self.g, -g.max_tilt, g.max_tilt))
        roll_d = float(np.clip(-a_h[1] / self.g, -g.max_tilt, g.max_tilt))
        thrust = self.mass * a_h[2] / self._diag[0]
        err_att = np.array([roll_d - roll, pitch_d - pitch, yaw_err])
        torque = self.kp_att * err_att - self.kd_att * omega - self._speed @ air_b
        channels = np.array([thrust, torque[0] / self._diag[1], torque[1] / self._diag[2], torque[2] / self._diag[3]])
        action = np.zeros(5)
        action[:4] = np.clip(channels / self.scales[:4], -1.0, 1.0)
        self.history.append(np.concatenate([[roll, pitch, yaw_err, h], v_h, v_cmd, channels]))
        return action


class RandomController:
    """Uniform random actions in the action spec's bounds, from its own seeded generator.

    Args:
        env: the environment (for its action spec).
        seed: seed of the generator.
    """

    def __init__(self, env, seed: int = 0) -> None:
        spec = env.action_spec()
        self._lo, self._hi = spec.minimum, spec.maximum
        self._rng = np.random.RandomState(seed)

    def __call__(self, timestep) -> np.ndarray:
        return self._rng.uniform(self._lo, self._hi)
