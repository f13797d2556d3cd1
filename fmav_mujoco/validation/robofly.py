"""Robofly validation of both aero tiers (Dickinson, Lehmann & Sane 1999; ``reference/insect_data.md`` 3).

The ``robofly`` model (one dynamically scaled Drosophila wing in mineral oil, fixed base) is flapped in
MuJoCo with the aero tier in the loop. Coefficients are per wing, referenced to ``1/2 rho S U^2`` with U
the speed at the second-moment radius ``R r2_hat`` (the convention of the Dickinson fits):

* **translation**: a wing starting from rest on a near-triangular stroke at a fixed 45 deg angle of
  attack (its flip finished before the start); C_L(t) against chords travelled at r2;
* **rotation timing** (Dickinson et al. 1999 Fig. 3, protocol R6: Phi = 160 deg, mid-stroke alpha =
  40 deg, flip advanced or delayed by 8 % of the cycle): lift and drag coefficient over the stroke
  cycle, referenced to the cycle's mean-square speed, and their means over whole cycles.

Lift is the world-vertical force; drag the horizontal force against the r2 point's velocity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import Harmonic
from ..sim import Simulator
from ..vehicles import VehicleSpec, load
from . import references as ref

__all__ = ["rotation_cases", "translating_kinematics", "RoboflyRun", "fly_robofly", "translating_lift",
           "rotation_timing_study"]


def rotation_cases(advance: float = ref.ROBOFLY_ROTATION_ADVANCE, alpha_mid_deg: float = ref.ROBOFLY_ALPHA_MID_DEG,
                   stroke_deg: float = ref.ROBOFLY_STROKE_DEG, vehicle: VehicleSpec | None = None
                   ) -> dict[str, Harmonic]:
    """Advanced, symmetric and delayed rotation (protocol R6) on the Robofly's own frequency and flip."""
    v = vehicle or load("robofly")
    base = v.default_kinematics.left
    out = {}
    for name, adv in (("advanced", advance), ("symmetric", 0.0), ("delayed", -advance)):
        out[name] = Harmonic(frequency=v.default_kinematics.frequency, stroke_amplitude_deg=stroke_deg,
                             pitch_amplitude_deg=90.0 - alpha_mid_deg, pitch_sharpness=base.pitch_sharpness,
                             pitch_advance=adv)
    return out


def translating_kinematics(alpha_deg: float = 45.0, vehicle: VehicleSpec | None = None) -> Harmonic:
    """A near-triangular stroke (Berman & Wang K = 0.9) at a fixed angle of attack whose flip (10 % of
    the cycle) ends just before phase 0, so the wing starts from rest at the stroke end already pitched."""
    v = vehicle or load("robofly")
    return Harmonic(frequency=v.default_kinematics.frequency, stroke_amplitude_deg=ref.ROBOFLY_STROKE_DEG,
                    stroke_shape=0.9, pitch_amplitude_deg=90.0 - alpha_deg, rotation_duration=0.1,
                    pitch_advance=0.06)


@dataclass
class RoboflyRun:
    """Time histories of one Robofly run (arrays per physics step).

    t: s; phase: wingbeat phase, cycles; lift, drag: N; speed_r2: speed of the r2 point, m/s;
    chords: distance travelled by the r2 point in mean chords; q_ref: 1/2 rho S <U^2> over whole
    cycles, N; cl, cd: lift and drag coefficients per q_ref; mean_cl, mean_cd: over whole cycles after
    the skipped ones.
    """

    t: np.ndarray
    phase: np.ndarray
    lift: np.ndarray
    drag: np.ndarray
    speed_r2: np.ndarray
    chords: np.ndarray
    q_ref: float
    cl: np.ndarray
    cd: np.ndarray
    mean_cl: float
    mean_cd: float
    steps_per_wingbeat: int


def fly_robofly(kinematics: Harmonic, aero="quasi_steady", n_wingbeats: float = 3.0, n_strips: int | None = None,
                vehicle: VehicleSpec | None = None, progress=None, skip_wingbeats: int = 1) -> RoboflyRun:
    """Flap the Robofly wing for n_wingbeats with the given tier (name or aero object); the means
    leave out the first ``skip_wingbeats`` (the start from rest)."""
    v = vehicle or load("robofly")
    sim = Simulator(v, aero=aero, kinematics=kinematics, n_strips=n_strips)
    spw = sim.steps_per_wingbeat
    n = int(round(n_wingbeats * spw))
    r2 = v.planform.r2_hat * v.planform.length
    area = v.planform.area
    rho = v.fluid_density
    stroke_dof = int(sim.wing_dof_ids[0, 0])
    t = np.zeros(n)
    lift = np.zeros(n)
    drag = np.zeros(n)
    speed = np.zeros(n)
    phase = np.zeros(n)
    wb = sim.wing_body_ids[0]
    for k in range(n):
        sim.step(1)
        f = sim.loads.wing_array[:, 0:3].sum(axis=0)
        # the r2 point's horizontal velocity direction: the stroke rate times the tangent of the arc
        R = sim.data.xmat[wb].reshape(3, 3)
        span = R[:, 0]
        axis = sim.data.xaxis[sim.wing_joint_ids[0, 0]]
        tangent = np.cross(axis, span) * sim.data.qvel[stroke_dof]
        tangent[2] = 0.0
        nt = np.linalg.norm(tangent)
        lift[k] = f[2]
        drag[k] = -f @ tangent / nt if nt > 0 else 0.0
        speed[k] = abs(sim.data.qvel[stroke_dof]) * r2
        t[k] = sim.time
        phase[k] = sim.phase
        if progress is not None and k % spw == 0:
            progress(k / n)
    dt = sim.dt
    chords = np.cumsum(speed) * dt / v.planform.mean_chord
    whole = int(n // spw) * spw
    q_ref = 0.5 * rho * area * float(np.mean((speed[:whole] if whole else speed) ** 2))
    cl = lift / q_ref
    cd = drag / q_ref
    sel = slice(skip_wingbeats * spw, whole) if whole > skip_wingbeats * spw else slice(0, n)
    return RoboflyRun(t, phase, lift, drag, speed, chords, q_ref, cl, cd, float(cl[sel].mean()), float(cd[sel].mean()),
                      spw)


def translating_lift(aero="vortex", alpha_deg: float = 45.0, window=ref.ROBOFLY_TRANSLATION_CHORDS,
                     n_strips: int | None = None) -> tuple[float, RoboflyRun]:
    """Mean instantaneous C_L (per 1/2 rho S U_r2^2 at each step) while the r2 point travels between
    ``window`` chords from rest, and the run."""
    v = load("robofly")
    run = fly_robofly(translating_kinematics(alpha_deg, v), aero=aero, n_wingbeats=0.5, n_strips=n_strips, vehicle=v)
    q = 0.5 * v.fluid_density * v.planform.area * run.speed_r2**2
    sel = (run.chords >= window[0]) & (run.chords <= window[1])
    if not np.any(sel):
        raise RuntimeError(f"the wing never travelled {window[0]}-{window[1]} chords in half a stroke")
    return float(np.mean(run.lift[sel] / q[sel])), run


def rotation_timing_study(advances, aero="quasi_steady", n_wingbeats: float = 3.0, n_strips: int | None = None
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Mean lift and drag coefficients for each rotation advance (fraction of the cycle)."""
    v = load("robofly")
    cl, cd = [], []
    base = rotation_cases(vehicle=v)["symmetric"]
    for adv in advances:
        kin = Harmonic(frequency=base.frequency, stroke_amplitude_deg=ref.ROBOFLY_STROKE_DEG,
                       pitch_amplitude_deg=90.0 - ref.ROBOFLY_ALPHA_MID_DEG, pitch_sharpness=base.left.pitch_sharpness,
                       pitch_advance=float(adv))
        run = fly_robofly(kin, aero=aero, n_wingbeats=n_wingbeats, n_strips=n_strips, vehicle=v)
        cl.append(run.mean_cl)
        cd.append(run.mean_cd)
    return np.array(cl), np.array(cd)
