"""Hover trim with the body clamped: wingbeat-averaged wrench residual solved by least squares.

Trim conditions (body frame = world frame, the body held upright): the wingbeat-mean aerodynamic force
has vertical component equal to the vehicle's weight and no horizontal x component, and the mean
pitching moment about the vehicle's mean centre of mass vanishes. Wing inertial loads average to zero
over a periodic wingbeat, so only the aerodynamic loads enter. Lateral force, roll and yaw vanish by
the left/right symmetry of the wingbeat.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from ..kinematics import Harmonic
from ..sim import Simulator
from ..vehicles import VehicleSpec, load
from .wingbeat import CHANNELS, apply_channels

__all__ = ["TrimError", "TrimResult", "trim", "refine_trim", "measure_wrench", "control_derivatives",
           "TRIM_PARAMETERS"]

#: trim parameters (WingStroke fields, SI) and their default bounds
TRIM_PARAMETERS = {
    "stroke_amplitude": (math.radians(40.0), math.radians(180.0)),
    "stroke_offset": (math.radians(-40.0), math.radians(40.0)),
    "pitch_offset": (math.radians(-30.0), math.radians(30.0)),
    "pitch_amplitude": (math.radians(10.0), math.radians(80.0)),
}


class TrimError(ValueError):
    """No kinematic parameters within the bounds trim the vehicle."""


@dataclass
class TrimResult:
    """A hover trim.

    Attributes:
        kinematics: the trimmed :class:`Harmonic` wingbeat.
        parameters: trimmed values of the solved parameters (SI: rad).
        mean_force: (3,) wingbeat-mean aerodynamic force, N, body frame (= world, clamped upright).
        mean_moment: (3,) wingbeat-mean moment about the mean vehicle CoM, N m, body frame.
        weight: vehicle weight, N; wing_length: m.
        evaluations: wrench evaluations used.
        derivatives: (4, 4) d(Fz, Mx, My, Mz)/d(thrust, roll, pitch, yaw) at trim (N, N m per rad),
            filled by :func:`control_derivatives`.
        speed_derivatives: (3, 3) d(Mx, My, Mz)/d(u, v, w), N m per m/s of the body's velocity
            relative to the air (body frame), filled by :func:`control_derivatives`.
        rate_derivatives: (3, 3) d(Mx, My, Mz)/d(p, q, r), N m per rad/s of body rate (body
            frame; the diagonal is the flapping counter-torque damping), filled likewise.
    """

    kinematics: Harmonic
    parameters: dict
    mean_force: np.ndarray
    mean_moment: np.ndarray
    weight: float
    wing_length: float
    evaluations: int
    aero: str = "quasi_steady"
    structure: object = None
    derivatives: np.ndarray | None = field(default=None)
    speed_derivatives: np.ndarray | None = field(default=None)
    rate_derivatives: np.ndarray | None = field(default=None)

    @property
    def lift_to_weight(self) -> float:
        return float(self.mean_force[2] / self.weight)

    @property
    def pitch_moment_ratio(self) -> float:
        """|mean pitching moment| / (weight x wing length)."""
        return float(abs(self.mean_moment[1]) / (self.weight * self.wing_length))


def measure_wrench(sim: Simulator, wingbeats: int = 1, settle: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Wingbeat-mean aerodynamic force (N) and moment about the mean vehicle CoM (N m), world frame.

    Resets ``sim`` (normally clamped), runs ``settle`` wingbeats, then averages over ``wingbeats``.
    For a body at rest: the lever arms use the hinge positions at the start of the average. With a
    prescribed ``body_twist`` the force is right but the moment is not (at 0.5 m/s forward its pitch
    moment is off by the size of the moment itself); the stability derivatives take their moments
    about the moving CoM instead (:func:`control_derivatives`).
    """
    sim.reset()
    n = sim.steps_per_wingbeat
    sim.step(settle * n)
    total = wingbeats * n
    f_sum = np.zeros(3)
    m_sum = np.zeros(3)
    c_sum = np.zeros(3)
    origin = sim.data.xpos[sim.root_body_id].copy()
    wa = sim.loads.wing_array
    hinges = sim.data.xpos[sim.wing_body_ids]
    for _ in range(total):
        sim.step()
        f = wa[:, 0:3]
        f_sum += f.sum(axis=0)
        m_sum += wa[:, 3:6].sum(axis=0) + np.cross(hinges - origin, f).sum(axis=0)
        c_sum += sim.data.subtree_com[sim.root_body_id]
    f_mean = f_sum / total
    m_origin = m_sum / total
    com = c_sum / total
    return f_mean, m_origin - np.cross(com - origin, f_mean)


def _moment_body(sim: Simulator, settle: int = 1, wingbeats: int = 1) -> np.ndarray:
    """Mean aerodynamic moment about the moving vehicle CoM over ``wingbeats``, body frame (N m)."""
    sim.reset()
    n = sim.steps_per_wingbeat
    sim.step(settle * n)
    n *= wingbeats
    d = sim.data
    total = np.zeros(3)
    wa = sim.loads.wing_array
    for _ in range(n):
        sim.step()
        com = d.subtree_com[sim.root_body_id]
        hinges = d.xpos[sim.wing_body_ids]
        m_world = wa[:, 3:6].sum(axis=0) + np.cross(hinges - com, wa[:, 0:3]).sum(axis=0)
        total += d.xmat[sim.root_body_id].reshape(3, 3).T @ m_world
    return total / n


def trim(
    vehicle: VehicleSpec | str = "fmav",
    kinematics: Harmonic | None = None,
    parameters: tuple[str, ...] = ("stroke_amplitude", "stroke_offset", "pitch_offset"),
    bounds: dict | None = None,
    aero="quasi_steady",
    tolerance: float = 0.002,
    n_strips: int | None = None,
    progress=None,
    structure=None,
) -> TrimResult:
    """Solve for hover trim with the body clamped.

    Args:
        vehicle: a VehicleSpec or preset name.
        kinematics: the starting :class:`Harmonic` wingbeat (default: the vehicle's).
        parameters: which WingStroke fields to solve for (both wings alike), from TRIM_PARAMETERS;
            the residuals are (Fz - W)/W, My/(W R), Fx/W (least squares when fewer parameters).
        bounds: {name: (lo, hi)} in SI overriding TRIM_PARAMETERS.
        tolerance: acceptable residual norm; larger raises :class:`TrimError`.
        progress: optional callable(str) for progress messages.
        structure: None/"rigid" or "flexible" (see :class:`~fmav_mujoco.sim.Simulator`).
    """
    vehicle = vehicle if isinstance(vehicle, VehicleSpec) else load(vehicle)
    if not vehicle.free:
        raise TrimError(f"vehicle {vehicle.name!r} has no free body to trim")
    kin = kinematics or vehicle.default_kinematics
    if not isinstance(kin, Harmonic):
        raise TrimError("trim needs Harmonic kinematics (parameters to adjust)")
    unknown = [p for p in parameters if p not in TRIM_PARAMETERS]
    if unknown or not parameters:
        raise TrimError(f"unknown trim parameter(s) {unknown}; available: {sorted(TRIM_PARAMETERS)}")
    bnds = {k: TRIM_PARAMETERS[k] for k in parameters}
    bnds.update({k: v for k, v in (bounds or {}).items() if k in bnds})
    lo = np.array([bnds[k][0] for k in parameters])
    hi = np.array([bnds[k][1] for k in parameters])
    sim = Simulator(vehicle, aero=aero, kinematics=kin, clamp_body=True, n_strips=n_strips, structure=structure)
    weight = vehicle.weight
    R = vehicle.planform.length
    evals = 0

    def candidate(x):
        return kin.replace(**{k: float(v) for k, v in zip(parameters, x)})

    def residual(x):
        nonlocal evals
        evals += 1
        try:
            sim.set_kinematics(candidate(x))
        except ValueError:
            return np.full(3, 10.0)
        f, m = measure_wrench(sim)
        r = np.array([(f[2] - weight) / weight, m[1] / (weight * R), f[0] / weight])
        if progress:
            progress(f"  trim eval {evals:3d}: "
                     + ", ".join(f"{k}={math.degrees(v):7.2f} deg" for k, v in zip(parameters, x))
                     + f"  |res|={np.linalg.norm(r):.2e}")
        return r

    x0 = np.clip(np.array([getattr(kin.left, k) for k in parameters]), lo + 1e-6, hi - 1e-6)
    sol = least_squares(residual, x0, bounds=(lo, hi), diff_step=1e-3, xtol=1e-10, ftol=1e-10, max_nfev=60)
    best = candidate(sol.x)
    sim.set_kinematics(best)
    f, m = measure_wrench(sim)
    res = np.array([(f[2] - weight) / weight, m[1] / (weight * R), f[0] / weight])
    if np.linalg.norm(res) > tolerance:
        at_bound = [k for k, v, a, b in zip(parameters, sol.x, lo, hi) if min(v - a, b - v) < 1e-4 * (b - a)]
        raise TrimError(
            f"no hover trim for {vehicle.name!r} within the bounds: best residual "
            f"[(Fz-W)/W, My/(W R), Fx/W] = {np.round(res, 4).tolist()} (tolerance {tolerance}) at "
            + ", ".join(f"{k} = {math.degrees(v):.2f} deg" for k, v in zip(parameters, sol.x))
            + (f"; at a bound: {at_bound}" if at_bound else "")
            + "; bounds (deg): " + ", ".join(f"{k} [{math.degrees(a):.1f}, {math.degrees(b):.1f}]"
                                               for k, a, b in zip(parameters, lo, hi))
        )
    return TrimResult(kinematics=best, parameters=dict(zip(parameters, map(float, sol.x))), mean_force=f,
                      mean_moment=m, weight=weight, wing_length=R, evaluations=evals + 1,
                      aero=getattr(sim.aero, "name", str(aero)), structure=structure)


def refine_trim(start: TrimResult, vehicle: VehicleSpec | str = "fmav", aero="vortex", tolerance: float = 0.02,
                iterations: int = 8, settle: int = 2, wingbeats: int = 2, step: float = math.radians(1.0),
                n_strips: int | None = None, progress=None) -> TrimResult:
    """Re-trim for another (expensive, noisy) aero tier by Newton steps that borrow ``start``'s tier.

    The residual [(Fz-W)/W, My/(W R), Fx/W] is measured with ``aero`` after ``settle`` wingbeats over
    ``wingbeats`` wingbeats; its Jacobian comes from central differences of ``step`` (rad) with the
    start's tier (smooth and cheap: finite differences of a point-vortex tier at small steps are
    dominated by the wake's wingbeat-to-wingbeat scatter, about 1 % of the weight). Each step is
    x <- x - J^+ r, halved while the residual grows. The derivatives of ``start`` are carried over
    (the controller's gains). Raises :class:`TrimError` if the residual norm stays above ``tolerance``.
    """
    vehicle = vehicle if isinstance(vehicle, VehicleSpec) else load(vehicle)
    names = tuple(start.parameters)
    weight, R = vehicle.weight, vehicle.planform.length
    lo = np.array([TRIM_PARAMETERS[k][0] for k in names])
    hi = np.array([TRIM_PARAMETERS[k][1] for k in names])
    base = start.kinematics

    def candidate(x):
        return base.replace(**{k: float(v) for k, v in zip(names, x)})

    def wrench(sim, x, settle_, wingbeats_):
        sim.set_kinematics(candidate(x))
        f, m = measure_wrench(sim, wingbeats=wingbeats_, settle=settle_)
        return np.array([(f[2] - weight) / weight, m[1] / (weight * R), f[0] / weight]), f, m

    cheap = Simulator(vehicle, aero=start.aero, kinematics=base.replace(), clamp_body=True, n_strips=n_strips,
                      structure=start.structure)
    x = np.array([start.parameters[k] for k in names])
    J = np.zeros((3, x.size))
    for j in range(x.size):
        dx = np.zeros(x.size)
        dx[j] = step
        J[:, j] = (wrench(cheap, x + dx, 1, 1)[0] - wrench(cheap, x - dx, 1, 1)[0]) / (2 * step)
    J_pinv = np.linalg.pinv(J)
    sim = Simulator(vehicle, aero=aero, kinematics=base.replace(), clamp_body=True, n_strips=n_strips,
                    structure=start.structure)
    r, f, m = wrench(sim, x, settle, wingbeats)
    evals = 1
    say = progress or (lambda s_: None)
    for it in range(iterations):
        say(f"  refine trim ({getattr(sim.aero, 'name', aero)}) step {it}: |res| = {np.linalg.norm(r):.3e}  "
            + ", ".join(f"{k}={math.degrees(v):.2f} deg" for k, v in zip(names, x)))
        if np.linalg.norm(r) <= tolerance:
            break
        dxn = -J_pinv @ r
        for _ in range(4):
            x_new = np.clip(x + dxn, lo, hi)
            r_new, f_new, m_new = wrench(sim, x_new, settle, wingbeats)
            evals += 1
            if np.linalg.norm(r_new) < np.linalg.norm(r):
                break
            dxn *= 0.5
        x, r, f, m = x_new, r_new, f_new, m_new
    if np.linalg.norm(r) > tolerance:
        raise TrimError(f"refining the trim of {vehicle.name!r} for the {aero} tier left the residual "
                        f"[(Fz-W)/W, My/(W R), Fx/W] = {np.round(r, 4).tolist()} (tolerance {tolerance}) after "
                        f"{iterations} steps at "
                        + ", ".join(f"{k} = {math.degrees(v):.2f} deg" for k, v in zip(names, x)))
    out = TrimResult(kinematics=candidate(x), parameters=dict(zip(names, map(float, x))), mean_force=f, mean_moment=m,
                     weight=weight, wing_length=R, evaluations=evals, aero=getattr(sim.aero, "name", str(aero)),
                     structure=start.structure, derivatives=start.derivatives,
                     speed_derivatives=start.speed_derivatives, rate_derivatives=start.rate_derivatives)
    return out


#: central-difference options of :func:`control_derivatives` per aero tier. The vortex tier takes a
#: larger control step (4 deg), two wingbeats to settle and two to average, and body-motion steps of
#: 0.2 m/s and 2 rad/s, so the wake's ~1 % wingbeat-to-wingbeat scatter does not swamp the small speed
#: moments (with 0.05 m/s a lateral speed derivative came out several times too large and the
#: closed-loop roll oscillation grew)
DERIVATIVE_OPTIONS = {
    "quasi_steady": dict(step=math.radians(2.0), settle=1, wingbeats=1, speed_step=0.05, rate_step=0.5),
    "vortex": dict(step=math.radians(4.0), settle=2, wingbeats=2, speed_step=0.2, rate_step=2.0),
}


def trim_for_tier(vehicle: VehicleSpec | str = "fmav", aero: str = "quasi_steady", kinematics: Harmonic | None = None,
                  structure=None, progress=None) -> TrimResult:
    """Hover trim and control/stability derivatives with the body clamped, for either aero tier: the
    quasi-steady trim directly, the vortex tier by Newton steps from it (:func:`refine_trim`, whose
    steps ``progress`` reports)."""
    vehicle = vehicle if isinstance(vehicle, VehicleSpec) else load(vehicle)
    if aero == "vortex":
        start = trim(vehicle, kinematics=kinematics, aero="quasi_steady", structure=structure)
        result = refine_trim(start, vehicle, aero="vortex", progress=progress)
    else:
        result = trim(vehicle, kinematics=kinematics, aero=aero, structure=structure)
    control_derivatives(result, vehicle)
    return result


def control_derivatives(result: TrimResult, vehicle: VehicleSpec | str = "fmav", step: float | None = None,
                        aero=None, settle: int | None = None, wingbeats: int | None = None,
                        speed_step: float | None = None, rate_step: float | None = None) -> np.ndarray:
    """(4, 4) central-difference d(Fz, Mx, My, Mz)/d(thrust, roll, pitch, yaw) at the trim (clamped).

    Channel units are rad (the yaw channel is a downstroke-fraction difference, per unit); stored in
    ``result.derivatives`` and returned. Also fills ``result.speed_derivatives`` (moments per
    airspeed) and ``result.rate_derivatives`` (moments per body rate), both from a body moving at a
    prescribed constant velocity. settle: wingbeats run before each average over ``wingbeats``
    (more of both for the vortex tier, whose wake needs a wingbeat or two to become periodic and
    scatters by about 1 % from one wingbeat to the next). speed_step (m/s) and rate_step (rad/s):
    the prescribed body velocities of the central differences (larger for the vortex tier, whose
    wingbeat-to-wingbeat scatter otherwise swamps the small speed moments). Options left as None
    take the tier's values from :data:`DERIVATIVE_OPTIONS`.
    """
    tier = getattr(aero, "name", aero) or result.aero
    given = dict(step=step, settle=settle, wingbeats=wingbeats, speed_step=speed_step, rate_step=rate_step)
    opts = {k: (v if v is not None else DERIVATIVE_OPTIONS.get(tier, DERIVATIVE_OPTIONS["quasi_steady"])[k])
            for k, v in given.items()}
    step, settle, wingbeats, speed_step, rate_step = (opts[k] for k in given)
    if not (speed_step > 0 and rate_step > 0):
        raise ValueError(f"speed_step = {speed_step!r} m/s and rate_step = {rate_step!r} rad/s must be positive")
    vehicle = vehicle if isinstance(vehicle, VehicleSpec) else load(vehicle)
    base = result.kinematics
    sim = Simulator(vehicle, aero=aero or result.aero, kinematics=base.replace(), clamp_body=True,
                    structure=result.structure)
    steps = {"thrust": step, "roll": step, "pitch": step, "yaw": 0.02}
    out = np.zeros((4, 4))
    for j, ch in enumerate(CHANNELS):
        col = []
        for sgn in (1.0, -1.0):
            apply_channels(base.params, sim.kinematics.params, **{ch: sgn * steps[ch]})
            f, m = measure_wrench(sim, settle=settle, wingbeats=wingbeats)
            col.append(np.array([f[2], m[0], m[1], m[2]]))
        out[:, j] = (col[0] - col[1]) / (2 * steps[ch])
    result.derivatives = out
    # moment derivatives with respect to the body's airspeed and rates, from prescribed motion
    speed = np.zeros((3, 3))
    rates = np.zeros((3, 3))
    dv, dw = float(speed_step), float(rate_step)
    for j in range(6):
        cols = []
        for sgn in (1.0, -1.0):
            twist = np.zeros(6)
            twist[j] = sgn * (dv if j < 3 else dw)
            s2 = Simulator(vehicle, aero=aero or result.aero, kinematics=base.replace(), clamp_body=True,
                           body_twist=twist, structure=result.structure)
            cols.append(_moment_body(s2, settle=settle, wingbeats=wingbeats))
        col = (cols[0] - cols[1]) / (2 * (dv if j < 3 else dw))
        if j < 3:
            speed[:, j] = col
        else:
            rates[:, j - 3] = col
    result.rate_derivatives = rates
    result.speed_derivatives = speed
    return out
