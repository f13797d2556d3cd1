"""A first hover controller: independent per-axis loops on wingbeat-averaged body states.

Every half wingbeat the controller reads the body state averaged over the last whole wingbeat and sets
the four wingbeat channels (:mod:`.wingbeat`); each wing takes up a new amplitude or offset at its
next stroke reversal, and the split cycle (yaw) changes only at the start of a downstroke:

* altitude: a PI(D) loop on height -> vertical acceleration -> ``thrust`` (stroke amplitude);
* horizontal position: PI(D) loops on x and y (in the heading frame) -> desired pitch and roll tilts;
* attitude: PD loops on roll, pitch and yaw -> body torques -> ``roll`` (amplitude difference),
  ``pitch`` (mean stroke offset), ``yaw`` (split cycle);
* airspeed: the moments that the body's own airspeed makes (a hovering flapper rolls away from a
  sideslip and pitches away from a forward speed, fast enough to beat any attitude loop at a
  wingbeat-rate update) are cancelled with the trim's speed derivatives, fed by the velocity sensor.

Forces and torques become channel offsets through the trim's control derivatives, so the gains are
physical (natural frequencies in rad/s and damping ratios) and hold for any vehicle that trims.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..sim import Simulator, quat_to_euler, vehicle_inertia
from .trim import TrimResult
from .wingbeat import apply_channels

__all__ = ["HoverGains", "HoverController", "vehicle_inertia"]


@dataclass(frozen=True)
class HoverGains:
    """Loop natural frequencies (rad/s), damping ratios and integral rates (1/s), and tilt limit (rad)."""

    altitude_omega: float = 6.0
    altitude_zeta: float = 0.9
    altitude_integral: float = 1.0
    position_omega: float = 3.5
    position_zeta: float = 1.2
    position_integral: float = 0.2
    attitude_omega: float = 12.0
    yaw_omega: float = 4.0
    max_tilt: float = math.radians(20.0)


class HoverController:
    """Hold a position and heading with the wingbeat channels.

    Args:
        sim: a free-flying :class:`Simulator` whose kinematics are (a copy of) the trim's.
        trim: a :class:`TrimResult` with ``derivatives`` (see ``control_derivatives``).
        setpoint_world: (3,) position to hold, m; default: the position at attach time.
        yaw_setpoint: heading, rad; default: the heading at attach time.
        (``velocity_setpoint``, m/s world, may be set at any time: a moving set point's velocity.)
        gains: :class:`HoverGains`.

    The controller registers itself in ``sim.on_half_wingbeat``; ``history`` collects one row per
    update: time, mean position (3), mean euler (3), channels (4).
    """

    def __init__(self, sim: Simulator, trim: TrimResult, setpoint_world=None, yaw_setpoint: float | None = None,
                 gains: HoverGains | None = None) -> None:
        if trim.derivatives is None:
            raise ValueError("trim.derivatives is missing: run control_derivatives(trim) first")
        D = np.diag(trim.derivatives)
        if np.any(np.abs(D) < 1e-12):
            raise ValueError(f"a control channel has no authority at this trim: diagonal derivatives {D}")
        self.sim = sim
        self.trim = trim
        self.gains = gains or HoverGains()
        self._base = trim.kinematics.params.copy()
        self._diag = D
        self.mass = sim.vehicle.total_mass
        self.g = float(np.linalg.norm(sim.model.opt.gravity))
        self.inertia = np.diag(vehicle_inertia(sim)).copy()
        if trim.speed_derivatives is None or trim.rate_derivatives is None:
            raise ValueError("trim.speed_derivatives / rate_derivatives missing: run control_derivatives(trim) first")
        self._speed = trim.speed_derivatives.copy()
        # per-axis attitude gains placing the closed loop I s^2 + (c + Kd) s + Kp at (s + w)(s + p2),
        # with c = -dM/d(rate) >= 0 the flapping counter-torque damping and p2 = max(w, c / I)
        damping = np.maximum(-np.diag(trim.rate_derivatives), 0.0)
        omegas = np.array([self.gains.attitude_omega, self.gains.attitude_omega, self.gains.yaw_omega])
        p2 = np.maximum(omegas, damping / self.inertia)
        self.kp_att = self.inertia * omegas * p2
        self.kd_att = np.maximum(self.inertia * (omegas + p2) - damping, 0.0)
        body = sim.body
        self.setpoint = np.array(body.position_world if setpoint_world is None else setpoint_world, dtype=float)
        self.yaw_setpoint = float(quat_to_euler(body.quat_wxyz)[2] if yaw_setpoint is None else yaw_setpoint)
        #: velocity set point, m/s, world frame: fed forward in the position loops (the damping acts on
        #: the velocity error), for a moving set point; zero holds the point
        self.velocity_setpoint = np.zeros(3)
        self._int_pos = np.zeros(3)
        self.channels = np.zeros(4)
        self.history: list[np.ndarray] = []
        sim.on_half_wingbeat.append(self)

    def __call__(self, sim: Simulator) -> None:
        st = sim.wingbeat_mean
        if st is None:
            return
        g, gains = self.g, self.gains
        period = 0.5 / sim.kinematics.frequency
        whole = round(2.0 * sim.phase) % 2 == 0
        err = self.setpoint - st.position_world
        vel = st.velocity_world
        vel_err = vel - self.velocity_setpoint
        self._int_pos += err * period
        euler = quat_to_euler(st.quat_wxyz)
        yaw = euler[2]
        # vertical
        wz, zz = gains.altitude_omega, gains.altitude_zeta
        az = wz * wz * err[2] - 2 * zz * wz * vel_err[2] + gains.altitude_integral * wz * wz * self._int_pos[2]
        thrust = self.mass * az / self._diag[0]
        # horizontal, in the heading frame
        wp, zp = gains.position_omega, gains.position_zeta
        a_world = wp * wp * err[:2] - 2 * zp * wp * vel_err[:2] + gains.position_integral * wp * wp * self._int_pos[:2]
        c, s = math.cos(yaw), math.sin(yaw)
        ax_h = c * a_world[0] + s * a_world[1]
        ay_h = -s * a_world[0] + c * a_world[1]
        pitch_d = float(np.clip(ax_h / g, -gains.max_tilt, gains.max_tilt))   # about +y: nose down moves +x
        roll_d = float(np.clip(-ay_h / g, -gains.max_tilt, gains.max_tilt))   # about +x: right side down moves +y
        # attitude
        om = st.angular_velocity_body
        yaw_err = math.atan2(math.sin(self.yaw_setpoint - yaw), math.cos(self.yaw_setpoint - yaw))
        err_att = np.array([roll_d - euler[0], pitch_d - euler[1], yaw_err])
        tx, ty, tz = self.kp_att * err_att - self.kd_att * om
        # cancel the airspeed moments (airspeed in the body frame from the mean velocity and wind)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, st.quat_wxyz)
        air_body = R.reshape(3, 3).T @ (vel - sim.wind_world)
        comp = self._speed @ air_body
        tx, ty, tz = tx - comp[0], ty - comp[1], tz - comp[2]
        yaw_channel = tz / self._diag[3] if whole else self.channels[3]
        self.channels[:] = (thrust, tx / self._diag[1], ty / self._diag[2], yaw_channel)
        apply_channels(self._base, sim.kinematics.params, *self.channels)
        self.history.append(np.concatenate([[sim.time], st.position_world, euler, self.channels]))
