"""The flexible wing in the flight loop: one lumped beam per wing, stepped with the physics step.

Each wing carries a :class:`~fmav_mujoco.structure.beam.LumpedBeam` along its span (wing frame x, the
elastic axis being the pitch axis y = 0), with bending w (along the wing-frame z) and twist (about x).
Every physics step, after the aerodynamic tier:

1. the applied (rigid-body inertial) load F1 comes from the wing's angular velocity and acceleration and
   its hinge acceleration (MuJoCo's body velocities, not angle rates), the aerodynamic load A from the
   strips' wing-frame normal forces and moments about the elastic axis, distributed to the lumps by
   the tributary rule;
2. generalised-alpha advances M a + C v + K d = F1 + A (modal damping);
3. the strips' elastic twist, normal velocity and twist rate (interpolated from the lumps) go to the
   aerodynamic tier for the next step (a staggered hand-off: the elastic motion enters the
   aerodynamics through velocities and incidence only, not through an added-mass term, so it is stable);
4. the aerodynamic loads of the deflected wing go to MuJoCo as for a rigid wing (the rigid-body part of
   the wing's inertia is MuJoCo's own). The elastic motion's own inertial reaction -M a is **not** fed
   back: handed over explicitly it couples two equal masses (the MuJoCo wing and its lumps) and diverged
   within a wingbeat in every test; it averages out over a periodic wingbeat, and feeding it back needs
   a strongly coupled step (:class:`~fmav_mujoco.structure.aeroelastic.AitkenCoupler` with MuJoCo state
   restore), which is future work.

The seed's force split (Eqn 3 with its double dots restored) is kept per step: F1 (applied), F2 =
m (w'' - (p^2 + q^2) w) (elastic response) and A (aerodynamic), summed over the lumps of each wing, with
their progressive RMS F_rms(t) = sqrt((1/t) int |F|^2). The rotation's stiffness (centrifugal
stiffening and softening) is included, as a load on the deflection at the start of each step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..aero.quasi_steady import S_FORCE_WING, S_MOMENT_WORLD, wing_accelerations
from .beam import LumpedBeam
from .inertial import applied_inertial_load
from .integrators import GeneralizedAlpha, modal_damping
from .. import _numba_cache
from ..aero import quasi_steady as _qs
from . import inertial as _inertial

_numba_cache.invalidate_stale_cache(__file__, (_qs.__file__, _inertial.__file__))

__all__ = ["WingStructure", "FlexibleWings", "PrescribedDeflection", "wing_beam"]


@dataclass(frozen=True)
class WingStructure:
    """Structural properties of a wing (SI).

    ei_root: flexural rigidity at the root, N m^2; ei_decay: EI(x) = ei_root exp(-ei_decay x / R);
    gj_root, gj_decay: the same for the torsional rigidity; lumps: n; damping: modal damping ratio;
    rho_inf: generalised-alpha spectral radius.
    """

    ei_root: float
    gj_root: float
    ei_decay: float = 0.0
    gj_decay: float = 0.0
    lumps: int = 20
    damping: float = 0.03
    rho_inf: float = 0.9

    def scaled(self, stiffness: float) -> "WingStructure":
        """The same wing with EI and GJ multiplied by ``stiffness``."""
        return WingStructure(self.ei_root * stiffness, self.gj_root * stiffness, self.ei_decay, self.gj_decay,
                             self.lumps, self.damping, self.rho_inf)


def wing_beam(planform, wing_mass: float, props: WingStructure) -> LumpedBeam:
    """The lumped beam of a uniform-density plate wing of this planform (elastic axis at y = 0)."""
    R = planform.length
    rho_a = wing_mass / planform.area

    def chord_bounds(x):
        lo, hi = planform._span_interval(np.atleast_1d(x))
        return lo[0], hi[0]

    def mu(x):
        lo, hi = chord_bounds(x)
        return max(rho_a * (hi - lo), 1e-12 * wing_mass / R)

    def ip(x):
        lo, hi = chord_bounds(x)
        return max(rho_a * (hi**3 - lo**3) / 3.0, 1e-12 * wing_mass * R)

    def e(x):
        lo, hi = chord_bounds(x)
        return -0.5 * (hi + lo)  # centroid aft of the elastic axis (y toward the leading edge)

    return LumpedBeam(R, props.lumps, lambda x: props.ei_root * math.exp(-props.ei_decay * x / R), mu,
                      gj=lambda x: props.gj_root * math.exp(-props.gj_decay * x / R), ip=ip, e=e)


@njit(cache=True, fastmath=False)
def structure_step(xmat, cvel, wing_body, acc, strip_out, masses, x, e, to_lumps, to_strips, M, C, K, E, gen,
                   tension_unit, elem_len, d, v, a, f_prev, flex, split, work):
    """One generalised-alpha step of every wing's beam, with its loads and hand-over (allocation-free).

    xmat, cvel: MuJoCo arrays; acc (n_wings, 6) wing angular / hinge accelerations (world);
    strip_out: the aero tier's strip array; masses, x, e (n,) lump masses (kg), span stations (m),
    mass offsets (m); to_lumps (n, n_strips) tributary weights; to_strips (n_strips, n) interpolation
    of lump values at the strips (zero at the root); M, C, K (2n, 2n); E the inverse of the
    generalised-alpha effective matrix; gen = [h, beta, gamma, am, af]; tension_unit (n,) element
    tension per unit (q^2 + s^2), N s^2; elem_len (n,) m; d, v, a, f_prev (n_wings, 2n) state
    (updated); flex (n_wings, n_strips, 3) and split (n_wings, 3) outputs; work (4, 2n) scratch.

    The rotation's stiffness (centrifugal stiffening K_G minus the softening m (p^2 + q^2)) enters as a
    load on the deflection at the start of the step: it is a few per cent of the elastic stiffness at
    flapping rates, so the explicit treatment costs nothing in stability and keeps E constant.
    """
    n = masses.shape[0]
    ns = to_strips.shape[0]
    h, beta, gamma, am, af = gen[0], gen[1], gen[2], gen[3], gen[4]
    dp, vp, rhs, F = work[0], work[1], work[2], work[3]
    for w in range(wing_body.shape[0]):
        R = xmat[wing_body[w]]
        cw = cvel[wing_body[w]]
        # wing-frame angular velocity (p, q, s), angular acceleration about y, hinge acceleration along z
        p = R[0] * cw[0] + R[3] * cw[1] + R[6] * cw[2]
        q = R[1] * cw[0] + R[4] * cw[1] + R[7] * cw[2]
        sr = R[2] * cw[0] + R[5] * cw[1] + R[8] * cw[2]
        qdot = R[1] * acc[w, 0] + R[4] * acc[w, 1] + R[7] * acc[w, 2]
        az = R[2] * acc[w, 3] + R[5] * acc[w, 4] + R[8] * acc[w, 5]
        f1_sum = 0.0
        a_sum = 0.0
        spin2 = q * q + sr * sr
        for i in range(n):
            f1 = -masses[i] * (az + (p * sr - qdot) * x[i])
            kg_in = spin2 * tension_unit[i] / elem_len[i]
            kg_out = spin2 * tension_unit[i + 1] / elem_len[i + 1] if i + 1 < n else 0.0
            d_in = d[w, i - 1] if i > 0 else 0.0
            d_out = d[w, i + 1] if i + 1 < n else 0.0
            k_rot_d = (kg_in + kg_out) * d[w, i] - kg_in * d_in - kg_out * d_out \
                - masses[i] * (p * p + q * q) * d[w, i]
            ab = 0.0
            at = 0.0
            for j in range(ns):
                so = strip_out[w, j]
                # moment of the strip about the span axis: (R^T m_world)_x
                mx = R[0] * so[S_MOMENT_WORLD] + R[3] * so[S_MOMENT_WORLD + 1] + R[6] * so[S_MOMENT_WORLD + 2]
                ab += to_lumps[i, j] * so[S_FORCE_WING + 2]
                at += to_lumps[i, j] * mx
            F[i] = f1 + ab - k_rot_d
            F[n + i] = -e[i] * f1 + at
            f1_sum += f1
            a_sum += ab
        for k in range(2 * n):
            dp[k] = d[w, k] + h * v[w, k] + (0.5 - beta) * h * h * a[w, k]
            vp[k] = v[w, k] + (1.0 - gamma) * h * a[w, k]
        for r in range(2 * n):
            acc_r = (1.0 - af) * F[r] + af * f_prev[w, r]
            for k in range(2 * n):
                acc_r -= am * M[r, k] * a[w, k] + C[r, k] * ((1.0 - af) * vp[k] + af * v[w, k]) \
                    + K[r, k] * ((1.0 - af) * dp[k] + af * d[w, k])
            rhs[r] = acc_r
        for r in range(2 * n):
            an = 0.0
            for k in range(2 * n):
                an += E[r, k] * rhs[k]
            a[w, r] = an
        for k in range(2 * n):
            d[w, k] = dp[k] + beta * h * h * a[w, k]
            v[w, k] = vp[k] + gamma * h * a[w, k]
            f_prev[w, k] = F[k]
        f2_sum = 0.0
        for i in range(n):
            f2_sum += masses[i] * (a[w, i] - (p * p + q * q) * d[w, i])
        for j in range(ns):
            tw = 0.0
            wd = 0.0
            twd = 0.0
            for i in range(n):
                tw += to_strips[j, i] * d[w, n + i]
                wd += to_strips[j, i] * v[w, i]
                twd += to_strips[j, i] * v[w, n + i]
            flex[w, j, 0] = tw
            flex[w, j, 1] = wd
            flex[w, j, 2] = twd
        split[w, 0] = f1_sum
        split[w, 1] = f2_sum
        split[w, 2] = a_sum
    for w in range(d.shape[0]):
        for k in range(2 * n):
            if not (d[w, k] == d[w, k]):
                return False
    return True


class FlexibleWings:
    """The structure tier behind the simulator's interface (``bind``, ``reset``, ``step``)."""

    name = "flexible"

    def __init__(self, props: WingStructure) -> None:
        self.props = props

    def bind(self, sim) -> None:
        self.beam = wing_beam(sim.vehicle.planform, sim.vehicle.wing_mass, self.props)
        b = self.beam
        n = b.n
        self.M, self.K = b.coupled_matrices()
        self.C = modal_damping(self.M, self.K, self.props.damping)
        self.integ = GeneralizedAlpha(self.M, self.K, self.C, h=sim.dt, rho_inf=self.props.rho_inf)
        nw = len(sim.sides)
        self.d = np.zeros((nw, 2 * n))
        self.v = np.zeros((nw, 2 * n))
        self.a = np.zeros((nw, 2 * n))
        self.F_prev = np.zeros((nw, 2 * n))
        self._acc = np.zeros((nw, 6))
        self._strip_r = sim.strips.radius
        self._nodes = np.concatenate([[0.0], b.x])
        self.split = np.zeros((nw, 3))  # F1, F2, A summed over the lumps (N, wing-frame z), this step
        self._sq = np.zeros((nw, 3))
        self.time = 0.0
        self.modes_hz = b.bending_modes().hz[:3], b.torsion_modes().hz[:3]
        # flat arrays for the numba step: tributary weights (strips -> lumps), interpolation (lumps ->
        # strips), the inverse generalised-alpha matrix
        ns = sim.strips.n
        self._to_lumps = np.ascontiguousarray(np.column_stack([b.tributary_loads(self._strip_r, np.eye(ns)[j])
                                                               for j in range(ns)]))
        nodes = self._nodes
        self._to_strips = np.ascontiguousarray(np.stack(
            [np.interp(self._strip_r, nodes, np.concatenate([[0.0], np.eye(n)[i]])) for i in range(n)], axis=1))
        g = self.integ
        eff = (1 - g.am) * self.M + (1 - g.af) * g.gamma * g.h * self.C + (1 - g.af) * g.beta * g.h**2 * self.K
        self._E = np.ascontiguousarray(np.linalg.inv(eff))
        self._gen = np.array([g.h, g.beta, g.gamma, g.am, g.af])
        self._work = np.zeros((4, 2 * n))
        self._arrays = tuple(np.ascontiguousarray(x) for x in (b.masses, b.x, b.e, self.M, self.C, self.K))
        self._tension_unit = np.ascontiguousarray(b.centrifugal_tension(1.0))
        self._elem_len = np.ascontiguousarray(b.element_lengths)

    def reset(self) -> None:
        for arr in (self.d, self.v, self.a, self.F_prev, self.split, self._sq):
            arr[:] = 0.0
        self.time = 0.0

    @property
    def rms(self) -> np.ndarray:
        """(n_wings, 3) progressive RMS of F1, F2, A since the reset, N."""
        return np.sqrt(self._sq / max(self.time, 1e-300))

    def tip_deflection(self) -> np.ndarray:
        """(n_wings,) bending deflection at the tip, m (wing-frame z)."""
        return self.d[:, self.beam.n - 1].copy()

    def _wing_state(self, sim, w: int):
        """(R, omega, f1, a_bend, a_tors) of wing w: frame, wing-frame angular velocity, applied and
        aerodynamic lump loads (N, N m)."""
        b = self.beam
        d_ = sim.data
        body = sim.wing_body_ids[w]
        R = d_.xmat[body].reshape(3, 3)
        omega = R.T @ d_.cvel[body, 0:3]
        alpha = R.T @ self._acc[w, 0:3]
        a_hinge = R.T @ self._acc[w, 3:6]
        f1 = applied_inertial_load(b, omega, alpha, a_hinge)
        strips = sim.loads.strip_array
        fz = strips[w, :, S_FORCE_WING + 2]
        m_axis = (strips[w, :, S_MOMENT_WORLD:S_MOMENT_WORLD + 3] @ R)[:, 0]  # about the span (elastic axis)
        return R, omega, f1, b.tributary_loads(self._strip_r, fz), b.tributary_loads(self._strip_r, m_axis)

    def _hand_over(self, sim, w: int, omega, f1, a_bend) -> None:
        """Strip twist, normal velocity and twist rate for the aerodynamics; the load split of this step."""
        n = self.beam.n
        zero = np.zeros(1)
        sim.strip_flex[w, :, 0] = np.interp(self._strip_r, self._nodes, np.concatenate([zero, self.d[w, n:]]))
        sim.strip_flex[w, :, 1] = np.interp(self._strip_r, self._nodes, np.concatenate([zero, self.v[w, :n]]))
        sim.strip_flex[w, :, 2] = np.interp(self._strip_r, self._nodes, np.concatenate([zero, self.v[w, n:]]))
        p, q, _ = omega
        f2 = self.beam.masses * (self.a[w, :n] - (p * p + q * q) * self.d[w, :n])
        self.split[w] = (f1.sum(), f2.sum(), a_bend.sum())

    def _accelerations(self, sim) -> None:
        v = sim.views
        wing_accelerations(v.xpos, v.xmat, v.cvel, v.xaxis, v.qvel, sim.wing_joint_ids, sim.wing_dof_ids,
                           sim.reference_qdd, sim.wing_body_ids, sim.base_body_id, sim.base_dof, v.qacc, self._acc)

    def step(self, sim) -> bool:
        self._accelerations(sim)
        v = sim.views
        masses, x, e, M, C, K = self._arrays
        ok = structure_step(v.xmat, v.cvel, sim.wing_body_ids, self._acc, sim.loads.strip_array, masses, x, e,
                            self._to_lumps, self._to_strips, M, C, K, self._E, self._gen, self._tension_unit,
                            self._elem_len, self.d, self.v, self.a, self.F_prev, sim.strip_flex, self.split,
                            self._work)
        self._sq += self.split**2 * sim.dt
        self.time += sim.dt
        return ok


class PrescribedDeflection(FlexibleWings):
    """The seed's analytic mode: measured lump deflections drive the wing shape instead of the beam model.

    Args:
        props: the wing structure (for the lump layout and masses; stiffness is not used).
        t: (N,) sample times of the table, s, strictly increasing (one period or whole periods).
        bending: (N, n) measured bending deflection of the left wing at the lumps, m (wing-frame z); the
            right wing gets the mirror image (its frame is mirrored, so the signs flip).
        twist: optional (N, n) measured twist at the lumps, rad (left wing; mirrored likewise).
        n_harmonics: Fourier harmonics of the periodic fit (rates and accelerations are analytic).
        period: s; default the table's span plus one sample interval.

    F1 follows from the (measured) kinematics through MuJoCo's wing motion, F2 = m (w'' - (p^2 + q^2) w)
    from the fitted deflections, A from the aerodynamic tier for the deflected shape.
    """

    name = "prescribed"

    def __init__(self, props: WingStructure, t, bending, twist=None, n_harmonics: int = 10,
                 period: float | None = None) -> None:
        super().__init__(props)
        from ..kinematics import fourier_fit

        t = np.asarray(t, dtype=float)
        bending = np.asarray(bending, dtype=float)
        if t.ndim != 1 or t.size < 2 * n_harmonics + 1:
            raise ValueError(f"t must be 1-D with at least {2 * n_harmonics + 1} samples for {n_harmonics} harmonics")
        if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
            raise ValueError("time column must be finite and strictly increasing")
        if bending.shape != (t.size, props.lumps):
            raise ValueError(f"bending must have shape ({t.size}, {props.lumps}) (samples x lumps), got {bending.shape}")
        twist = np.zeros_like(bending) if twist is None else np.asarray(twist, dtype=float)
        if twist.shape != bending.shape:
            raise ValueError(f"twist must have the shape of bending {bending.shape}, got {twist.shape}")
        if not (np.all(np.isfinite(bending)) and np.all(np.isfinite(twist))):
            raise ValueError("deflection tables contain NaN or infinite values")
        self.period = float(period) if period is not None else float(t[-1] - t[0] + np.mean(np.diff(t)))
        self.t0 = float(t[0])
        self.coef, self.fit_rms = fourier_fit((t - self.t0) / self.period, np.hstack([bending, twist]), n_harmonics)

    def step(self, sim) -> bool:
        from ..kinematics import fourier_series

        self._accelerations(sim)
        # like the beam integrator, produce the state at the end of this step (the aerodynamics of the
        # next step see it)
        t_end = sim.time + sim.dt
        val, d1, d2 = fourier_series(self.coef, (t_end - self.t0) / self.period, 1.0 / self.period)
        for w, side in enumerate(sim.sides):
            sign = 1.0 if side == "left" else -1.0
            self.d[w], self.v[w], self.a[w] = sign * val, sign * d1, sign * d2
            R, omega, f1, a_bend, a_tors = self._wing_state(sim, w)
            self._hand_over(sim, w, omega, f1, a_bend)
        self._sq += self.split**2 * sim.dt
        self.time += sim.dt
        return True
