"""Independent reference values (closed forms and published data) used by the tests, the validation
plots and the validation report (through :mod:`.checks`). Each entry names its source;
``reference/aero.md`` 5 and ``reference/structure.md`` have the details. One copy of every value."""

from __future__ import annotations

import math

import numpy as np

from ..structure import beam as _beam

#: roots of cos(bL) cosh(bL) = -1 (clamped-free bending), beta_r L for r = 1..5 (kept in the beam module)
CANTILEVER_BETA_L = _beam.CANTILEVER_BETA_L
#: exact flexibility (m/N) of a clamped cantilever with piecewise-constant EI (unit-load method)
cantilever_flexibility = _beam.cantilever_flexibility


def wagner_jones(s):
    """R.T. Jones' approximation of Wagner's function; s in semichords travelled."""
    s = np.asarray(s, dtype=float)
    return 1.0 - 0.165 * np.exp(-0.0455 * s) - 0.335 * np.exp(-0.3 * s)


def kutta_joukowski_cl(alpha_rad: float) -> float:
    """Steady lift coefficient of a flat plate in attached flow, 2 pi sin(alpha) (per 1/2 rho U^2 c)."""
    return 2.0 * math.pi * math.sin(alpha_rad)


def plate_added_mass(chord: float, rho: float) -> float:
    """Added mass per unit span of a flat plate moving normal to itself, rho pi c^2 / 4 (kg/m)."""
    return rho * math.pi * chord**2 / 4.0


def plate_added_inertia_midchord(chord: float, rho: float) -> float:
    """Added moment of inertia per unit span about mid-chord, rho pi c^4 / 128 (kg m)."""
    return rho * math.pi * chord**4 / 128.0


def rotational_normal_force(rho: float, speed: float, omega: float, chord: float, pivot: float) -> float:
    """Quasi-steady rotational circulation force per unit span, pi (3/4 - x0) rho U Omega c^2
    (Sane & Dickinson 2002 theory value; x0 = pivot from the leading edge / chord)."""
    return math.pi * (0.75 - pivot) * rho * speed * omega * chord**2


#: Dickinson & Goetz 1993: above 13.5 deg an LEV stays for ~2 chords, ~80 % more lift than at 5 chords;
#: below, no delay. The accepted band for C_L(0.5-1.5 chords) / C_L(4.5-5.5 chords) at 45 deg:
DICKINSON_GOETZ_STALL_DEG = 13.5
DICKINSON_GOETZ_RATIO_BAND = (1.3, 2.0)


#: Wang, Birch & Dickinson 2004 2-D hover (x = (A0/2) cos 2 pi f t, alpha = 90 + 45 sin(2 pi f t + phi) deg):
#: stroke amplitude over chord and the three rotation timings (phase phi, rad)
WANG_HOVER_A0_OVER_C = 2.8
WANG_HOVER_PITCH_DEG = 45.0
WANG_HOVER_PHASES = {"advanced": math.pi / 4, "symmetric": 0.0, "delayed": -math.pi / 4}
#: bound on |C_L| (on U_max = pi f A0) over cycles 2-4 of the point-vortex stress test of these
#: kinematics (issue 3): force spikes, not the mean, are its failure mode
WANG_HOVER_MAX_CL = 6.0


def dickinson_cl_deg(alpha_deg: float) -> float:
    """Dickinson, Lehmann & Sane 1999 translational lift fit, C_L = 0.225 + 1.58 sin(2.13 a - 7.20 deg)
    (a in degrees; per 1/2 rho S U_r2^2)."""
    return 0.225 + 1.58 * math.sin(math.radians(2.13 * alpha_deg - 7.20))


#: Robofly protocol R6 (Dickinson et al. 1999 Fig. 3; reference/insect_data.md 3.2): stroke amplitude,
#: mid-stroke angle of attack, flip advance/delay as a fraction of the cycle
ROBOFLY_STROKE_DEG = 160.0
ROBOFLY_ALPHA_MID_DEG = 40.0
ROBOFLY_ROTATION_ADVANCE = 0.08
#: translating-wing check: C_L(45 deg) of the fit (1.80) over 2-3 chords travelled from rest, within 20 %
ROBOFLY_TRANSLATION_CHORDS = (2.0, 3.0)
ROBOFLY_TRANSLATION_TOLERANCE = 0.20
#: Robofly ordering (Dickinson et al. 1999; Sane & Dickinson 2001 R2/R3): advanced and symmetric both well
#: above delayed; the acceptance margin asked for: at least 20 % above delayed
ROBOFLY_ROTATION_MARGIN = 0.20


def dickinson_cd_deg(alpha_deg: float) -> float:
    """Dickinson, Lehmann & Sane 1999 translational drag fit, C_D = 1.92 - 1.55 cos(2.04 a - 9.82 deg)
    (a in degrees; per 1/2 rho S U_r2^2)."""
    return 1.92 - 1.55 * math.cos(math.radians(2.04 * alpha_deg - 9.82))


#: Dickinson, Lehmann & Sane 1999 published values at 45 deg (the fits' table): C_L, C_D
DICKINSON_TABLE_45DEG = (1.80, 1.70)

# ---------------------------------------------------------------------------------------- structure
# (reference/structure.md; the closed forms of a uniform clamped-free beam)

# CANTILEVER_BETA_L (roots of cos(bL) cosh(bL) = -1, beta_r L for r = 1..5) and the exact
# flexibility of a stepped cantilever (unit-load method) are kept in one copy beside the beam model
# (fmav_mujoco.structure.beam) and re-exported here.


def cantilever_bending_omega(ei: float, mu: float, length: float, modes: int = 5) -> np.ndarray:
    """Bending natural frequencies (rad/s) of a uniform cantilever, (beta_r L)^2 sqrt(EI / (mu L^4))."""
    return np.array(CANTILEVER_BETA_L[:modes]) ** 2 * math.sqrt(ei / (mu * length**4))


def cantilever_torsion_omega(gj: float, ip: float, length: float, modes: int = 5) -> np.ndarray:
    """Torsion natural frequencies (rad/s) of a uniform clamped-free shaft, (2r - 1)(pi/2) sqrt(GJ/(I_p L^2))."""
    return (2 * np.arange(1, modes + 1) - 1) * math.pi / 2 * math.sqrt(gj / (ip * length**2))


def cantilever_tip_deflection(load: float, ei: float, length: float) -> float:
    """Tip deflection (m) of a cantilever under a tip load P, P L^3 / (3 EI)."""
    return load * length**3 / (3.0 * ei)


def seed_accuracy_rule(modes: int, error_percent: float) -> int:
    """The seed's rule n > (2r - 1) pi / sqrt(eps) (eps in per cent): the smallest such integer n."""
    return int(math.floor((2 * modes - 1) * math.pi / math.sqrt(error_percent))) + 1


def seed_eqn2_matrix(a: float, l: float, E: float, I1: float, I2: float, I3: float) -> np.ndarray:
    """The seed's Eqn (2): the assembled n = 3 bending stiffness (translations first, theta = -w')."""
    return (2 * E / l**3) * np.array([
        [6 / a**3 * I1 + 6 * I2, -6 * I2, 0, (3 / a**2 * I1 - 3 * I2) * l, -3 * I2 * l, 0],
        [-6 * I2, 6 * I2 + 6 * I3, -6 * I3, 3 * I2 * l, (3 * I2 - 3 * I3) * l, -3 * I3 * l],
        [0, -6 * I3, 6 * I3, 0, 3 * I3 * l, 3 * I3 * l],
        [(3 / a**2 * I1 - 3 * I2) * l, 3 * I2 * l, 0, (2 / a * I1 + 2 * I2) * l**2, I2 * l**2, 0],
        [-3 * I2 * l, (3 * I2 - 3 * I3) * l, 3 * I3 * l, I2 * l**2, (2 * I2 + 2 * I3) * l**2, I3 * l**2],
        [0, -3 * I3 * l, 3 * I3 * l, 0, I3 * l**2, 2 * I3 * l**2]])


#: bending-torsion coupled beam (EI = mu = L = 1, GJ = 0.5, I_p = 0.01, mass-axis offset e = 0.05):
#: the first six natural frequencies (rad/s) of the exact transfer-matrix solution (structure.md 2.3)
COUPLED_BEAM_EXACT_OMEGA = (3.4727, 12.7201, 21.1815, 38.2770, 51.9306, 68.3491)

#: first flapwise frequency (per sqrt(EI/(mu L^4))) of a uniform cantilever spinning at the
#: non-dimensional rate Omega_bar = 1 and 2 (centrifugal stiffening; structure.md 5.3)
SPINNING_BEAM_OMEGA1 = {1.0: 3.6816, 2.0: 4.1373}


def newmark_period_elongation(omega_h: float) -> float:
    """Relative period elongation of the average-acceleration Newmark scheme, ~ (omega h)^2 / 12."""
    return omega_h**2 / 12.0


def base_rotation_tip_deflection(mu: float, theta_ddot: float, length: float, ei: float) -> float:
    """Quasi-static tip deflection (m) of a uniform cantilever whose clamp rotates at angular
    acceleration theta_ddot about an axis through the root normal to the beam, 11 mu theta_ddot L^5 / (120 EI)."""
    return 11.0 * mu * theta_ddot * length**5 / (120.0 * ei)
