"""The flexible wing in the flight loop: one lumped beam per wing, stepped with the physics step.

Each wing carries a :class:`~fmav_mujoco.structure.beam.LumpedBeam` along its span (wing frame x, the
elastic axis being the pitch axis y = 0), with bending w (along the wing-frame z) and twist (about x).
The deflection is measured *relative to the rigid MuJoCo wing* (a floating frame clamped at the
hinge): MuJoCo carries the rigid-body motion of the whole wing with its full mass and inertia, the beam
carries the elastic motion. Every physics step, after the aerodynamic tier:

1. loads on the lumps: the applied (rigid-body inertial) load F1 = -M a_rigid from the wing's angular
   velocity (MuJoCo's body velocity, not angle rates) and its angular and hinge accelerations built
   from the *prescribed* joint accelerations (the servo references) and the body's previous-step
   acceleration; the aerodynamic load A from the strips' wing-frame normal forces and moments about
   the elastic axis (tributary rule); the rotation's stiffness (centrifugal stiffening minus the
   softening m (p^2 + q^2)) as a load on the deflection at the start of the step; and the fluid's added
   mass on the elastic motion, -M_a a (below);
2. generalised-alpha advances M a + C v + K d = F (modal damping);
3. the strips' elastic twist, normal velocity and twist rate (interpolated from the lumps) go to the
   aerodynamic tier for the next step (staggered: they enter through velocities and incidence);
4. root shear and moment go back to MuJoCo: the hinge wrench handed to ``qfrc_applied``
   (:attr:`FlexibleWings.hinge_wrench`, world) is the aerodynamic resultant plus minus the change over
   the step of the elastic motion's momentum and angular momentum (world; per lump, wing frame,
   p_i = [q (M d)_w, -p (M d)_w, (M v)_w]: omega x (w z) + w' z of the lump's centre of mass, at
   (x_i, 0, 0), and the twist's (M v)_t about the span). With MuJoCo's rigid wing supplying the rigid
   part this is the full root shear and moment of the flexible wing; in continuous time it is the
   lumps' relative acceleration -m [(p s + q') w + 2 q w', (q s - p') w - 2 p w', w'' - (p^2 + q^2) w].
   Handing over momentum *differences* (the beam state at the end of the step in this step's frame) makes
   the sum telescope: MuJoCo's momentum plus the elastic momentum is conserved to MuJoCo's own step error
   (a test), with no bias from prescribed-versus-tracked accelerations in the rotating-frame terms
   (those, taken from the continuous formula with the prescribed p', q', drove the vehicle with a spurious
   mean force of a few per cent of its weight).

Why this is stable: the beam is driven by the prescribed rigid motion, so its elastic acceleration does
not depend on the MuJoCo wing's acceleration of the same step, and feeding its reaction back adds no
algebraic loop. Driving the beam with MuJoCo's own (previous-step) acceleration instead closes the
loop with a mass ratio near one -- above the first wing mode, and within one step for any mode with
omega h < 1, the lumps decouple from the root, so the rigid wing's apparent inertia tends to its root
share -- and the explicit exchange diverges within tens of steps (measured: 44 steps for the default
FMAV, aero off). The price is that the beam sees the commanded rigid motion, not the tracked one (the
servo tracking error, about a degree, is the difference), as the quasi-steady tier's added mass does
(DESIGN 5); a torque-limited or soft servo that departs far from its reference is outside this scheme.
Measured: with the aerodynamics off the reaction stays bounded at 1/3, 1/2 and 3/4 of the default
stiffness; with the quasi-steady tier the aeroelastic oscillation of soft wings (models/fmav.xml) starts
at 1/2 of it with the reaction and at 1/3 without (the aerodynamics see the tracked wing, the beam the
commanded one: whether the physical threshold is there is not established).

Added mass on the elastic motion (``added_mass=True``; off by default): the aero tiers compute the
fluid's added mass from the rigid wing's motion only (the elastic velocity enters them, its
acceleration does not); the elastic normal acceleration of each strip's mid-chord point,
w'' + y_mid twist'', adds -rho pi c^2/4 dr times it (the quasi-steady tier's 2-D plate term) along the
wing normal at the mid-chord, distributed to the lumps by the tributary rule (matrix M_a, symmetric,
:func:`elastic_added_mass`) and added to the aero tier's strip and wing arrays (so ``sim.loads`` holds
the whole fluid load). It works with ``aero="none"`` too (a quiescent fluid of the vehicle's density, the
vacuum-versus-fluid comparison). It is off by default because it is not complete: the convective part of
the same derivative, -twist' u_chord (the twist rate turning the normal into the chordwise flow), is
missing; added explicitly it made the twist of a dense-fluid case grow, and on the default FMAV the
acceleration term alone moves the wingbeat-mean vertical force by +3.9 % of the weight (lift 0.0452 N
against 0.0434 N without, measured before the quasi-steady added mass became normal-only), which nobody
has checked against an independent reference yet.
``coupling`` says how that load, the only one that depends on the elastic acceleration of the same
step, is exchanged:
* "implicit" (default): M_a moves to the left-hand side (generalised-alpha with M_a at the load's
  alpha point), the monolithic answer;
* "aitken": sub-iterations on the end-of-step acceleration within the physics step, with Aitken's
  dynamic relaxation (Kuettler & Wall 2008), to the monolithic answer within ``aitken_tol``;
* "staggered": the previous step's acceleration (one pass); unstable once the added mass exceeds the
  wing's in a mode (a dense fluid or a light wing), whatever the step (a test: five times air's density).

Aitken's factor is kept in [0.01, 1]: the iteration map -(1 - af) E M_a has a real, non-negative
spectrum, for which only positive factors contract, and the unbounded secant factor stalled near zero
on the lumped wing's spread spectrum (measured: no convergence in 1000 sub-iterations; bounded: 20-70).

The seed's force split (Eqn 3 with its double dots restored) is kept per step, summed over the lumps
of each wing (wing-frame z): F1 (applied), F2 = sum (M a)_w - (p^2 + q^2) (M d)_w (elastic response) and
A (aerodynamic: the strips' normal loads, including the elastic added mass), with their progressive RMS
F_rms(t) = sqrt((1/t) int |F|^2). Twist's applied load is S a_z - I_p (p' + q s) (the mass-axis
offset and the propeller moment of the section).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..aero.quasi_steady import (S_FORCE_WING, S_FORCE_WORLD, S_MOMENT_WORLD, W_FORCE_WING, W_FORCE_WORLD,
                                 W_MOMENT_WING, W_MOMENT_WORLD, wing_accelerations)
from .aeroelastic import CouplingError
from .beam import LumpedBeam
from .integrators import GeneralizedAlpha, modal_damping
from .. import _numba_cache
from ..aero import quasi_steady as _qs

_numba_cache.invalidate_stale_cache(__file__, (_qs.__file__,))

__all__ = ["WingStructure", "FlexibleWings", "PrescribedDeflection", "wing_beam", "structure_step", "COUPLING",
           "lump_table"]

#: coupling schemes of the elastic added mass (kernel mode codes); mode 3 is the prescribed deflection
COUPLING = {"staggered": 0, "implicit": 1, "aitken": 2}
MODE_PRESCRIBED = 3
# rows of the lump table handed to the kernel
L_MASS, L_X, L_S, L_J, L_KG = 0, 1, 2, 3, 4
LUMP_ROWS = 5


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

    def __post_init__(self) -> None:
        for name in ("ei_root", "gj_root"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r} must be positive (N m^2)")
        for name in ("ei_decay", "gj_decay"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} = {getattr(self, name)!r} must be finite")
        if int(self.lumps) != self.lumps or self.lumps < 1:
            raise ValueError(f"lumps = {self.lumps!r}: must be an integer >= 1")
        if not (math.isfinite(self.damping) and self.damping >= 0):
            raise ValueError(f"damping = {self.damping!r} must be a non-negative damping ratio")
        if not (0.0 <= self.rho_inf <= 1.0):
            raise ValueError(f"rho_inf = {self.rho_inf!r} must be in [0, 1]")

    def scaled(self, stiffness: float) -> "WingStructure":
        """The same wing with EI and GJ multiplied by ``stiffness``."""
        return WingStructure(self.ei_root * stiffness, self.gj_root * stiffness, self.ei_decay, self.gj_decay,
                             self.lumps, self.damping, self.rho_inf)


def wing_beam(planform, wing_mass: float, props: WingStructure) -> LumpedBeam:
    """The lumped beam of a uniform-density plate wing of this planform (elastic axis at y = 0)."""
    if not (math.isfinite(wing_mass) and wing_mass > 0):
        raise ValueError(f"wing_mass = {wing_mass!r} must be positive (kg)")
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


def lump_table(beam: LumpedBeam) -> np.ndarray:
    """(LUMP_ROWS, n) kernel table: lump masses (kg), span stations (m), static moments S (kg m, mass
    aft of the elastic axis), polar inertias (kg m^2), centrifugal string stiffness of element i per unit
    (q^2 + s^2) (N s^2 / m)."""
    t = np.zeros((LUMP_ROWS, beam.n))
    t[L_MASS] = beam.masses
    t[L_X] = beam.x
    t[L_S] = beam.static_moment
    t[L_J] = beam.polar
    t[L_KG] = beam.centrifugal_tension(1.0) / beam.element_lengths
    return np.ascontiguousarray(t)


@njit(cache=True, fastmath=False)
def structure_step(xpos, xmat, cvel, wing_body, acc, strip_out, wing_out, lump, strip_am, to_lumps, to_strips, M, C,
                   K, Ma, E, G, gen, mode, aitken, react, d, v, a, f_prev, mom_prev, flex, split, added, hinge, iters,
                   work):
    """One step of every wing's beam: loads, generalised-alpha, hand-over, root wrench (allocation-free).

    xpos, xmat, cvel: MuJoCo arrays; acc (n_wings, 6) wing angular / hinge accelerations (world);
    strip_out, wing_out: the aero tier's strip and wing arrays (the elastic added mass is added to them);
    lump (LUMP_ROWS, n): :func:`lump_table`; strip_am (n_strips, 3): each strip's mid-chord point x, y in
    the wing frame (m) and 2-D added mass rho pi c^2 / 4 dr (kg); to_lumps (n, n_strips) tributary
    weights; to_strips (n_strips, n) interpolation of lump values at the strips (zero at the root);
    M, C, K, Ma (2n, 2n) mass, damping, stiffness and elastic added mass; E the inverse of the
    generalised-alpha effective matrix (with (1 - af) Ma for mode 1), G = (1 - af) E Ma (modes 0, 2);
    gen = [h, beta, gamma, am, af]; mode: 0 staggered, 1 implicit, 2 Aitken, 3 prescribed (d, v, a
    given, not integrated); aitken = [tol, max_iter, omega0, omega_first_max, omega_min, omega_max];
    react: 1.0 hands the elastic root reaction to ``hinge``, 0.0 leaves it out; d, v, a, f_prev (n_wings, 2n)
    state (updated); mom_prev (n_wings, 6) the elastic momentum (N s) and
    angular momentum about the world origin (N m s) handed over at the previous step (updated);
    flex (n_wings, n_strips, 3), split (n_wings, 3), added (n_wings,) (the elastic added mass's normal
    load on the lumps, N, part of split's A), hinge (n_wings, 6) outputs (hinge: world force, N, and
    moment about the hinge, N m: aerodynamic plus elastic reaction); iters (n_wings,) sub-iterations
    used; work (8, max(2n, 3)) scratch.

    Returns 0 (ok), 1 (non-finite state) or 2 (sub-iterations did not converge).
    """
    n = lump.shape[1]
    nd = 2 * n
    ns = to_strips.shape[0]
    h, beta, gamma, am, af = gen[0], gen[1], gen[2], gen[3], gen[4]
    dp, vp, rhs, F, ak, r_old, ahat, fam = work[0], work[1], work[2], work[3], work[4], work[5], work[6], work[7]
    status = 0
    am_on = False
    for j in range(ns):
        if strip_am[j, 2] != 0.0:
            am_on = True
            break
    for w in range(wing_body.shape[0]):
        R = xmat[wing_body[w]]
        cw = cvel[wing_body[w]]
        # wing-frame angular velocity (p, q, s), angular acceleration, hinge acceleration along z
        p = R[0] * cw[0] + R[3] * cw[1] + R[6] * cw[2]
        q = R[1] * cw[0] + R[4] * cw[1] + R[7] * cw[2]
        sr = R[2] * cw[0] + R[5] * cw[1] + R[8] * cw[2]
        pdot = R[0] * acc[w, 0] + R[3] * acc[w, 1] + R[6] * acc[w, 2]
        qdot = R[1] * acc[w, 0] + R[4] * acc[w, 1] + R[7] * acc[w, 2]
        az = R[2] * acc[w, 3] + R[5] * acc[w, 4] + R[8] * acc[w, 5]
        f1_sum = 0.0
        a_sum = 0.0
        spin2 = q * q + sr * sr
        soft = p * p + q * q
        for i in range(n):
            m_i = lump[L_MASS, i]
            az_i = az + (p * sr - qdot) * lump[L_X, i]
            f1 = -m_i * az_i
            kg_in = spin2 * lump[L_KG, i]
            kg_out = spin2 * lump[L_KG, i + 1] if i + 1 < n else 0.0
            d_in = d[w, i - 1] if i > 0 else 0.0
            d_out = d[w, i + 1] if i + 1 < n else 0.0
            k_rot_d = (kg_in + kg_out) * d[w, i] - kg_in * d_in - kg_out * d_out - m_i * soft * d[w, i]
            ab = 0.0
            at = 0.0
            for j in range(ns):
                so = strip_out[w, j]
                # moment of the strip about the span axis: (R^T m_world)_x
                mx = R[0] * so[S_MOMENT_WORLD] + R[3] * so[S_MOMENT_WORLD + 1] + R[6] * so[S_MOMENT_WORLD + 2]
                ab += to_lumps[i, j] * so[S_FORCE_WING + 2]
                at += to_lumps[i, j] * mx
            F[i] = f1 + ab - k_rot_d
            F[n + i] = lump[L_S, i] * az_i - lump[L_J, i] * (pdot + q * sr) + at
            f1_sum += f1
            a_sum += ab
        iters[w] = 0
        if mode != MODE_PRESCRIBED:
            for k in range(nd):
                dp[k] = d[w, k] + h * v[w, k] + (0.5 - beta) * h * h * a[w, k]
                vp[k] = v[w, k] + (1.0 - gamma) * h * a[w, k]
            for r in range(nd):
                acc_r = (1.0 - af) * F[r] + af * f_prev[w, r]
                for k in range(nd):
                    acc_r -= am * M[r, k] * a[w, k] + C[r, k] * ((1.0 - af) * vp[k] + af * v[w, k]) \
                        + K[r, k] * ((1.0 - af) * dp[k] + af * d[w, k])
                rhs[r] = acc_r
            if mode == 1:  # implicit: E already holds (1 - af) Ma
                for r in range(nd):
                    an = 0.0
                    for k in range(nd):
                        an += E[r, k] * rhs[k]
                    ahat[r] = an
                for r in range(nd):
                    ak[r] = ahat[r]
            else:
                for k in range(nd):
                    ak[k] = a[w, k]  # staggered: last step's; Aitken: its first guess
                omega = min(aitken[2], aitken[3])
                max_iter = int(aitken[1]) if mode == 2 else 1
                converged = mode == 0
                # the step's response to an added-mass load -Ma ak is E rhs - G ak, G = (1 - af) E Ma
                for r in range(nd):
                    s_ = 0.0
                    for k in range(nd):
                        s_ += E[r, k] * rhs[k]
                    fam[r] = s_  # scratch: E rhs
                for it in range(max_iter):
                    rn = 0.0
                    an2 = 0.0
                    for r in range(nd):
                        an = fam[r]
                        for k in range(nd):
                            an -= G[r, k] * ak[k]
                        ahat[r] = an
                        an2 += an * an
                    if mode == 0:
                        break
                    iters[w] = it + 1
                    num = 0.0
                    den = 0.0
                    for r in range(nd):
                        res = ahat[r] - ak[r]
                        rn += res * res
                        if it > 0:
                            dr = res - r_old[r]
                            num += r_old[r] * dr
                            den += dr * dr
                    if rn <= aitken[0] * aitken[0] * an2 or rn == 0.0:
                        converged = True
                        break
                    if it > 0 and den > 0.0:
                        # Aitken's factor, kept in [omega_min, 1]: the added mass's iteration map has a
                        # real non-negative spectrum, for which only a positive factor contracts, and
                        # the plain secant factor stalls near zero on a spread spectrum (measured)
                        omega = min(max(-omega * num / den, aitken[4]), aitken[5])
                    for r in range(nd):
                        res = ahat[r] - ak[r]
                        ak[r] += omega * res
                        r_old[r] = res
                if not converged:
                    status = 2
            # the added-mass load of this step is -Ma ak (the acceleration the solve was loaded with)
            for r in range(nd):
                s_ = 0.0
                for k in range(nd):
                    s_ += Ma[r, k] * ak[k]
                fam[r] = -s_
            for k in range(nd):
                a[w, k] = ahat[k]
                d[w, k] = dp[k] + beta * h * h * ahat[k]
                v[w, k] = vp[k] + gamma * h * ahat[k]
                f_prev[w, k] = F[k] + fam[k]
        else:
            for r in range(nd):
                s_ = 0.0
                for k in range(nd):
                    s_ += Ma[r, k] * a[w, k]
                fam[r] = -s_
        # the elastic added mass per strip, -m_a (w'' + y_mid twist'') at its mid-chord along the wing
        # normal (ak: the acceleration the structure was loaded with), into the aero tier's strip and
        # wing arrays, so that they hold the whole aerodynamic load
        if am_on:  # (off: every strip's added mass is zero)
            if mode == MODE_PRESCRIBED:
                for k in range(nd):
                    ak[k] = a[w, k]
            wfz = 0.0
            wmx = 0.0
            wmy = 0.0
            for j in range(ns):
                xj, yj = strip_am[j, 0], strip_am[j, 1]
                an = 0.0
                for i in range(n):
                    an += to_strips[j, i] * (ak[i] + yj * ak[n + i])
                fj = -strip_am[j, 2] * an
                so = strip_out[w, j]
                so[S_FORCE_WING + 2] += fj
                for k in range(3):
                    so[S_FORCE_WORLD + k] += R[3 * k + 2] * fj
                    so[S_MOMENT_WORLD + k] += R[3 * k] * yj * fj - R[3 * k + 1] * xj * fj
                wfz += fj
                wmx += yj * fj
                wmy -= xj * fj
            wo = wing_out[w]
            wo[W_FORCE_WING + 2] += wfz
            wo[W_MOMENT_WING] += wmx
            wo[W_MOMENT_WING + 1] += wmy
            for k in range(3):
                wo[W_FORCE_WORLD + k] += R[3 * k + 2] * wfz
                wo[W_MOMENT_WORLD + k] += R[3 * k] * wmx + R[3 * k + 1] * wmy
        # root wrench: the aerodynamic one (with the elastic added mass, above) minus the change over the
        # step of the elastic motion's momentum and angular momentum (world; the beam state at the end of
        # the step in this step's frame, so that the sum telescopes); the split
        f2_sum = 0.0
        sgd = 0.0
        sgv = 0.0
        sgvt = 0.0
        sxgv = 0.0
        sxgd = 0.0
        fz_am = 0.0
        for i in range(n):
            x_i = lump[L_X, i]
            # (M a)_w, (M d)_w, (M v)_w: the normal acceleration, displacement and velocity of the lump's
            # centre of mass (bending plus the mass-axis offset times the twist) times its mass; (M v)_t:
            # the twist's angular momentum about the elastic axis
            # (M is [[diag m, -diag S], [-diag S, diag J]], beam.coupled_matrices)
            m_i, s_i = lump[L_MASS, i], lump[L_S, i]
            gw = m_i * a[w, i] - s_i * a[w, n + i]
            gd = m_i * d[w, i] - s_i * d[w, n + i]
            gv = m_i * v[w, i] - s_i * v[w, n + i]
            gvt = lump[L_J, i] * v[w, n + i] - s_i * v[w, i]
            f2_sum += gw - soft * gd
            a_sum += fam[i]
            sgd += gd
            sgv += gv
            sgvt += gvt
            sxgv += x_i * gv
            sxgd += x_i * gd
            fz_am += fam[i]
        # wing frame: momentum of the lumps' motion relative to the rigid wing, omega x (w z) + w' z, and
        # its angular momentum about the hinge, sum x_i e_x x p_i + twist
        o = xpos[wing_body[w]]
        pw0, pw1, pw2 = q * sgd, -p * sgd, sgv
        lw0, lw1, lw2 = sgvt, -sxgv, -p * sxgd
        Pn = dp  # scratch rows, free after the update
        Ln = vp
        for k in range(3):
            Pn[k] = R[3 * k] * pw0 + R[3 * k + 1] * pw1 + R[3 * k + 2] * pw2
        for k in range(3):
            k1 = (k + 1) % 3
            k2 = (k + 2) % 3
            Ln[k] = o[k1] * Pn[k2] - o[k2] * Pn[k1] + R[3 * k] * lw0 + R[3 * k + 1] * lw1 + R[3 * k + 2] * lw2
        Fr = rhs
        for k in range(3):
            Fr[k] = -(Pn[k] - mom_prev[w, k]) / h
        for k in range(3):
            k1 = (k + 1) % 3
            k2 = (k + 2) % 3
            m0 = -(Ln[k] - mom_prev[w, 3 + k]) / h
            # about the hinge: M_o = M_0 - o x F
            hinge[w, 3 + k] = wing_out[w, 3 + k] + react * (m0 - (o[k1] * Fr[k2] - o[k2] * Fr[k1]))
            hinge[w, k] = wing_out[w, k] + react * Fr[k]
        for k in range(3):
            mom_prev[w, k] = Pn[k]
            mom_prev[w, 3 + k] = Ln[k]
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
        added[w] = fz_am
    for w in range(d.shape[0]):
        for k in range(nd):
            if not (d[w, k] == d[w, k] and a[w, k] == a[w, k]):
                return 1
        for k in range(6):
            if not (hinge[w, k] == hinge[w, k]):
                return 1
    return status


def elastic_added_mass(beam: LumpedBeam, strips, rho: float, to_lumps: np.ndarray, to_strips: np.ndarray) -> np.ndarray:
    """(2n, 2n) added mass of the fluid on the elastic DOFs, kg (bending) / kg m (coupling) / kg m^2 (twist).

    Strip j's mid-chord point (wing-frame y_j, negative aft of the elastic axis) accelerates normal to
    the wing at sum_i T_ji (w''_i + y_j twist''_i) (T = to_strips); the fluid pushes back with
    rho pi c_j^2 / 4 dr_j times that at the mid-chord, which the tributary weights L = to_lumps carry
    to the lumps' forces and (arm y_j) twist moments: M_a = sum_j m_aj [L_j; y_j L_j] [T_j, y_j T_j].
    """
    ma = rho * math.pi * 0.25 * strips.chord**2 * strips.width
    y = strips.mid_chord_point[:, 1]
    n = beam.n
    Ma = np.zeros((2 * n, 2 * n))
    for wgt, (ri, ci) in ((ma, (0, 0)), (ma * y, (0, n)), (ma * y, (n, 0)), (ma * y * y, (n, n))):
        Ma[ri:ri + n, ci:ci + n] = (to_lumps * wgt) @ to_strips
    return 0.5 * (Ma + Ma.T)


class FlexibleWings:
    """The structure tier behind the simulator's interface (``bind``, ``reset``, ``step``).

    Args:
        props: the wing structure.
        coupling: "implicit" (default), "aitken" or "staggered": how the fluid's added mass on the
            elastic motion is exchanged within a step (module docstring).
        added_mass: include that added mass (default off: module docstring).
        aitken_tol: relative tolerance of the Aitken sub-iterations (on the end-of-step acceleration);
            aitken_max_iter: their limit (more raises :class:`~fmav_mujoco.structure.aeroelastic.CouplingError`).
        root_reaction: hand the elastic motion's root reaction to MuJoCo (default); False gives MuJoCo the
            aerodynamic loads only (the wing's elastic inertia then never reaches the vehicle).

    Attributes:
        hinge_wrench: (n_wings, 6) the world force (N) and moment about the hinge (N m) handed to MuJoCo
            this step: the aerodynamic resultant plus the elastic motion's root reaction.
        iterations: (n_wings,) Aitken sub-iterations of the last step.
    """

    name = "flexible"

    def __init__(self, props: WingStructure, coupling: str = "implicit", added_mass: bool = False,
                 aitken_tol: float = 1e-10, aitken_max_iter: int = 100, root_reaction: bool = True) -> None:
        if coupling not in COUPLING:
            raise ValueError(f"coupling = {coupling!r}; available: {sorted(COUPLING)}")
        if not (math.isfinite(aitken_tol) and aitken_tol > 0) or int(aitken_max_iter) < 1:
            raise ValueError("aitken_tol must be positive and aitken_max_iter >= 1")
        self.props = props
        self.coupling = coupling
        self.added_mass = added_mass
        self.root_reaction = bool(root_reaction)
        self._react = 1.0 if root_reaction else 0.0
        self._aitken = np.array([aitken_tol, float(int(aitken_max_iter)), 0.1, 0.45, 0.01, 1.0])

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
        self.hinge_wrench = np.zeros((nw, 6))
        self._mom = np.zeros((nw, 6))
        self.added_mass_load = np.zeros(nw)  # the elastic added mass's normal load, N (in split's A)
        self.iterations = np.zeros(nw, dtype=np.int64)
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
        use_am = bool(self.added_mass)
        rho = float(sim.vehicle.fluid_density) if use_am else 0.0
        self._strip_am = np.ascontiguousarray(np.column_stack(
            [sim.strips.mid_chord_point[:, 0], sim.strips.mid_chord_point[:, 1],
             rho * math.pi * 0.25 * sim.strips.chord**2 * sim.strips.width]))
        self.Ma = (elastic_added_mass(b, sim.strips, float(sim.vehicle.fluid_density), self._to_lumps,
                                      self._to_strips) if use_am else np.zeros((2 * n, 2 * n)))
        g = self.integ
        eff = (1 - g.am) * self.M + (1 - g.af) * g.gamma * g.h * self.C + (1 - g.af) * g.beta * g.h**2 * self.K
        if self.coupling == "implicit":
            eff = eff + (1 - g.af) * self.Ma
        self._mode = COUPLING[self.coupling]
        self._E = np.ascontiguousarray(np.linalg.inv(eff))
        self._G = np.ascontiguousarray((1 - g.af) * self._E @ self.Ma)
        self._gen = np.array([g.h, g.beta, g.gamma, g.am, g.af])
        self._work = np.zeros((8, max(2 * n, 3)))
        self._lump = lump_table(b)
        self._M, self._C, self._K, self._Ma = (np.ascontiguousarray(x) for x in (self.M, self.C, self.K, self.Ma))

    def reset(self) -> None:
        for arr in (self.d, self.v, self.a, self.F_prev, self.split, self._sq, self.hinge_wrench, self._mom):
            arr[:] = 0.0
        self.time = 0.0

    @property
    def rms(self) -> np.ndarray:
        """(n_wings, 3) progressive RMS of F1, F2, A since the reset, N."""
        return np.sqrt(self._sq / max(self.time, 1e-300))

    def tip_deflection(self) -> np.ndarray:
        """(n_wings,) bending deflection at the tip, m (wing-frame z)."""
        return self.d[:, self.beam.n - 1].copy()

    def _accelerations(self, sim) -> None:
        v = sim.views
        wing_accelerations(v.xpos, v.xmat, v.cvel, v.xaxis, v.qvel, sim.wing_joint_ids, sim.wing_dof_ids,
                           sim.reference_qdd, sim.wing_body_ids, sim.base_body_id, sim.base_dof, v.qacc, self._acc)

    def _kernel(self, sim, mode: int, react: float | None = None) -> bool:
        """One structure step; react overrides the root-reaction factor for this step."""
        v = sim.views
        status = structure_step(v.xpos, v.xmat, v.cvel, sim.wing_body_ids, self._acc,
                                sim.loads.strip_array, sim.loads.wing_array, self._lump, self._strip_am, self._to_lumps,
                                self._to_strips, self._M, self._C, self._K, self._Ma, self._E, self._G, self._gen, mode,
                                self._aitken, self._react if react is None else react, self.d, self.v, self.a,
                                self.F_prev, self._mom, sim.strip_flex,
                                self.split, self.added_mass_load, self.hinge_wrench, self.iterations, self._work)
        if status == 2:
            raise CouplingError(f"aeroelastic sub-iterations did not converge in {int(self._aitken[1])} iterations "
                                f"at step time {sim.time:.6f} s")
        self._sq += self.split**2 * sim.dt
        self.time += sim.dt
        return status == 0

    def step(self, sim) -> bool:
        self._accelerations(sim)
        return self._kernel(sim, self._mode)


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
        added_mass: as for :class:`FlexibleWings` (the added-mass load of the prescribed acceleration).

    F1 follows from the (measured) kinematics through MuJoCo's wing motion, F2 = (M a)_w - (p^2 + q^2) (M d)_w
    from the fitted deflections, A from the aerodynamic tier for the deflected shape; the same numba
    kernel as the predictive mode with the deflection, its rate and acceleration given instead of
    integrated, so the root wrench goes back to MuJoCo the same way.
    """

    name = "prescribed"

    def __init__(self, props: WingStructure, t, bending, twist=None, n_harmonics: int = 10,
                 period: float | None = None, added_mass: bool = False) -> None:
        super().__init__(props, added_mass=added_mass)
        from ..kinematics import fourier_fit

        t = np.asarray(t, dtype=float)
        bending = np.asarray(bending, dtype=float)
        if t.ndim != 1 or t.size < 2 * n_harmonics + 1:
            raise ValueError(f"t must be 1-D with at least {2 * n_harmonics + 1} samples for {n_harmonics} harmonics")
        if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
            raise ValueError("time column must be finite and strictly increasing")
        if bending.shape != (t.size, props.lumps):
            raise ValueError(f"bending must have shape ({t.size}, {props.lumps}) (samples x lumps), "
                             f"got {bending.shape}")
        twist = np.zeros_like(bending) if twist is None else np.asarray(twist, dtype=float)
        if twist.shape != bending.shape:
            raise ValueError(f"twist must have the shape of bending {bending.shape}, got {twist.shape}")
        if not (np.all(np.isfinite(bending)) and np.all(np.isfinite(twist))):
            raise ValueError("deflection tables contain NaN or infinite values")
        self.period = float(period) if period is not None else float(t[-1] - t[0] + np.mean(np.diff(t)))
        self.t0 = float(t[0])
        self.coef, self.fit_rms = fourier_fit((t - self.t0) / self.period, np.hstack([bending, twist]), n_harmonics)
        self._signs = None

    def step(self, sim) -> bool:
        from ..kinematics import fourier_series

        self._accelerations(sim)
        # like the beam integrator, produce the state at the end of this step (the aerodynamics of the
        # next step see it)
        t_end = sim.time + sim.dt
        val, d1, d2 = fourier_series(self.coef, (t_end - self.t0) / self.period, 1.0 / self.period)
        if self._signs is None:
            self._signs = np.array([1.0 if side == "left" else -1.0 for side in sim.sides])[:, None]
        np.multiply(self._signs, val, out=self.d)
        np.multiply(self._signs, d1, out=self.v)
        np.multiply(self._signs, d2, out=self.a)
        # the fitted motion starts with elastic momentum of its own, which reset() does not know: the
        # first step only records it (handing over P - 0 would kick the body), later steps hand over
        # its change
        return self._kernel(sim, MODE_PRESCRIBED, react=0.0 if self.time == 0.0 else None)
