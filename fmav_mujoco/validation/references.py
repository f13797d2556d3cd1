"""Independent reference values (closed forms and published data) used by the tests and the validation
plots. Each entry names its source; ``reference/aero.md`` 5 has the details."""

from __future__ import annotations

import math

import numpy as np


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
