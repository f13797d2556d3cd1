"""numba kernels of the 2-D point-vortex flat-plate section (Ansari's model, ``reference/aero.md`` 1, 3, 4).

Conventions (aero.md 0): section plane inertial, complex ``z = X + iY``; plate of chord c with mid-chord
``zc`` and chord angle ``th``; body coordinate ``zh = (z - zc) e^{-i th}`` with the leading edge at
``zh = -c/2`` and the trailing edge at ``+c/2``; circle plane ``zh = zeta + a^2/zeta``, ``a = c/4``;
circulation positive counter-clockwise. Every free vortex has its circle-theorem image, so the bound
circulation is minus the sum of the free ones and Kelvin's theorem holds identically.

A section's free vortices live in flat arrays (``z`` complex positions, ``gam`` strengths, ``edge``
0 = trailing, 1 = leading, ``core2`` the square of a vortex's own core radius in m^2, 0 as shed and
grown only by merges with ``Amalgamation.core_growth``; index order = age). Scalars travel in small
float arrays (layouts below), so one call advances one section through one time step, sub-steps
included, without allocating.
"""

from __future__ import annotations

import cmath
import math
import types

import numpy as np
from numba import njit, prange

# ---- parameter array layout (float64)
P_CHORD, P_RHO, P_CORE, P_EPS_Z, P_GUARD, P_LESP_CRIT, P_U_REF, P_LEV_MODE, P_SCHEME = 0, 1, 2, 3, 4, 5, 6, 7, 8
P_SUB_TOL, P_SUB_MAX, P_MERGE_V0, P_MERGE_D0, P_MERGE_LIMIT, P_MERGE_HARD, P_MERGE_WINDOW, P_VMAX = (
    9, 10, 11, 12, 13, 14, 15, 16)
P_TE_SHED, P_CAPTURE, P_MERGE_NEAR, P_DECAY, P_DROP, P_NASCENT_ANGLE, P_WALL_CORE = 17, 18, 19, 20, 21, 22, 23
P_SWEEP_ON, P_SWEEP_X0, P_SWEEP_Y0, P_SWEEP_X1, P_SWEEP_Y1, P_MERGE_GMAX = 24, 25, 26, 27, 28, 29
P_LAG = 30  # orbit lag tau of the Euler scheme, s (see _section_step)
P_MERGE_HARD_RULE = 31  # which vortex merges above the hard count (HARD_OLDEST, ...; see _merge_old)
P_MERGE_CORE = 32  # 1: a merged vortex takes the spread of what it absorbed as its core (see _merge_pair)
N_PARAMS = 33
HARD_OLDEST, HARD_FARTHEST, HARD_SAME_SIGN = 0, 1, 2
LEV_ALWAYS, LEV_LESP, LEV_NEVER = 0, 1, 2
SCHEME_EULER, SCHEME_RK2 = 0, 1

# ---- state array layout (float64): impulse of the previous step, last shed indices, counters
S_P_CIRC_RE, S_P_CIRC_IM, S_P_NC_RE, S_P_NC_IM, S_PI_CIRC, S_PI_NC, S_LAST_TE, S_LAST_LE, S_N, S_STEPS = (
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9)
S_ART_RE, S_ART_IM, S_ART_PI, S_MERGED, S_GUARDED = 10, 11, 12, 13, 14
S_RESTART_TE, S_RESTART_LE, S_CAPTURED = 15, 16, 17  # diagnostics: sheet restarts per edge, captures
S_MERGE_FALLBACK = 18  # diagnostic: merges of HARD_SAME_SIGN that fell back to _merge_farthest's rule
N_STATE = 19

# ---- output array layout (float64), one row per step
O_FX_C, O_FY_C, O_FX_NC, O_FY_NC, O_M_C, O_M_NC, O_GAMMA_B, O_LESP, O_GAM_TE, O_GAM_LE, O_N, O_SUB, O_ERR = (
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12)
N_OUT = 13
ERR_NONE, ERR_NONFINITE, ERR_RUNAWAY, ERR_CAPACITY, ERR_SINGULAR = 0, 1, 2, 3, 4

TWO_PI = 2.0 * math.pi


@njit(cache=True, fastmath=False, inline="always")
def to_circle(zh, a):
    """Circle-plane point of a body-frame point (branch with |zeta| >= a, cut on the plate).

    The roots of zeta^2 - zh zeta + a^2 = 0 multiply to a^2, so one lies outside the circle: one
    complex square root and a comparison (on the plate itself, where both have |zeta| = a, the upper
    one)."""
    r = cmath.sqrt(zh * zh - 4.0 * a * a)
    z1 = 0.5 * (zh + r)
    z2 = 0.5 * (zh - r)
    m1 = z1.real * z1.real + z1.imag * z1.imag
    m2 = z2.real * z2.real + z2.imag * z2.imag
    if m1 > m2 or (m1 == m2 and z1.imag >= z2.imag):
        return z1
    return z2


@njit(cache=True, fastmath=False, inline="always")
def from_circle(zeta, a):
    return zeta + a * a / zeta


@njit(cache=True, fastmath=False)
def kutta_coefficients(zeta, a):
    """(A_TE, A_LE): the edge residuals W'(edge)/i per unit circulation of a vortex at zeta (real)."""
    # Re(1 / (+-a - zeta)) in real arithmetic
    xt = a - zeta.real
    xl = -a - zeta.real
    y2 = zeta.imag * zeta.imag
    ate = -(2.0 * xt / (xt * xt + y2) - 1.0 / a) / TWO_PI
    ale = -(2.0 * xl / (xl * xl + y2) + 1.0 / a) / TWO_PI
    return ate, ale


@njit(cache=True, fastmath=False)
def pair_impulse(zeta, a):
    """Vortex-pair (vortex + image) impulse factor zeta - a^2/conj(zeta), body axes, per unit rho Gamma."""
    r2 = zeta.real * zeta.real + zeta.imag * zeta.imag
    return zeta * (1.0 - a * a / r2)  # a^2 / conj(zeta) = a^2 zeta / |zeta|^2


@njit(cache=True, fastmath=False)
def pair_angular(zeta, zh, a):
    """Angular impulse factor of a vortex and its image about mid-chord, per unit rho Gamma."""
    r2 = zeta.real * zeta.real + zeta.imag * zeta.imag
    re_conj_sq = zeta.real * zeta.real - zeta.imag * zeta.imag  # Re(conj(zeta)^2) = Re(zeta^2)
    return -0.5 * (zh.real * zh.real + zh.imag * zh.imag) + a * a + a * a * a * a * re_conj_sq / (r2 * r2)


@njit(cache=True, fastmath=False)
def impulses(z, gam, n, zc, rot, a, rho, vn, om, c, zeta_c):
    """(P_circ, P_nc, Pi_circ, Pi_nc): fluid impulse (inertial, complex) and angular impulse (about mid-chord).

    zeta_c: the vortices' circle-plane points at this plate state (see ``_map_all``)."""
    pc = 0.0 + 0.0j
    pic = 0.0
    conj_rot = rot.conjugate()
    for k in range(n):
        zh = (z[k] - zc) * conj_rot
        zeta = zeta_c[k]
        pc += gam[k] * pair_impulse(zeta, a)
        pic += gam[k] * pair_angular(zeta, zh, a)
    pc = -1j * rho * rot * pc
    ma = rho * math.pi * c * c / 4.0
    pnc = 1j * rot * ma * vn
    pinc = rho * math.pi / 8.0 * (c / 2.0) ** 4 * om
    return pc, pnc, rho * pic, pinc


PAIR_BLOCK = 256
PARALLEL_MIN_TARGETS = 512


def _pair_sums(tx, ty, d2, sx, sy, sg, s2, n_t, n_s, out_x, out_y):
    """out_x + i out_y = sum_k sg_k conj(t_j - s_k) / (|t_j - s_k|^2 + d2_j + s2_k) for every target j.

    d2: the targets' squared cores, s2: the sources' own (zero for every vortex as shed: such a
    source takes a loop without the term, so its sums are bit for bit those of the kernel before
    own cores; an add in every pair cost 5-16 % of the pair rate, measured here).

    The arithmetic runs in the inputs' precision (float64, or float32 for the fast tier: packed
    single-precision division has twice the lanes and a shorter latency; 2.4-3.3x the pair rate here).

    The O(N^2) core of the convection step. Targets go in blocks; within a block the sources are the
    middle loop and the block's targets the innermost, so every target keeps its own accumulator and
    the inner loop vectorises (one packed division per lane group) without reassociating any sum (no
    fastmath). The block's targets and accumulators are copied into arrays local to the block, which
    is what lets LLVM prove they do not alias the inputs. A target that is also a source adds
    exactly zero to itself (d2 > 0).
    """
    nb = (n_t + PAIR_BLOCK - 1) // PAIR_BLOCK
    for b in prange(nb):
        j0 = b * PAIR_BLOCK
        m = min(n_t, j0 + PAIR_BLOCK) - j0
        lx = np.empty(PAIR_BLOCK, tx.dtype)
        ly = np.empty(PAIR_BLOCK, tx.dtype)
        ld = np.empty(PAIR_BLOCK, tx.dtype)
        ax = np.zeros(PAIR_BLOCK, tx.dtype)
        ay = np.zeros(PAIR_BLOCK, tx.dtype)
        for j in range(m):
            lx[j] = tx[j0 + j]
            ly[j] = ty[j0 + j]
            ld[j] = d2[j0 + j]
        for k in range(n_s):
            xk = sx[k]
            yk = sy[k]
            gk = sg[k]
            ck = s2[k]
            if ck == 0.0:  # a source without its own core (every vortex as shed): no add in the loop
                for j in range(m):
                    dx = lx[j] - xk
                    dy = ly[j] - yk
                    f = gk / (dx * dx + dy * dy + ld[j])
                    ax[j] += f * dx
                    ay[j] -= f * dy
            else:
                for j in range(m):
                    dx = lx[j] - xk
                    dy = ly[j] - yk
                    f = gk / (dx * dx + dy * dy + ld[j] + ck)
                    ax[j] += f * dx
                    ay[j] -= f * dy
        for j in range(m):
            out_x[j0 + j] = ax[j]
            out_y[j0 + j] = ay[j]


def _variant(fn, name: str, **bindings):
    """A copy of the plain function ``fn`` named ``name`` whose globals bind ``bindings``: one source,
    several compiled variants (each its own numba cache entry, keyed on the name). Used where a kernel
    must exist with and without a reference to the multi-threaded pair kernel -- a parallel kernel
    merely reachable from inside a parallel region is a nested launch, and passing kernels as
    arguments would stop numba from caching. Two dispatchers of the *same* function would share one
    cache file (numba names it after the function), so a serial caller could load parallel code."""
    g = dict(fn.__globals__)
    g.update(bindings)
    out = types.FunctionType(fn.__code__, g, name, fn.__defaults__, fn.__closure__)
    out.__qualname__ = name
    out.__doc__ = fn.__doc__
    return out


#: the pair kernel on all cores (large sections) and on one (small sections, or inside a loop that
#: is already parallel over strips). error_model="numpy": with numba's default ("python") every
#: division carries a zero test that raises ZeroDivisionError, a branch that keeps LLVM from
#: vectorising the inner loop (the serial kernel ran 4x slower, scalar; parallel regions use the
#: numpy model already). d2 > 0, so no division here is by zero.
pair_sums = njit(cache=True, fastmath=False, parallel=True, error_model="numpy")(_variant(_pair_sums, "pair_sums"))
pair_sums_serial = njit(cache=True, fastmath=False, error_model="numpy")(_variant(_pair_sums, "pair_sums_serial"))


@njit(cache=True, fastmath=False)
def uses_lag(prm, dt):
    """Whether a section step dt (s) convects with the lagged Euler scheme: the "euler" scheme with an
    orbit lag tau (prm[P_LAG], s) longer than the step; dt = tau is plain Euler, whatever the rounding."""
    return int(prm[P_SCHEME]) != SCHEME_RK2 and prm[P_LAG] > dt * (1.0 + 1e-9)


@njit(cache=True, fastmath=False)
def pair_sums_auto(tx, ty, d2, sx, sy, sg, s2, n_t, n_s, out_x, out_y):
    """The pair kernel on all cores for large sections, on one for small ones."""
    if n_t >= PARALLEL_MIN_TARGETS:
        pair_sums(tx, ty, d2, sx, sy, sg, s2, n_t, n_s, out_x, out_y)
    else:
        pair_sums_serial(tx, ty, d2, sx, sy, sg, s2, n_t, n_s, out_x, out_y)


pair_kernel = velocities = None  # bound per compiled variant by _variant (see below)


def _induced_velocities(z, gam, core2, n, zc, rot, a, vn, om, delta, eps_z, wall_core, vel, zeta, img, rbuf,
                        cached):
    """Inertial velocity (complex) of every free vortex: plate motion, all other vortices, all images.

    Desingularised in the circle plane (vortices and images alike, core delta mapped by 1/|z'| at the
    target, and at most wall_core times the target's distance from the circle when wall_core > 0),
    plus the vortices' own cores (core2, m^2; zero as shed): a pair's squared core is the target's
    delta^2 plus both vortices' own (each mapped by 1/|z'| at its vortex; the target's total kept
    within the wall cap), and an image's squared own core is its vortex's times a^2/|zeta|^2, which
    keeps the circle a streamline of the smoothed vortex and image together; with the Routh
    correction for the map and a regularised 1/z'. zeta, img: complex scratch (>= n); rbuf: float
    scratch (9, >= 2n), float64 or float32 (the pair sums then run in single precision; everything
    else stays double). Compiled as ``induced_velocities`` (pair kernel on all
    cores for large sections) and ``induced_velocities_serial`` (for callers parallel over strips).
    cached: zeta already holds the circle-plane points of z at this plate state (else they are
    computed into it).
    """
    conj_rot = rot.conjugate()
    a2 = a * a
    tx, ty, d2, sx, sy, sg, ox, oy, s2 = rbuf[0], rbuf[1], rbuf[2], rbuf[3], rbuf[4], rbuf[5], rbuf[6], rbuf[7], rbuf[8]
    for k in range(n):
        if cached:
            zk = zeta[k]
        else:
            zk = to_circle((z[k] - zc) * conj_rot, a)
            zeta[k] = zk
        r2 = zk.real * zk.real + zk.imag * zk.imag
        img[k] = zk * (a2 / r2)  # a^2 / conj(zeta)
        inv = zk.conjugate() / r2
        zp = 1.0 - a2 * inv * inv
        dz = delta / max(abs(zp), 1e-12)
        if wall_core > 0.0:
            dz = min(dz, wall_core * (math.sqrt(r2) - a))
        d2k = dz * dz
        own2 = 0.0
        if core2[k] > 0.0:  # (a vortex as shed skips this: bit for bit the runs without own cores)
            own = math.sqrt(core2[k]) / max(abs(zp), 1e-12)
            own2 = own * own
            d2k += own2
            if wall_core > 0.0:
                d2k = min(d2k, (wall_core * (math.sqrt(r2) - a)) ** 2)
        tx[k] = zk.real
        ty[k] = zk.imag
        d2[k] = d2k
        sx[k] = zk.real
        sy[k] = zk.imag
        sg[k] = gam[k]
        s2[k] = own2
        sx[n + k] = img[k].real
        sy[n + k] = img[k].imag
        sg[n + k] = -gam[k]
        # on the circle |zeta - image|^2 = (a^2/r^2) |zeta - zeta_k|^2, so this core keeps the circle a
        # streamline of the smoothed vortex and its image together (exactly, for a target on it)
        s2[n + k] = own2 * (a2 / r2)
    pair_kernel(tx, ty, d2, sx, sy, sg, s2, n, 2 * n, ox, oy)
    for j in range(n):
        zj = zeta[j]
        inv = zj.conjugate() / (zj.real * zj.real + zj.imag * zj.imag)  # 1 / zeta, one real division
        inv2 = inv * inv
        inv3 = inv2 * inv
        zp = 1.0 - a2 * inv2
        w = complex(ox[j], oy[j]) * (-1j / TWO_PI)
        w += 2j * a2 * vn * inv2 + 2j * om * a2 * a2 * inv3
        zpp = 2.0 * a2 * inv3
        reg = zp.conjugate() / (zp.real * zp.real + zp.imag * zp.imag + eps_z * eps_z)
        w -= gam[j] * (-1j / (2.0 * TWO_PI)) * zpp * reg
        ub = w * reg
        vel[j] = rot * ub.conjugate()


induced_velocities = njit(cache=True, fastmath=False)(
    _variant(_induced_velocities, "induced_velocities", pair_kernel=pair_sums_auto))
induced_velocities_serial = njit(cache=True, fastmath=False)(
    _variant(_induced_velocities, "induced_velocities_serial", pair_kernel=pair_sums_serial))


@njit(cache=True, fastmath=False)
def _remove(z, gam, edge, core2, n, i, zeta_c):
    for k in range(i, n - 1):
        z[k] = z[k + 1]
        gam[k] = gam[k + 1]
        edge[k] = edge[k + 1]
        core2[k] = core2[k + 1]
        zeta_c[k] = zeta_c[k + 1]
    return n - 1


@njit(cache=True, fastmath=False)
def _map_all(z, n, zc, rot, a, zeta_c):
    """zeta_c[k] = circle-plane point of vortex k at this plate state, for every vortex. The kernels
    keep this cache in step with every move, removal and addition between two plate states, so the
    map (one complex square root per vortex) runs once per sub-step instead of once per pass."""
    conj_rot = rot.conjugate()
    for k in range(n):
        zeta_c[k] = to_circle((z[k] - zc) * conj_rot, a)


@njit(cache=True, fastmath=False)
def _drop(z, gam, edge, core2, n, i, st, zeta_c):
    """Remove vortex i, keep the sheets' last-vortex indices pointing at the same vortices, count it
    (merged/captured/dropped); returns the new count."""
    n = _remove(z, gam, edge, core2, n, i, zeta_c)
    for idx in (S_LAST_TE, S_LAST_LE):
        if st[idx] > i:
            st[idx] -= 1
    st[S_MERGED] += 1
    return n


@njit(cache=True, fastmath=False)
def _merged_position(zi, gi, zk, gk):
    """Where two merging vortices go: their circulation centroid (conserves sum G z) for the same
    sign; for opposite signs (only above the hard cap) the |G|-weighted point, so it stays between
    them. gi != 0."""
    if gi * gk > 0.0:
        return (gi * zi + gk * zk) / (gi + gk)
    wi, wk = abs(gi), abs(gk)
    return (wi * zi + wk * zk) / (wi + wk)


@njit(cache=True, fastmath=False)
def _merge_dist(zk, zc, c, prm):
    """Distance (chords) of a point from the region the amalgamation keeps: the plate (from its ends,
    |z - zc| / c - 1/2), or, with a swept segment set, the nearer of the plate and the band of
    half-width c/2 about the segment (the mid-chord's stroke path); never negative."""
    d = abs(zk - zc)
    if prm[P_SWEEP_ON] != 0.0:
        p0 = complex(prm[P_SWEEP_X0], prm[P_SWEEP_Y0])
        s = complex(prm[P_SWEEP_X1], prm[P_SWEEP_Y1]) - p0
        w = zk - p0
        l2 = s.real * s.real + s.imag * s.imag
        t = 0.0
        if l2 > 0.0:
            t = min(max((w.real * s.real + w.imag * s.imag) / l2, 0.0), 1.0)
        d = min(d, abs(w - t * s))
    return max(d / c - 0.5, 0.0)


@njit(cache=True, fastmath=False)
def _merge_old(z, gam, edge, core2, n, st, zc, rot, a, c, prm, zeta_c):
    """Spalart (1988) amalgamation of the oldest vortices; returns the new count.

    The oldest vortex at least ``near`` chords from the plate merges into the same-sign vortex
    (also beyond ``near``) among the next ``window`` that minimises
    |G_j G_k|/|G_j + G_k| |z_j - z_k| / ((D0 + d_j)^1.5 (D0 + d_k)^1.5) (d: distance from the plate,
    all in chords, G in U_ref c), if that is below V0. Above the hard count, with the hard rule
    HARD_OLDEST, the criterion is waived and an oldest vortex with no same-sign candidate merges with
    the nearest one of either sign (placed at the |G|-weighted centroid); with HARD_FARTHEST the
    criterion always holds and ``_merge_farthest`` brings the count down to the hard count, with
    HARD_SAME_SIGN the same with same-sign merges only while any is possible.
    Vortices of zero circulation are dropped. Circulation is conserved, and sum G z for same-sign
    merges; the change of the pair impulse is booked as artificial.

    With a swept segment (``Amalgamation.sweep``) the distances d and ``near`` count from the plate's
    stroke path as well (see ``_merge_dist``), no merged vortex is placed within ``near`` of it, and
    an oldest vortex without a partner is passed over for the next; with a strength cap
    (``Amalgamation.gamma_max``) no merge makes a vortex stronger than the cap (in U_ref c).
    """
    limit = int(prm[P_MERGE_LIMIT])
    hard = int(prm[P_MERGE_HARD])
    window = int(prm[P_MERGE_WINDOW])
    v0 = prm[P_MERGE_V0]
    d0 = prm[P_MERGE_D0]
    uref = prm[P_U_REF]
    rho = prm[P_RHO]
    near = prm[P_MERGE_NEAR]
    gmax = prm[P_MERGE_GMAX] * uref * c if prm[P_MERGE_GMAX] > 0.0 else math.inf  # 0: no cap
    # with a swept segment or a strength cap the search moves on past an oldest vortex that finds no
    # partner (a saturated one, say) to the next one; else it stops there (Spalart's oldest first)
    skip_on = prm[P_SWEEP_ON] != 0.0 or prm[P_MERGE_GMAX] > 0.0
    rule = int(prm[P_MERGE_HARD_RULE])
    grow = prm[P_MERGE_CORE] != 0.0
    start = 0
    merges = 0
    while n > limit and merges < 8:
        protect = n - 4  # the newest vortices of each edge are never merged
        # the oldest vortex at least `near` chords from the plate (never one still beside it)
        i = -1
        di = 0.0
        for k in range(start, protect if skip_on else min(protect, window)):
            dk = _merge_dist(z[k], zc, c, prm)
            if dk >= near:
                i = k
                di = dk
                break
        if i < 0:
            break
        if gam[i] == 0.0:
            # a vortex without circulation (shed while the plate was at rest) carries no impulse
            n = _drop(z, gam, edge, core2, n, i, st, zeta_c)
            merges += 1
            continue
        best = -1
        best_m = 1e300
        best_d = 1e300
        nearest = -1
        for k in range(i + 1, min(protect, i + 1 + window)):
            dk = _merge_dist(z[k], zc, c, prm)
            if dk < near:
                continue
            if abs(gam[i] + gam[k]) > gmax:
                continue  # the merged vortex would exceed the strength cap
            if skip_on and _merge_dist(_merged_position(z[i], gam[i], z[k], gam[k]), zc, c, prm) < near:
                continue  # never place the merged vortex inside the kept region (by the plate or its path)
            sep = abs(z[i] - z[k])
            if sep < best_d:
                best_d = sep
                nearest = k
            if gam[k] * gam[i] <= 0.0:
                continue
            gs = abs(gam[i] * gam[k]) / abs(gam[i] + gam[k]) / (uref * c)
            metric = gs * sep / c / ((d0 + di) ** 1.5 * (d0 + dk) ** 1.5)
            if metric < best_m:
                best_m = metric
                best = k
        if best < 0 and n > hard and nearest >= 0 and rule == HARD_OLDEST:
            # no same-sign partner within the window: above the hard cap the nearest one takes it
            # (circulation-weighted by magnitude, so the merged vortex stays between the two)
            best = nearest
        if best < 0 or (best_m > v0 and (n <= hard or rule != HARD_OLDEST)):
            if skip_on:
                start = i + 1
                continue
            break
        n = _merge_pair(z, gam, edge, core2, n, st, i, best, zc, rot, a, rho, zeta_c, grow)
        merges += 1
    if rule != HARD_OLDEST:
        n = _merge_farthest(z, gam, edge, core2, n, st, zc, rot, a, c, prm, zeta_c, hard, gmax,
                            rule == HARD_SAME_SIGN)
    return n


@njit(cache=True, fastmath=False)
def _merge_pair(z, gam, edge, core2, n, st, i, k, zc, rot, a, rho, zeta_c, grow):
    """Merge vortex i into vortex k (at ``_merged_position``), book the change of the pair impulse
    as artificial, drop i; returns the new count.

    grow: the merged vortex's own core (core2, m^2) becomes the spread of the two about the merged
    point, w_i s_i^2 + w_k s_k^2 + w_i w_k |z_i - z_k|^2 with the weights w = G / (G_i + G_k) (|G|
    for opposite signs): the circulation-weighted second moment of the vorticity it replaces, which
    a point merge would drop. A clump of many merged vortices then keeps the size of the patch it
    stands for instead of acting on its neighbours as a point of the shed vortices' core."""
    conj_rot = rot.conjugate()
    zi_h = (z[i] - zc) * conj_rot
    zk_h = (z[k] - zc) * conj_rot
    zi_c = zeta_c[i]
    zk_c = zeta_c[k]
    before = gam[i] * pair_impulse(zi_c, a) + gam[k] * pair_impulse(zk_c, a)
    before_pi = gam[i] * pair_angular(zi_c, zi_h, a) + gam[k] * pair_angular(zk_c, zk_h, a)
    g = gam[i] + gam[k]
    znew = _merged_position(z[i], gam[i], z[k], gam[k])
    if grow:
        wi, wk = abs(gam[i]), abs(gam[k])
        if wi + wk > 0.0:
            wi, wk = wi / (wi + wk), wk / (wi + wk)
            sep = z[i] - z[k]
            core2[k] = wi * core2[i] + wk * core2[k] + wi * wk * (sep.real * sep.real + sep.imag * sep.imag)
    zn_h = (znew - zc) * conj_rot
    zn_c = to_circle(zn_h, a)
    after = g * pair_impulse(zn_c, a)
    after_pi = g * pair_angular(zn_c, zn_h, a)
    jump = -1j * rho * rot * (after - before)
    st[S_ART_RE] += jump.real
    st[S_ART_IM] += jump.imag
    st[S_ART_PI] += rho * (after_pi - before_pi)
    z[k] = znew
    gam[k] = g
    zeta_c[k] = zn_c
    return _drop(z, gam, edge, core2, n, i, st, zeta_c)


@njit(cache=True, fastmath=False)
def _merge_farthest(z, gam, edge, core2, n, st, zc, rot, a, c, prm, zeta_c, hard, gmax, same_sign):
    """Above the hard count: the vortex farthest from the kept region (``_merge_dist``) merges with the
    nearest vortex beyond ``near`` that it may join: any of the opposite sign (at the |G|-weighted
    point: circulation is conserved, the pair's impulse is not, which is why it is done farthest from
    the plate, where a vortex's influence on it is least), one of the same sign only if the merged
    strength stays within the cap ``gmax`` (m^2/s; at the circulation centroid). Up to 8 merges a
    call. Returns the new count.

    same_sign (HARD_SAME_SIGN): each merge is first sought among same-sign pairs alone
    (``_same_sign_pair``), which conserve circulation and sum G z, so the wake's linear impulse (the
    hover jet's momentum) is kept; only when no same-sign merge is possible (all saturated at the
    cap) does a merge follow the rule above, counted in ``st[S_MERGE_FALLBACK]``."""
    near = prm[P_MERGE_NEAR]
    rho = prm[P_RHO]
    grow = prm[P_MERGE_CORE] != 0.0
    for _ in range(8):
        if n <= hard:
            break
        protect = n - 4  # the newest vortices of each edge are never merged
        if same_sign:
            i, best = _same_sign_pair(z, gam, protect, zc, c, prm, gmax)
            if i >= 0 and gam[i] == 0.0:
                n = _drop(z, gam, edge, core2, n, i, st, zeta_c)  # carries no impulse
                continue
            if best >= 0:
                n = _merge_pair(z, gam, edge, core2, n, st, i, best, zc, rot, a, rho, zeta_c, grow)
                continue
        i = -1
        di = -1.0
        for k in range(protect):
            dk = _merge_dist(z[k], zc, c, prm)
            if dk >= near and dk > di:
                i = k
                di = dk
        if i < 0:
            break
        if gam[i] == 0.0:
            if same_sign:
                st[S_MERGE_FALLBACK] += 1
            n = _drop(z, gam, edge, core2, n, i, st, zeta_c)  # carries no impulse
            continue
        best = _nearest_partner(z, gam, i, protect, zc, c, prm, gmax, False)
        if best < 0:
            break
        if same_sign:
            st[S_MERGE_FALLBACK] += 1
        n = _merge_pair(z, gam, edge, core2, n, st, i, best, zc, rot, a, rho, zeta_c, grow)
    return n


@njit(cache=True, fastmath=False)
def _same_sign_pair(z, gam, protect, zc, c, prm, gmax):
    """(i, k) for the same-sign rule: i the vortex farthest from the kept region (beyond ``near``, index
    below ``protect``) that has a same-sign partner under the cap ``gmax`` (m^2/s), or one of zero
    circulation (k = -1: to be dropped) if that is farther; k its nearest such partner whose merged
    vortex stays beyond ``near``; (-1, -1) when there is none, k = -1 when i's partners would all put
    the merged vortex inside the kept region."""
    near = prm[P_MERGE_NEAR]
    # the two weakest eligible |G| of each sign, so that a vortex knows in O(1) whether any
    # same-sign partner could join it under the cap
    w1p, w2p, w1n, w2n = math.inf, math.inf, math.inf, math.inf
    i1p, i1n = -1, -1
    for k in range(protect):
        if gam[k] == 0.0 or _merge_dist(z[k], zc, c, prm) < near:
            continue
        g = abs(gam[k])
        if gam[k] > 0.0:
            if g < w1p:
                w2p, w1p, i1p = w1p, g, k
            elif g < w2p:
                w2p = g
        elif g < w1n:
            w2n, w1n, i1n = w1n, g, k
        elif g < w2n:
            w2n = g
    i = -1
    di = -1.0
    for k in range(protect):
        dk = _merge_dist(z[k], zc, c, prm)
        if dk < near or dk <= di:
            continue
        if gam[k] == 0.0:
            i = k
            di = dk
            continue
        if gam[k] > 0.0:
            w = w2p if k == i1p else w1p
        else:
            w = w2n if k == i1n else w1n
        if w < math.inf and abs(gam[k]) + w <= gmax:  # (without a cap gmax is inf too)
            i = k
            di = dk
    best = -1
    if i >= 0 and gam[i] != 0.0:
        best = _nearest_partner(z, gam, i, protect, zc, c, prm, gmax, True)
    return i, best


@njit(cache=True, fastmath=False)
def _nearest_partner(z, gam, i, protect, zc, c, prm, gmax, same_only):
    """The vortex (index below ``protect``, beyond ``near``) nearest to vortex i that it may join: one
    of the same sign only while the merged strength stays within the cap ``gmax`` (m^2/s), one of the
    opposite sign (or none) unless ``same_only``, and only where the merged vortex
    (``_merged_position``) stays beyond ``near``; -1 if there is none."""
    near = prm[P_MERGE_NEAR]
    best = -1
    best_d = math.inf
    for k in range(protect):
        if k == i:
            continue
        same = gam[k] * gam[i] > 0.0
        if (same_only and not same) or (same and abs(gam[i] + gam[k]) > gmax):
            continue
        if _merge_dist(z[k], zc, c, prm) < near:
            continue
        sep = abs(z[i] - z[k])
        if sep < best_d and _merge_dist(_merged_position(z[i], gam[i], z[k], gam[k]), zc, c, prm) >= near:
            best_d = sep
            best = k
    return best

#: no vortex comes closer to the circle than this (radius / a): the nascent vortices' floor
NASCENT_MIN_RADIUS = 1.01


@njit(cache=True, fastmath=False)
def _guard(z, gam, n, st, zc, rot, a, rho, guard, skip_te, skip_le, zeta_c):
    """Push vortices that came within (1 + guard) a of the circle back out; book the impulse change.

    The newest vortex of each sheet (skip_te, skip_le) only needs to stay off the plate: it is pushed
    out to the nascent vortices' floor, NASCENT_MIN_RADIUS a, if it came closer. (Exempting it
    altogether let a sheet vortex that one step carried onto the plate surface -- |zeta| - a ~ 1e-6 a
    after the crossing reflection -- reach the next convection, where its image sent it off at
    800-6000 U_max: the runaway that ended the diverged 20-cycle hover runs.)"""
    conj_rot = rot.conjugate()
    rmin_all = max(1.0 + guard, NASCENT_MIN_RADIUS) * a
    # |zeta| < rmin implies |zh| <= rmin + a^2 / rmin (|zeta| + a^2/|zeta| grows for |zeta| > a): skip the rest
    far2 = (rmin_all + a * a / rmin_all) ** 2
    for k in range(n):
        d = z[k] - zc
        if d.real * d.real + d.imag * d.imag > far2:
            continue
        rmin = NASCENT_MIN_RADIUS * a if (k == skip_te or k == skip_le) else rmin_all
        zh = d * conj_rot
        zeta = zeta_c[k]
        r = abs(zeta)
        if r < rmin:
            zeta_new = zeta * (rmin / max(r, 1e-300))
            zh_new = from_circle(zeta_new, a)
            jump = -1j * rho * rot * gam[k] * (pair_impulse(zeta_new, a) - pair_impulse(zeta, a))
            st[S_ART_RE] += jump.real
            st[S_ART_IM] += jump.imag
            st[S_ART_PI] += rho * gam[k] * (pair_angular(zeta_new, zh_new, a) - pair_angular(zeta, zh, a))
            z[k] = zc + rot * zh_new
            zeta_c[k] = to_circle((z[k] - zc) * conj_rot, a)
            st[S_GUARDED] += 1


@njit(cache=True, fastmath=False)
def _edge_residuals(z, gam, n, zc, conj_rot, a, vn, om, zeta_c):
    """(R_TE, R_LE): W'(edge)/i from the plate motion and the existing vortices (aero.md 1.3)."""
    r_te = 2.0 * (vn + om * a)
    r_le = 2.0 * (vn - om * a)
    for k in range(n):
        ate, ale = kutta_coefficients(zeta_c[k], a)
        r_te += ate * gam[k]
        r_le += ale * gam[k]
    return r_te, r_le


@njit(cache=True, fastmath=False)
def _capture(z, gam, n, st, zc, rot, a, rho, z_edge, p_new, skip, taken, zeta_c):
    """Move every free vortex closer to an edge than that edge's nascent vortex onto the nascent
    position (flagged in ``taken``; its circulation joins the nascent vortex after the solve).

    A vortex at distance d from an edge induces an edge velocity ~ 1/sqrt(d); one that wake capture
    brings closer than the nascent vortex would demand a larger, opposite nascent vortex -- the force
    spikes of the 2-D hover. Circulation is conserved; the impulse change is booked as artificial.
    Returns how many vortices were captured.
    """
    radius = abs(p_new - z_edge)
    conj_rot = rot.conjugate()
    count = 0
    for k in range(n):
        if k == skip or taken[k] != 0 or abs(z[k] - z_edge) >= radius:
            continue
        h0 = (z[k] - zc) * conj_rot
        h1 = (p_new - zc) * conj_rot
        z0 = zeta_c[k]
        z1 = to_circle(h1, a)
        jump = -1j * rho * rot * gam[k] * (pair_impulse(z1, a) - pair_impulse(z0, a))
        st[S_ART_RE] += jump.real
        st[S_ART_IM] += jump.imag
        st[S_ART_PI] += rho * gam[k] * (pair_angular(z1, h1, a) - pair_angular(z0, h0, a))
        z[k] = p_new
        zeta_c[k] = z1
        taken[k] = 1
        count += 1
    st[S_CAPTURED] += count
    return count


@njit(cache=True, fastmath=False)
def _nascent_in_cone(zeta, edge_x, a, max_angle):
    """Circle-plane nascent position turned into the cone of half-angle ``max_angle`` (rad) about the
    outward normal at the edge (edge_x = +a trailing, -a leading), at the same distance from the edge,
    and kept off the circle. The Kutta influence of a vortex near an edge falls as cos(angle): a
    nascent vortex wrapped along the plate surface needs a huge strength to satisfy its edge."""
    sgn = 1.0 if edge_x > 0.0 else -1.0
    w = (zeta - edge_x) * sgn
    ang = math.atan2(w.imag, w.real)
    if abs(ang) > max_angle:
        ang = max_angle if ang > 0.0 else -max_angle
        w = abs(w) * complex(math.cos(ang), math.sin(ang))
        zeta = edge_x + sgn * w
    if abs(zeta) < NASCENT_MIN_RADIUS * a:
        zeta *= NASCENT_MIN_RADIUS * a / abs(zeta)
    return zeta


@njit(cache=True, fastmath=False)
def _shed(z, gam, edge, core2, n, st, prm, zc, th, zcd, thd, dt, out_row, taken, zeta_c):
    """Place and solve the nascent vortices at the current plate state; returns the new count (or -1).

    With trailing-edge shedding off (pure potential flow, no wake) nothing is shed at all.
    taken: int scratch (>= n), zero on entry and on exit.
    """
    c = prm[P_CHORD]
    a = 0.25 * c
    rho = prm[P_RHO]
    rot = cmath.exp(1j * th)
    conj_rot = rot.conjugate()
    vb = zcd * conj_rot
    vn = vb.imag
    om = thd
    mode = int(prm[P_LEV_MODE])
    uref = prm[P_U_REF]
    capture = prm[P_CAPTURE] != 0.0
    if prm[P_TE_SHED] == 0.0:
        r_te, r_le = _edge_residuals(z, gam, n, zc, conj_rot, a, vn, om, zeta_c)
        out_row[O_LESP] = -r_le / (4.0 * uref)
        return n
    # nascent positions: a third of the way from the edge to the previous vortex of that edge
    z_te = zc + rot * (0.5 * c)
    z_le = zc - rot * (0.5 * c)
    v_te = zcd + 1j * om * rot * (0.5 * c)
    v_le = zcd - 1j * om * rot * (0.5 * c)
    last_te = int(st[S_LAST_TE])
    last_le = int(st[S_LAST_LE])
    # a sheet whose last vortex was carried far from its edge (or catapulted) restarts: placing the
    # nascent vortex a third of the way to it would shed it far from the edge. (A sheet whose last
    # vortex lies ahead of its moving edge is continued: at a translating leading edge the sheet leaves
    # forward of the edge, and restarting it there every few steps made the shedding rate oscillate at
    # steps below 0.01 c/U.)
    d_max_te = max(3.0 * abs(v_te) * dt, 0.05 * c)
    d_max_le = max(3.0 * abs(v_le) * dt, 0.05 * c)
    if last_te >= 0 and abs(z[last_te] - z_te) > d_max_te:
        last_te = -1
        st[S_RESTART_TE] += 1
    if last_le >= 0 and abs(z[last_le] - z_le) > d_max_le:
        last_le = -1
        st[S_RESTART_LE] += 1
    if last_te >= 0:
        p_te = z_te + (z[last_te] - z_te) / 3.0
    else:
        step = 0.5 * dt * abs(v_te)
        if step > 0.01 * c:
            p_te = z_te - 0.5 * dt * v_te
        else:
            p_te = z_te + rot * (0.01 * c)
    zeta_te = _nascent_in_cone(to_circle((p_te - zc) * conj_rot, a), a, a, prm[P_NASCENT_ANGLE])
    p_te = zc + rot * from_circle(zeta_te, a)
    captured = 0
    if capture:
        captured += _capture(z, gam, n, st, zc, rot, a, rho, z_te, p_te, last_te, taken, zeta_c)
    r_te, r_le = _edge_residuals(z, gam, n, zc, conj_rot, a, vn, om, zeta_c)
    ate_t, ale_t = kutta_coefficients(zeta_te, a)
    g_te = -r_te / ate_t
    lesp = -(r_le + ale_t * g_te) / (4.0 * uref)
    shed_le = mode == LEV_ALWAYS or (mode == LEV_LESP and abs(lesp) > prm[P_LESP_CRIT])
    g_le = 0.0
    p_le = z_le
    if shed_le:
        if last_le >= 0:
            p_le = z_le + (z[last_le] - z_le) / 3.0
        else:
            s = 1.0 if lesp >= 0.0 else -1.0
            eps = max(0.5 * dt * abs(v_le), 0.01 * c)
            p_le = z_le + rot * eps * (1.0 + 1j * s) / math.sqrt(2.0)
        zeta_le = _nascent_in_cone(to_circle((p_le - zc) * conj_rot, a), -a, a, prm[P_NASCENT_ANGLE])
        p_le = zc + rot * from_circle(zeta_le, a)
        if capture:
            before = captured
            captured += _capture(z, gam, n, st, zc, rot, a, rho, z_le, p_le, last_le, taken, zeta_c)
            if captured != before:
                r_te, r_le = _edge_residuals(z, gam, n, zc, conj_rot, a, vn, om, zeta_c)
        ate_l, ale_l = kutta_coefficients(zeta_le, a)
        target = 0.0
        if mode == LEV_LESP:
            target = -4.0 * uref * prm[P_LESP_CRIT] * (1.0 if lesp >= 0.0 else -1.0)
        # [ale_l ale_t] [g_le]   [target - r_le]
        # [ate_l ate_t] [g_te] = [       - r_te]
        det = ale_l * ate_t - ale_t * ate_l
        if abs(det) < 1e-14 * (abs(ale_l * ate_t) + abs(ale_t * ate_l)):
            out_row[O_ERR] = ERR_SINGULAR
            return -1
        b1 = target - r_le
        b2 = -r_te
        g_le = (b1 * ate_t - ale_t * b2) / det
        g_te = (ale_l * b2 - ate_l * b1) / det
        lesp = -(r_le + ale_t * g_te + ale_l * g_le) / (4.0 * uref)
    out_row[O_GAM_TE] += g_te
    out_row[O_GAM_LE] += g_le
    # captured vortices join the nascent vortex at their (new) position
    if captured:
        k = n - 1
        while k >= 0:
            if taken[k] != 0:
                taken[k] = 0
                if z[k] == p_te:
                    g_te += gam[k]
                else:
                    g_le += gam[k]
                n = _drop(z, gam, edge, core2, n, k, st, zeta_c)
                if last_te > k:
                    last_te -= 1
                if last_le > k:
                    last_le -= 1
            k -= 1
    z[n] = p_te
    zeta_c[n] = to_circle((p_te - zc) * conj_rot, a)
    gam[n] = g_te
    edge[n] = 0
    core2[n] = 0.0
    st[S_LAST_TE] = n
    n += 1
    if shed_le:
        z[n] = p_le
        zeta_c[n] = to_circle((p_le - zc) * conj_rot, a)
        gam[n] = g_le
        edge[n] = 1
        core2[n] = 0.0
        st[S_LAST_LE] = n
        n += 1
    else:
        st[S_LAST_LE] = -1  # the leading-edge sheet stops; a new one starts when shedding resumes
    out_row[O_LESP] = lesp
    return n


@njit(cache=True, fastmath=False)
def _decay(z, gam, edge, core2, n, st, zc, rot, a, c, rho, factor, drop, near, zeta_c):
    """Quasi-3-D wake decay: every free vortex at least ``near`` chords from the plate (and not the
    newest of its sheet) loses strength by ``factor``
    (its vorticity leaves the strip's plane through the 3-D wake); vortices weaker than ``drop`` are
    removed. The circle-theorem images follow, so Kelvin's theorem still holds; the impulse change is
    booked as artificial (the vorticity still exists in 3-D). Returns (n, impulse jump, angular)."""
    conj_rot = rot.conjugate()
    jump = 0.0 + 0.0j
    jump_pi = 0.0
    last_te = int(st[S_LAST_TE])
    last_le = int(st[S_LAST_LE])
    k = n - 1
    while k >= 0:
        if k != last_te and k != last_le and abs(z[k] - zc) / c - 0.5 >= near:
            zh = (z[k] - zc) * conj_rot
            zeta = zeta_c[k]
            g_new = gam[k] * factor
            dg = g_new - gam[k]
            if abs(g_new) < drop:
                dg = -gam[k]
            jump += -1j * rho * rot * dg * pair_impulse(zeta, a)
            jump_pi += rho * dg * pair_angular(zeta, zh, a)
            if abs(g_new) < drop:
                n = _drop(z, gam, edge, core2, n, k, st, zeta_c)
                if last_te > k:
                    last_te -= 1
                if last_le > k:
                    last_le -= 1
            else:
                gam[k] = g_new
        k -= 1
    return n, jump, jump_pi


@njit(cache=True, fastmath=False)
def _crossing_reflect(z_old, z, gam, n, zc0, rot0, zc1, rot1, c, a, rho, st):
    """A vortex whose step crossed the plate goes back to the side it came from (mirrored in the
    chord line); returns the artificial (impulse, angular impulse) change of the moves."""
    half = 0.5 * c
    jump = 0.0 + 0.0j
    jump_pi = 0.0
    for k in range(n):
        h0 = (z_old[k] - zc0) * rot0.conjugate()
        h1 = (z[k] - zc1) * rot1.conjugate()
        if h0.imag * h1.imag < 0.0:
            t = h0.imag / (h0.imag - h1.imag)
            xc = h0.real + t * (h1.real - h0.real)
            if -half <= xc <= half:
                h_new = complex(h1.real, -h1.imag)
                za = to_circle(h1, a)
                zb = to_circle(h_new, a)
                jump += -1j * rho * rot1 * gam[k] * (pair_impulse(zb, a) - pair_impulse(za, a))
                jump_pi += rho * gam[k] * (pair_angular(zb, h_new, a) - pair_angular(za, h1, a))
                z[k] = zc1 + rot1 * h_new
                st[S_GUARDED] += 1
    return jump, jump_pi


@njit(cache=True, fastmath=False)
def _plate_at(kin0, kin1, f):
    """Plate state a fraction f of the way from kin0 to kin1 (linear): zc, th, zcd, thd, rot."""
    zc = complex(kin0[0] + f * (kin1[0] - kin0[0]), kin0[1] + f * (kin1[1] - kin0[1]))
    th = kin0[2] + f * (kin1[2] - kin0[2])
    zcd = complex(kin0[3] + f * (kin1[3] - kin0[3]), kin0[4] + f * (kin1[4] - kin0[4]))
    thd = kin0[5] + f * (kin1[5] - kin0[5])
    return zc, th, zcd, thd, cmath.exp(1j * th)


@njit(cache=True, fastmath=False)
def _shed_at(prm, st, z, gam, edge, core2, n, zc, th, zcd, thd, rot, h, out_row, taken, zeta_c):
    """Guard, shed and merge at one plate state; returns (n, P_circ, P_nc, Pi_circ, Pi_nc, artificial
    impulse, artificial angular impulse), n < 0 on failure. zeta_c: the circle-plane cache, valid
    for this plate state on entry and kept so on exit."""
    c = prm[P_CHORD]
    a = 0.25 * c
    rho = prm[P_RHO]
    st[S_ART_RE] = 0.0
    st[S_ART_IM] = 0.0
    st[S_ART_PI] = 0.0
    _guard(z, gam, n, st, zc, rot, a, rho, prm[P_GUARD], int(st[S_LAST_TE]), int(st[S_LAST_LE]), zeta_c)
    n = _shed(z, gam, edge, core2, n, st, prm, zc, th, zcd, thd, h, out_row, taken, zeta_c)
    if n < 0:
        return n, 0j, 0j, 0.0, 0.0, 0j, 0.0
    if n > int(prm[P_MERGE_LIMIT]):
        n_before = n
        n = _merge_old(z, gam, edge, core2, n, st, zc, rot, a, c, prm, zeta_c)
        if n != n_before:  # a merged vortex may sit at a centroid close to the plate
            _guard(z, gam, n, st, zc, rot, a, rho, prm[P_GUARD], int(st[S_LAST_TE]), int(st[S_LAST_LE]), zeta_c)
    vb = zcd * rot.conjugate()
    pc, pnc, pic, pinc = impulses(z, gam, n, zc, rot, a, rho, vb.imag, thd, c, zeta_c)
    return n, pc, pnc, pic, pinc, complex(st[S_ART_RE], st[S_ART_IM]), st[S_ART_PI]


@njit(cache=True, fastmath=False)
def _store_impulse(st, pc, pnc, pic, pinc, n):
    """Keep the impulse of the latest shedding (the next step's force differences it) and the count."""
    st[S_P_CIRC_RE] = pc.real
    st[S_P_CIRC_IM] = pc.imag
    st[S_P_NC_RE] = pnc.real
    st[S_P_NC_IM] = pnc.imag
    st[S_PI_CIRC] = pic
    st[S_PI_NC] = pinc
    st[S_N] = n


@njit(cache=True, fastmath=False)
def section_start(prm, st, z, gam, edge, core2, kin0, dt, taken, out_row):
    """Fluid at rest, plate at kin0: shed the first vortices (Kutta at t0) and record the impulse.

    The impulse jump from rest (the delta-function force of an impulsive start) is not reported."""
    for k in range(N_OUT):
        out_row[k] = 0.0
    zc, th, zcd, thd, rot = _plate_at(kin0, kin0, 0.0)
    zeta_c = np.empty(4, dtype=np.complex128)  # no vortices yet: room for the first nascent pair
    n, pc, pnc, pic, pinc, art, art_pi = _shed_at(prm, st, z, gam, edge, core2, 0, zc, th, zcd, thd, rot, dt,
                                                  out_row, taken, zeta_c)
    if n < 0:
        return
    _store_impulse(st, pc, pnc, pic, pinc, n)


def _section_step(prm, st, z, gam, edge, core2, kin0, kin1, dt, work, rbuf, taken, out_row):
    """Advance one section by one step of dt from plate state kin0 (at t) to kin1 (at t + dt).

    kin = [Re zc, Im zc, th, Re zcdot, Im zcdot, thdot] (m, rad, m/s, rad/s). Sub-steps: the plate's
    states are interpolated linearly; their number keeps every edge's travel per sub-step below
    ``sub_tol`` chords (at most ``sub_max``). Each sub-step convects all free vortices with the plate
    state at its start (forward Euler, or Heun's RK2 with the end state too), then sheds at the
    edges with the Kutta conditions at its end state and books the fluid impulse there, so the
    reported force is -(P(t + dt) - P(t) - artificial jumps) / dt at t + dt/2. Writes forces
    (inertial, per unit span), moments about mid-chord (CCW), bound circulation, LESP and
    diagnostics into out_row. work: complex scratch (5, capacity); rbuf: float scratch (9, 2 capacity).
    """
    vel, z_old, vel2, zeta_s, img_s = work[0], work[1], work[2], work[3], work[4]
    for k in range(N_OUT):
        out_row[k] = 0.0
    c = prm[P_CHORD]
    a = 0.25 * c
    rho = prm[P_RHO]
    delta = prm[P_CORE] * c
    eps_z = prm[P_EPS_Z]
    vmax = prm[P_VMAX]
    n = int(st[S_N])
    cap = z.shape[0]
    vmax_edge = 0.0
    for kin in (kin0, kin1):
        vmax_edge = max(vmax_edge, abs(complex(kin[3], kin[4])) + abs(kin[5]) * 0.5 * c)
    m = 1
    if vmax_edge * dt > prm[P_SUB_TOL] * c:
        m = int(math.ceil(vmax_edge * dt / (prm[P_SUB_TOL] * c)))
    m = min(max(m, 1), int(prm[P_SUB_MAX]))
    h = dt / m
    rk2 = int(prm[P_SCHEME]) == SCHEME_RK2
    # forward Euler grows every vortex orbit by |1 + i omega h| per step: a spreading of rolled-up
    # vortices at the rate omega^2 h / 2 that sets the seed model's behaviour (and makes it depend on
    # the step). Steps finer than the lag tau keep that spreading at its value for a step of tau
    # (the modified equation of Euler), so the results converge in the step.
    lag = prm[P_LAG]
    lagged = uses_lag(prm, dt)
    p_c0 = complex(st[S_P_CIRC_RE], st[S_P_CIRC_IM])
    p_nc0 = complex(st[S_P_NC_RE], st[S_P_NC_IM])
    pc, pnc, pic, pinc = p_c0, p_nc0, st[S_PI_CIRC], st[S_PI_NC]
    art = 0.0 + 0.0j
    m_c = 0.0
    m_nc = 0.0
    for sub in range(m):
        zc, th, zcd, thd, rot = _plate_at(kin0, kin1, sub / m)
        zc1, th1, zcd1, thd1, rot1 = _plate_at(kin0, kin1, (sub + 1.0) / m)
        if n + 2 > cap:
            out_row[O_ERR] = ERR_CAPACITY
            st[S_N] = n
            return
        # convect from the start to the end of the sub-step
        for k in range(n):
            z_old[k] = z[k]
        vb = zcd * rot.conjugate()
        # after the first sub-step zeta_s holds the circle-plane points at this state (the last one's end)
        velocities(z, gam, core2, n, zc, rot, a, vb.imag, thd, delta, eps_z, prm[P_WALL_CORE], vel, zeta_s, img_s,
                   rbuf, sub > 0)
        if rk2 or lagged:
            for k in range(n):
                z[k] = z_old[k] + h * vel[k]
            vb1 = zcd1 * rot1.conjugate()
            velocities(z, gam, core2, n, zc1, rot1, a, vb1.imag, thd1, delta, eps_z, prm[P_WALL_CORE], vel2, zeta_s,
                       img_s, rbuf, False)
            if lagged:
                # z += h (u - (tau/2) Du/Dt), Du/Dt = (u1 - u0) / h: Heun's weights shifted by tau / 2h;
                # at h = tau the weights are 1, 0 (forward Euler), as tau -> 0 they are Heun's. The
                # local error against that flow is O(tau h^2), so it converges at first order in h
                # with a constant proportional to tau
                w1 = 0.5 - 0.5 * lag / h
                for k in range(n):
                    vel[k] = (1.0 - w1) * vel[k] + w1 * vel2[k]
            else:
                for k in range(n):
                    vel[k] = 0.5 * (vel[k] + vel2[k])
        for k in range(n):
            z[k] = z_old[k] + h * vel[k]
            sp = abs(vel[k])
            if not (sp == sp) or not (z[k].real == z[k].real):
                out_row[O_ERR] = ERR_NONFINITE
                st[S_N] = n
                return
            if sp > vmax:
                out_row[O_ERR] = ERR_RUNAWAY
                st[S_N] = n
                return
        # a vortex that jumped across the plate goes back to its side (artificial impulse change)
        jump, jump_pi = _crossing_reflect(z_old, z, gam, n, zc, rot, zc1, rot1, c, a, rho, st)
        _map_all(z, n, zc1, rot1, a, zeta_s)
        if prm[P_DECAY] > 0.0:
            n, dj, djp = _decay(z, gam, edge, core2, n, st, zc1, rot1, a, c, rho, math.exp(-h / prm[P_DECAY]),
                                prm[P_DROP] * prm[P_U_REF] * c, prm[P_MERGE_NEAR], zeta_s)
            jump += dj
            jump_pi += djp
        # shed at the end state; book the impulse there
        n, pc1, pnc1, pic1, pinc1, art1, art_pi1 = _shed_at(prm, st, z, gam, edge, core2, n, zc1, th1, zcd1, thd1,
                                                             rot1, h, out_row, taken, zeta_s)
        if n < 0:
            st[S_N] = int(st[S_N])
            return
        art += jump + art1
        zcd_mid = 0.5 * (zcd + zcd1)
        # moment about the moving mid-chord: -dPi/dt - Im(conj(zcdot) P) (aero.md 1.6)
        m_c += -(pic1 - pic - jump_pi - art_pi1) - h * (zcd_mid.conjugate() * 0.5 * (pc1 + pc)).imag
        m_nc += -(pinc1 - pinc) - h * (zcd_mid.conjugate() * 0.5 * (pnc1 + pnc)).imag
        pc, pnc, pic, pinc = pc1, pnc1, pic1, pinc1
    f_c = -(pc - p_c0 - art) / dt
    f_nc = -(pnc - p_nc0) / dt
    out_row[O_FX_C] = f_c.real
    out_row[O_FY_C] = f_c.imag
    out_row[O_FX_NC] = f_nc.real
    out_row[O_FY_NC] = f_nc.imag
    out_row[O_M_C] = m_c / dt
    out_row[O_M_NC] = m_nc / dt
    gb = 0.0
    for k in range(n):
        gb -= gam[k]
    out_row[O_GAMMA_B] = gb
    out_row[O_N] = n
    out_row[O_SUB] = m
    _store_impulse(st, pc, pnc, pic, pinc, n)
    st[S_STEPS] += 1
    if not (math.isfinite(f_c.real) and math.isfinite(f_c.imag) and math.isfinite(m_c)):
        out_row[O_ERR] = ERR_NONFINITE


#: one section step; ``section_step_serial`` for callers that are parallel over sections
section_step = njit(cache=True, fastmath=False)(_variant(_section_step, "section_step", velocities=induced_velocities))
section_step_serial = njit(cache=True, fastmath=False)(
    _variant(_section_step, "section_step_serial", velocities=induced_velocities_serial))


@njit(cache=True, fastmath=False)
def field_velocity(points, z, gam, n, zc, th, zcd, thd, c, out):
    """Absolute inertial velocity (complex) at field points (off the plate), point vortices unsmoothed."""
    a = 0.25 * c
    rot = cmath.exp(1j * th)
    conj_rot = rot.conjugate()
    vn = (zcd * conj_rot).imag
    a2 = a * a
    for p in range(points.shape[0]):
        zeta = to_circle((points[p] - zc) * conj_rot, a)
        w = 2j * a2 * vn / (zeta * zeta) + 2j * thd * a2 * a2 / (zeta * zeta * zeta)
        for k in range(n):
            zk = to_circle((z[k] - zc) * conj_rot, a)
            w += gam[k] / (TWO_PI * 1j) * (1.0 / (zeta - zk) - 1.0 / (zeta - a2 / zk.conjugate()))
        ub = w / (1.0 - a2 / (zeta * zeta))
        out[p] = rot * ub.conjugate()
