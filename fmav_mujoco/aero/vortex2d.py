"""Ansari's 2-D unsteady point-vortex model of one flat-plate section (seed section 3, DESIGN 6.2).

A plate of chord c moves in its 2-D inertial plane (complex coordinate ``z = X + iY``, m) with any
prescribed motion. Every step one vortex leaves the trailing edge and, when the leading edge sheds,
one the leading edge, each placed a third of the way from its edge to the previous vortex of that edge
(the trace of the previous vortex). Their strengths come from the Kutta condition at both edges with
Kelvin's theorem (the circle-theorem images carry minus the free circulation, so the total is zero
identically); placement does not depend on the strengths, so the two conditions are a linear 2x2
system and are solved exactly (Newton is not needed). Free vortices move with the flow (forward
Euler as in the seed, or Heun's second-order scheme) with a desingularised core. Forces and the
pitching moment come from Kelvin's method of impulses, split into circulatory (vortex pairs) and
non-circulatory (added mass) parts.

Beyond the seed: leading-edge shedding gated by the leading-edge suction parameter (Ramesh et al.
2014); sub-steps when the edges move fast (stroke reversal); Spalart amalgamation of the old wake;
a near-edge and near-wall treatment (nascent vortices kept inside a cone about the edge normal,
cores that never overlap the plate, capture of wake vortices that reach an edge) that keeps the
wing-wake interaction of hovering free of force spikes.

LESP normalisation: ``LESP = -W'(-a) / (4 i U_ref)`` with a **constant** reference speed ``u_ref``
per section (the free-stream speed of a translating plate, or a section's peak speed in flapping): the
instantaneous section speed passes through zero at stroke reversal, where an instantaneous
normalisation would blow up. With ``lev="lesp"`` the leading edge sheds only while |LESP| exceeds
``lesp_crit``, and then just enough to hold it there; ``lesp_crit = 0`` is Ansari's always-shedding
model (``lev="kutta"``), and ``lev="none"`` never sheds at the leading edge (attached flow).

Conventions (``reference/aero.md`` 0): leading edge at body x = -c/2, trailing edge at +c/2, chord
angle ``theta`` of the body x axis (leading to trailing edge) from X, counter-clockwise positive;
forces are per unit span on the plate in the inertial plane (N/m), moments about mid-chord,
counter-clockwise positive (N m/m).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import vortex_kernels as vk

__all__ = ["PlateState", "Amalgamation", "VortexSection", "SectionHistory", "SimulationDiverged", "impulsive_start",
           "pivoting_motion", "hover_2d", "section_motion_from_kinematics"]

from ..sim import SimulationDiverged  # one exception type for the whole package


@dataclass(frozen=True)
class PlateState:
    """Plate state in the section's inertial plane: mid-chord position zc (complex, m), chord angle
    theta (rad), mid-chord velocity zc_dot (complex, m/s), pitch rate theta_dot (rad/s)."""

    zc: complex
    theta: float
    zc_dot: complex
    theta_dot: float

    def as_array(self) -> np.ndarray:
        return np.array([self.zc.real, self.zc.imag, self.theta, self.zc_dot.real, self.zc_dot.imag, self.theta_dot])


Motion = Callable[[float], PlateState]


@dataclass(frozen=True)
class Amalgamation:
    """Spalart (1988) merging of old wake vortices (aero.md 4).

    limit: merging starts above this many vortices; hard: above this count merging no longer waits
    for the criterion (bounds the count and the cost; which vortex merges: ``hard_rule``); v0:
    tolerance of the criterion (dimensionless: circulations in u_ref c, lengths in chords); d0:
    length offset, chords;
    window: how many of the next-oldest vortices are candidates; near: vortices closer than this
    to the plate (chords, from the plate's ends) are never merged.

    sweep: None, or the segment (x0, y0, x1, y1) in m, inertial plane, that the mid-chord sweeps
    (hover: the stroke, ``(-A0/2, 0, A0/2, 0)``): distances (for ``near`` and for the criterion) are
    then taken from the nearer of the plate and a band of half-width c/2 about this segment, so the
    old wake that the plate sweeps back through is kept as shed, no merged vortex is put inside that
    region, and an oldest vortex without a partner is passed over for the next one.
    gamma_max: strength cap, in u_ref c (> 0; inf: none): no merge makes a vortex stronger than this.
    A cap, like a swept segment, also keeps merged vortices out of the region within ``near`` and
    passes over an oldest vortex without a partner. Without a cap, amalgamating a hover wake for 20
    cycles concentrates it into a few vortices of 10-40 u_ref c (the strongest unmanaged one is ~0.4)
    whose self-induced speed carries them back into the plate: force spikes, a biased mean lift.

    hard_rule: what happens above the hard count. "oldest" (Spalart's order): the oldest vortex
    beyond ``near`` merges with its best same-sign partner among the next ``window`` whatever the
    criterion, or, if none is left under the cap, with the nearest one of either sign. "farthest":
    the criterion keeps deciding the merges of the oldest vortices, and the vortex farthest from the
    kept region (plate, and swept band if set) merges with the nearest vortex beyond ``near`` it may
    join: any of the opposite sign, one of the same sign only while the merged one stays within the
    cap. An opposite-sign merge conserves circulation but not the pair's impulse; done at the far end
    of the wake, where a vortex's influence on the plate is least, rather than on the oldest vortex
    wherever it is. A capped wake needs such merges to stay bounded: its sum |G| grows by what every
    stroke sheds. "same_sign": as "farthest", but of the vortices that still have a same-sign partner
    under the cap, the farthest merges with its nearest one at their circulation centroid, so every
    merge conserves the wake's linear impulse (sum G z); only when no same-sign merge is left (the
    wake saturated at the cap, sum |G| / gamma_max above the hard count) does a merge follow
    "farthest", counted in ``st[S_MERGE_FALLBACK]``.

    core_growth: a merged vortex takes as its own core radius the circulation-weighted spread (about
    the merged point) of the vortices it absorbed, their own cores included, instead of staying a
    point of the shed vortices' core (the ``core`` argument of ``VortexSection``). A pair's squared
    core is then the section's core squared plus both vortices' own (the own part symmetric, so two
    vortices far from the plate conserve their impulse), an image's own core is matched so that the
    plate stays a streamline, and a target's total core stays within ``wall_core``. Only convection
    sees the cores: the Kutta conditions and the impulse treat every vortex as a point. A merged
    vortex that an edge captures joins the nascent vortex, which has no own core. Off by default;
    with it off the runs are bit for bit those without it.
    """

    limit: int = 200
    hard: int = 400
    v0: float = 1e-3
    d0: float = 1.0
    window: int = 20
    near: float = 0.0
    sweep: tuple[float, float, float, float] | None = None
    gamma_max: float = math.inf
    hard_rule: str = "oldest"
    core_growth: bool = False


#: pair-sum precision -> dtype of the float scratch the sums run in (see ``VortexSection``)
PRECISIONS = {"double": np.float64, "single": np.float32}
_LEV = {"kutta": vk.LEV_ALWAYS, "lesp": vk.LEV_LESP, "none": vk.LEV_NEVER}
_SCHEMES = {"euler": vk.SCHEME_EULER, "rk2": vk.SCHEME_RK2}
#: Amalgamation.hard_rule -> kernel code: which vortex merges above the hard count
HARD_RULES = {"oldest": vk.HARD_OLDEST, "farthest": vk.HARD_FARTHEST, "same_sign": vk.HARD_SAME_SIGN}


class SectionHistory:
    """Per-step outputs of a section run (arrays, SI per unit span).

    t: end time of each step, s; t_force: the mid-step time at which force and moment apply.
    force, force_circ, force_nc: inertial complex force (F_X + i F_Y), N/m; moment, moment_circ,
    moment_nc: about mid-chord, N m/m; gamma_bound: m^2/s; lesp; n_vortices; substeps;
    shed_te, shed_le: circulation shed per step, m^2/s; theta: chord angle at the end of each step.
    """

    def __init__(self, rows: np.ndarray, t: np.ndarray, theta: np.ndarray, dt: float) -> None:
        self.rows = rows
        self.t = t
        self.t_force = t - 0.5 * dt
        self.theta = theta
        self.force_circ = rows[:, vk.O_FX_C] + 1j * rows[:, vk.O_FY_C]
        self.force_nc = rows[:, vk.O_FX_NC] + 1j * rows[:, vk.O_FY_NC]
        self.force = self.force_circ + self.force_nc
        self.moment_circ = rows[:, vk.O_M_C]
        self.moment_nc = rows[:, vk.O_M_NC]
        self.moment = self.moment_circ + self.moment_nc
        self.gamma_bound = rows[:, vk.O_GAMMA_B]
        self.lesp = rows[:, vk.O_LESP]
        self.n_vortices = rows[:, vk.O_N].astype(int)
        self.substeps = rows[:, vk.O_SUB].astype(int)
        self.shed_te = rows[:, vk.O_GAM_TE]
        self.shed_le = rows[:, vk.O_GAM_LE]

    def body_components(self, which: str = "force") -> tuple[np.ndarray, np.ndarray]:
        """(tangential, normal) components of a force series in the plate's axes at each step's end."""
        f = getattr(self, which) * np.exp(-1j * self.theta)
        return f.real, f.imag


class VortexSection:
    """One 2-D flat-plate section with point-vortex wakes from both edges.

    Args:
        chord: m, > 0.
        dt: time step, s, > 0 (sub-steps are added automatically where the edges move fast).
        rho: fluid density, kg/m^3.
        lev: "kutta" (both edges always shed, Ansari), "lesp" (leading edge gated by the LESP) or
            "none" (attached flow at the leading edge).
        lesp_crit: critical |LESP| for lev="lesp".
        u_ref: constant reference speed of the LESP normalisation and of the amalgamation criterion, m/s.
        core: desingularisation core radius as a fraction of the chord (applied in the circle plane
            to vortices and images alike); None: 0.025 with "euler", 0.0125 with "rk2". Resolved in
            the step, the 45-deg start's early leading-edge vortex is smaller than a 0.025 c core (rk2:
            circulation-weighted radius 0.011 c at 0.15 chord, converged in dt); it then stays on the
            edge and is pressed into the plate, and the leading-edge rate over 0.3-1 chord falls to
            0.12 U^2 (rk2 at dt 0.0025 c/U, 655 crossing and guard corrections; euler with lag 0
            likewise at 0.000625, 618 in 0.3 chord). Forward Euler's growth of every orbit (|1 + i omega dt| > 1)
            inflates that vortex in proportion to the step (radius 0.052, 0.032, 0.018 c at dt 0.01,
            0.0025, 0.000625; without the ``lag``), which made 0.025 look converged with "euler": 1.82,
            1.79, 1.78, 1.74 U^2 at dt 0.01, 0.005, 0.0025, 0.00125 c/U, then 1.48 at 0.000625 (the
            lag keeps that spreading at its value for dt 0.01 c/U). With 0.0125 "rk2"
            gives 1.85, 1.85, 1.86, 1.85 U^2 over the first four, without corrections; resolved like
            this, the 45-deg street after the first vortex leaves (~3 chords) is chaotic (rk2, dt
            0.005 c/U: single- and double-precision pair sums differ by 9 % RMS over 8 chords). The step
            converges only once u_ref dt is well below the core; coarser steps (the 2-D hover and
            wake-management checks run at about two cores per step) stay stable but are not
            converged in the step. At converged steps the core sets the Dickinson & Goetz early /
            late lift ratio of the 45-deg start (dt 0.005 c/U: 1.26, 1.26, 1.34, 1.47, 1.65, 2.31 at
            0.025, 0.0375, 0.05, 0.0625, 0.075, 0.1 c; band 1.3-2.0), and a 0.05 c core converges
            better in the step (0.63 % / 0.44 % RMS when dt halves from 0.01 and 0.005 c/U); the
            check at converged steps calibrates its core to the band with that
            (``validation.checks.section_dickinson_goetz_resolved``).
        eps_z: regularisation of 1/z' in the convection velocity (keeps vortices next to an edge from
            being catapulted).
        guard: vortices closer than (1 + guard) a to the circle are pushed out (impulse change booked);
            the newest vortex of each sheet only to the nascent floor 1.01 a, so no vortex that a step
            carried onto the plate surface reaches the next convection (it would leave at ~10^3 u_ref).
        scheme: "euler" (the seed's forward Euler) or "rk2" (Heun); see ``core`` and ``lag`` for the
            step convergence of each.
        lag: orbit lag tau of the "euler" scheme, in c / u_ref (0: off, the seed's scheme at every
            step). Forward Euler grows every vortex orbit by |1 + i omega h| per step, a spreading of
            the rolled-up vortices at the rate omega^2 h / 2; at the seed's steps that spreading is what
            keeps the leading-edge vortex off the plate and the street regular, and it is why the
            results depended on the step. A section whose step dt is finer than tau convects with
            z += h (u - (tau / 2) Du/Dt), Du/Dt from a second velocity evaluation at the predicted
            position: the modified equation of a forward-Euler step of tau for omega tau << 1 (at
            h = tau the scheme is that Euler step; its own error is O(tau h)). The spreading then
            stays at its value for a step of tau and the results converge as the step falls. The
            switch is on the section step dt, not the sub-step h = dt / m: sections with dt >= tau
            (the seed's steps; the 2-D hover; the quasi-3-D strips at 100 steps per wingbeat) are the
            seed's forward Euler, sub-steps included, so their results are unchanged; the results
            are continuous across dt = tau only where such steps need no sub-steps (a pair of
            vortices spread by a plate forced to 6 sub-steps: 22 % apart at dt = 0.99 and 1.01 tau).
            The lagged weights grow as tau / h (u1 weighs 1/2 - tau / 2h), so they amplify any jump
            of the velocity between the two evaluations; the runaway check still catches a blow-up. Ignored with
            "rk2". The default 0.01 is the step of the PotentialFlow.jl notebooks (aero.md 1.5).
            Measured on the 45-deg start (both edges shedding, 8 chords; RMS change of the lift
            history when the step halves; round-off: single- against double-precision pair sums at dt
            0.005; Dickinson & Goetz early / late lift ratio at dt 0.005, band 1.3-2.0):

            ========  ==============  ===============  =========  =========
            lag       0.01 -> 0.005   0.005 -> 0.0025  round-off  D&G ratio
            ========  ==============  ===============  =========  =========
            0 (seed)  3.3 %           2.7 %            0.26 %     1.23
            0.01      0.9 %           1.7 %            0.14 %     1.26
            0.015     1.4 %           3.1 %            0.86 %     1.47
            0.02      3.4 %           -                -          1.69
            ========  ==============  ===============  =========  =========

            More spreading raises the ratio (none at all, Heun with a 0.0125 c core: 1.17), but the
            street after 3 chords becomes sensitive and the finest steps press vortices into the plate
            (guard moves over 8 chords at lag 0.01: 251, 1112, 4047 at dt 0.01, 0.005, 0.0025; at
            0.015: 402, 1425, 9617), so the default stays at 0.01.
        substep_tol: most chord lengths an edge may travel in one sub-step; max_substeps: cap.
        merge: an :class:`Amalgamation`, or None to keep every vortex.
        vmax_factor: a vortex faster than this times u_ref means divergence.
        capacity: initial vortex capacity (grows as needed).
        te_shedding: False turns all shedding off (no wake: pure added-mass potential flow).
        capture: a free vortex that comes closer to an edge than that edge's nascent vortex joins it
            (circulation conserved, impulse change booked); see ``vortex_kernels._capture``.
        decay_time: quasi-3-D wake decay time constant, s (0: none, the pure 2-D model): every free
            vortex but the newest loses strength as exp(-t / decay_time), modelling vorticity carried
            out of the strip's plane by the 3-D wake; the impulse it takes along is not a force.
        drop: vortices weaker than drop * u_ref * chord are removed (with decay on).
        nascent_angle_deg: near-edge treatment (beyond the seed): a nascent vortex is placed on the
            trace of its sheet, but no further than this angle from the outward normal at its edge in
            the circle plane (twice it in the physical plane). A vortex on the circle next to an edge
            has a Kutta influence that falls as cos(angle): a sheet wrapped back along the plate
            surface otherwise demands single-step nascent strengths of order u_ref c (the force
            spikes of the 2-D hover). 180 turns the cone off (the seed's placement).
        wall_core: near-wall core: a vortex's core radius in the circle plane is at most wall_core
            times its distance from the circle (0: off), so the core never overlaps the plate and
            the image keeps the plate a streamline next to it; without it, sheet vortices pressed
            into the plate at small steps are pushed back out by the guard step after step (the
            LEV then never detaches).
        precision: "double" or "single": the precision of the O(N^2) pair sums of the convection
            velocities (positions, strengths, shedding, forces and everything else stay double).
            Single precision runs those sums 2.4-3.3x faster (measured at 150-4000 vortices); their
            relative error is ~1e-6 (the positions rounded to float32), far below the model's
            discretisation error, but a chaotic wake then follows a slightly different path. The
            quasi-3-D tier uses "single".
        label: name used in error messages (e.g. the strip).
    """

    def __init__(self, chord: float, dt: float, *, rho: float = 1.0, lev: str = "kutta", lesp_crit: float = 0.0,
                 u_ref: float = 1.0, core: float | None = None, eps_z: float = 0.1, guard: float = 0.05,
                 scheme: str = "euler", substep_tol: float = 0.05, max_substeps: int = 16,
                 merge: Amalgamation | None = None, vmax_factor: float = 200.0, capacity: int = 1024,
                 te_shedding: bool = True, capture: bool = True, decay_time: float = 0.0, drop: float = 1e-3,
                 nascent_angle_deg: float = 45.0, wall_core: float = 1.0, precision: str = "double",
                 lag: float = 0.01, label: str = "section") -> None:
        for name, value in (("chord", chord), ("dt", dt), ("rho", rho), ("u_ref", u_ref),
                            ("substep_tol", substep_tol), ("vmax_factor", vmax_factor)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r} must be a positive finite number")
        if core is None:
            core = 0.0125 if scheme == "rk2" else 0.025
        if not (math.isfinite(core) and core > 0):
            raise ValueError(f"core = {core!r} must be a positive fraction of the chord")
        for name, value in (("eps_z", eps_z), ("guard", guard), ("lesp_crit", lesp_crit)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value!r} must be a non-negative finite number")
        if not (math.isfinite(nascent_angle_deg) and 0.0 < nascent_angle_deg <= 180.0):
            raise ValueError(f"nascent_angle_deg = {nascent_angle_deg!r} must lie in (0, 180] degrees")
        if not (isinstance(lag, (int, float)) and math.isfinite(lag) and lag >= 0.0):
            raise ValueError(f"lag = {lag!r} must be a non-negative finite number (in c / u_ref; 0: off)")
        if not (math.isfinite(wall_core) and wall_core >= 0.0):
            raise ValueError(f"wall_core = {wall_core!r} must be a non-negative number (0: off)")
        if lev not in _LEV:
            raise ValueError(f"lev = {lev!r}; allowed: {sorted(_LEV)}")
        if scheme not in _SCHEMES:
            raise ValueError(f"scheme = {scheme!r}; allowed: {sorted(_SCHEMES)}")
        if int(max_substeps) < 1:
            raise ValueError(f"max_substeps = {max_substeps!r} must be >= 1")
        self.chord, self.dt, self.label = float(chord), float(dt), label
        if merge is not None:
            _check_merge(merge)
        if precision not in PRECISIONS:
            raise ValueError(f"precision = {precision!r}; allowed: {sorted(PRECISIONS)}")
        self.precision = precision
        self.merge = merge
        p = np.zeros(vk.N_PARAMS)
        p[vk.P_CHORD], p[vk.P_RHO], p[vk.P_CORE], p[vk.P_EPS_Z], p[vk.P_GUARD] = chord, rho, core, eps_z, guard
        p[vk.P_LESP_CRIT], p[vk.P_U_REF] = lesp_crit, u_ref
        p[vk.P_LEV_MODE], p[vk.P_SCHEME] = _LEV[lev], _SCHEMES[scheme]
        p[vk.P_SUB_TOL], p[vk.P_SUB_MAX] = substep_tol, int(max_substeps)
        m = merge or Amalgamation(limit=2**62, hard=2**62)
        p[vk.P_MERGE_V0], p[vk.P_MERGE_D0] = m.v0, m.d0
        p[vk.P_MERGE_LIMIT], p[vk.P_MERGE_HARD], p[vk.P_MERGE_WINDOW] = m.limit, max(m.hard, m.limit), m.window
        p[vk.P_MERGE_NEAR] = m.near
        if m.sweep is not None:
            p[vk.P_SWEEP_ON] = 1.0
            p[vk.P_SWEEP_X0], p[vk.P_SWEEP_Y0], p[vk.P_SWEEP_X1], p[vk.P_SWEEP_Y1] = m.sweep
        p[vk.P_MERGE_GMAX] = m.gamma_max if math.isfinite(m.gamma_max) else 0.0  # 0: no cap
        p[vk.P_MERGE_HARD_RULE] = HARD_RULES[m.hard_rule]
        p[vk.P_MERGE_CORE] = 1.0 if m.core_growth else 0.0
        p[vk.P_VMAX] = vmax_factor * u_ref
        p[vk.P_TE_SHED] = 1.0 if te_shedding else 0.0
        p[vk.P_CAPTURE] = 1.0 if capture else 0.0
        if not (math.isfinite(decay_time) and decay_time >= 0 and math.isfinite(drop) and drop >= 0):
            raise ValueError(f"decay_time = {decay_time!r} s and drop = {drop!r} must be non-negative numbers")
        p[vk.P_DECAY], p[vk.P_DROP] = decay_time, drop
        p[vk.P_NASCENT_ANGLE] = math.radians(nascent_angle_deg)
        p[vk.P_WALL_CORE] = wall_core
        p[vk.P_LAG] = lag * chord / u_ref
        self.params = p
        self._alloc(int(capacity))
        self.state = None

    def _alloc(self, capacity: int) -> None:
        self.z = np.zeros(capacity, dtype=np.complex128)
        self.gam = np.zeros(capacity)
        self.edge = np.zeros(capacity, dtype=np.int8)
        self.core2 = np.zeros(capacity)
        self.work = np.zeros((5, capacity), dtype=np.complex128)
        self.rbuf = np.zeros((9, 2 * capacity), dtype=PRECISIONS[self.precision])
        self.taken = np.zeros(capacity, dtype=np.int8)

    def _grow(self) -> None:
        n = self.n
        z, gam, edge, core2 = self.z[:n].copy(), self.gam[:n].copy(), self.edge[:n].copy(), self.core2[:n].copy()
        self._alloc(2 * self.z.size)
        self.z[:n], self.gam[:n], self.edge[:n], self.core2[:n] = z, gam, edge, core2

    # ------------------------------------------------------------------------------------------
    def start(self, state: PlateState, t0: float = 0.0) -> None:
        """Start from fluid at rest with the plate in ``state`` (an impulsive start if it moves): the
        first vortices are shed at t0. The delta-function force of an impulsive start is not reported."""
        self._kin = _check_state(state, "start state", self.label)
        self.st = np.zeros(vk.N_STATE)
        self.st[vk.S_LAST_TE] = -1
        self.st[vk.S_LAST_LE] = -1
        self.time = float(t0)
        self.steps = 0
        row = np.zeros(vk.N_OUT)
        vk.section_start(self.params, self.st, self.z, self.gam, self.edge, self.core2, self._kin, self.dt, self.taken,
                         row)
        if row[vk.O_ERR] != vk.ERR_NONE:
            raise SimulationDiverged(f"{self.label}: a singular shedding system at the start")

    @property
    def n(self) -> int:
        return int(self.st[vk.S_N])

    @property
    def lagged(self) -> bool:
        """True where the steps convect with the lagged Euler scheme (``scheme="euler"`` and dt below
        the orbit lag, see ``lag``), False for the seed's forward Euler or for "rk2"."""
        return bool(vk.uses_lag(self.params, self.dt))

    def step(self, state: PlateState) -> np.ndarray:
        """Advance from the current plate state to ``state`` one dt later; returns the output row."""
        kin1 = _check_state(state, f"plate state at step {self.steps + 1}", self.label)
        while self.n + 2 * int(self.params[vk.P_SUB_MAX]) + 2 > self.z.size:
            self._grow()
        row = np.zeros(vk.N_OUT)
        vk.section_step(self.params, self.st, self.z, self.gam, self.edge, self.core2, self._kin, kin1, self.dt,
                        self.work, self.rbuf, self.taken, row)
        err = int(row[vk.O_ERR])
        if err != vk.ERR_NONE:
            what = {vk.ERR_NONFINITE: "non-finite values", vk.ERR_RUNAWAY: "a runaway vortex velocity",
                    vk.ERR_CAPACITY: "vortex capacity exhausted", vk.ERR_SINGULAR: "a singular shedding system"}[err]
            raise SimulationDiverged(f"{self.label}: {what} at step {self.steps + 1} (t = {self.time + self.dt:.6g} s, "
                                     f"{self.n} vortices)")
        self._kin = kin1
        self.time += self.dt
        self.steps += 1
        return row

    def run(self, motion: Motion, n_steps: int, t0: float = 0.0) -> SectionHistory:
        """Start at motion(t0) and take n_steps steps; returns the history."""
        if int(n_steps) != n_steps or n_steps < 1:
            raise ValueError(f"n_steps = {n_steps!r} must be a positive integer")
        self.start(motion(t0), t0)
        rows = np.zeros((int(n_steps), vk.N_OUT))
        t = np.zeros(int(n_steps))
        th = np.zeros(int(n_steps))
        for i in range(int(n_steps)):
            ti = t0 + (i + 1) * self.dt
            s = motion(ti)
            rows[i] = self.step(s)
            t[i] = ti
            th[i] = s.theta
        return SectionHistory(rows, t, th, self.dt)

    def vortices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of (positions complex m, strengths m^2/s, edge 0 = trailing / 1 = leading)."""
        n = self.n
        return self.z[:n].copy(), self.gam[:n].copy(), self.edge[:n].copy()

    def vortex_cores(self) -> np.ndarray:
        """Each free vortex's own core radius, m (0 as shed; see ``Amalgamation.core_growth``), in the
        order of :meth:`vortices`."""
        return np.sqrt(self.core2[:self.n])

    def field_velocity(self, points) -> np.ndarray:
        """Absolute velocity (complex, m/s) at inertial points off the plate, for the current state."""
        pts = np.ascontiguousarray(np.atleast_1d(np.asarray(points, dtype=np.complex128)))
        out = np.zeros(pts.size, dtype=np.complex128)
        k = self._kin
        vk.field_velocity(pts, self.z, self.gam, self.n, complex(k[0], k[1]), k[2], complex(k[3], k[4]), k[5],
                          self.chord, out)
        return out


def _check_merge(m: Amalgamation) -> None:
    """ValueError for an Amalgamation with bad new fields (sweep, gamma_max, hard_rule)."""
    if not isinstance(m, Amalgamation):
        raise ValueError(f"merge = {m!r} must be an Amalgamation or None")
    if m.sweep is not None:
        try:
            seg = tuple(float(v) for v in m.sweep)
        except (TypeError, ValueError):
            raise ValueError(f"Amalgamation.sweep = {m.sweep!r} must be None or (x0, y0, x1, y1) in m") from None
        if len(seg) != 4 or not all(math.isfinite(v) for v in seg):
            raise ValueError(f"Amalgamation.sweep = {m.sweep!r} must be None or four finite numbers "
                             "(x0, y0, x1, y1), m")
    g = m.gamma_max
    if not (isinstance(g, (int, float)) and not math.isnan(g) and g > 0):
        raise ValueError(f"Amalgamation.gamma_max = {g!r} must be > 0 (u_ref c; inf: no cap)")
    if m.hard_rule not in HARD_RULES:
        raise ValueError(f"Amalgamation.hard_rule = {m.hard_rule!r}; allowed: {sorted(HARD_RULES)}")


def _check_state(state: PlateState, what: str, label: str) -> np.ndarray:
    arr = state.as_array()
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{label}: {what} is not finite: {state}")
    return arr


# ----------------------------------------------------------------------------------------------
# prescribed motions
# ----------------------------------------------------------------------------------------------
def pivoting_motion(x: Callable, y: Callable, theta: Callable, chord: float, pivot: float = 0.5) -> Motion:
    """Motion from pivot-point functions returning (value, rate): x(t), y(t) in m, theta(t) in rad;
    the pivot lies ``pivot`` of the chord from the leading edge."""
    arm = (pivot - 0.5) * chord  # body x of the pivot relative to mid-chord

    def motion(t: float) -> PlateState:
        (px, pxd), (py, pyd), (th, thd) = x(t), y(t), theta(t)
        rot = cmath.exp(1j * th)
        zc = complex(px, py) - rot * arm
        zcd = complex(pxd, pyd) - 1j * thd * rot * arm
        return PlateState(zc, th, zcd, thd)

    return motion


def impulsive_start(speed: float, alpha_deg: float, chord: float = 1.0) -> Motion:
    """Plate moving leading edge first along -X at ``speed`` from t = 0, angle of attack alpha
    (lift along +Y, drag along +X)."""
    th = -math.radians(alpha_deg)
    return pivoting_motion(lambda t: (-speed * t, -speed), lambda t: (0.0, 0.0), lambda t: (th, 0.0), chord)


def hover_2d(amplitude: float, frequency: float, phase: float, chord: float = 1.0, alpha0_deg: float = 90.0,
             beta_deg: float = 45.0) -> Motion:
    """Wang, Birch & Dickinson (2004) 2-D hover: x = (A0/2) cos(2 pi f t), chord angle (trailing to
    leading edge, from +X) alpha = alpha0 + beta sin(2 pi f t + phase), pivot at mid-chord.
    phase > 0 advanced, 0 symmetric, < 0 delayed rotation."""
    w = 2 * math.pi * frequency
    b = math.radians(beta_deg)
    a0 = math.radians(alpha0_deg)
    return pivoting_motion(
        lambda t: (0.5 * amplitude * math.cos(w * t), -0.5 * amplitude * w * math.sin(w * t)),
        lambda t: (0.0, 0.0),
        lambda t: (a0 + b * math.sin(w * t + phase) + math.pi, b * w * math.cos(w * t + phase)),
        chord)


def section_motion_from_kinematics(kinematics, radius: float, chord: float, wing: int = 0,
                                   pitch_axis: float = 0.25) -> Motion:
    """The 2-D motion of a wing section at ``radius`` (m) from the wing kinematics (stroke-plane
    frame unwrapped: X = r phi along the stroke arc, Y = r theta along the stroke-plane normal).

    With the joint conventions of :mod:`fmav_mujoco.kinematics` (pitch psi from the vertical, positive
    tilting the leading edge toward +phi), the chord angle is theta = -pi/2 - psi; the pivot is the
    pitch axis, ``pitch_axis`` of the chord from the leading edge. Constant frequency from phase 0.
    """
    q = np.zeros((2, 3))
    qd = np.zeros((2, 3))
    qdd = np.zeros((2, 3))

    def angles(t):
        kinematics.evaluate(t * kinematics.frequency, q, qd, qdd)
        return q[wing].copy(), qd[wing].copy()

    def x(t):
        a, r = angles(t)
        return radius * a[0], radius * r[0]

    def y(t):
        a, r = angles(t)
        return radius * a[1], radius * r[1]

    def theta(t):
        a, r = angles(t)
        return -0.5 * math.pi - a[2], -r[2]

    return pivoting_motion(x, y, theta, chord, pivot=pitch_axis)
