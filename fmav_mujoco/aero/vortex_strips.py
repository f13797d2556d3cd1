"""The quasi-3-D point-vortex tier: radial-chord strips of Ansari sections in the loop (DESIGN 6.2, seed 3.1).

Every strip of every wing is a 2-D flat-plate section (:mod:`fmav_mujoco.aero.vortex_kernels`) in its
radial cross-plane. Its plate kinematics come from the MuJoCo state of the wing body at the strip's
mid-chord point, so stroke, deviation, pitch, the body's translation and rotation and the wind all
enter; the spanwise velocity component is not modelled (2-D strips; no spanwise flow, no tip vortex,
no downwash from the other strips).

Section plane (per strip, "unwrapped"): plate axes x_sec from the leading to the trailing edge
(3-D: minus the wing's y axis, twisted by the elastic twist), y_sec the plate normal (3-D: the wing's
z axis); a counter-clockwise section rotation is a rotation about minus the wing's span axis, so the
section pitch rate is ``-omega . x_wing``. The plate's inertial-plane state is integrated from these
rates (trapezoidal rule), which is exact for what the flow sees: the plate-relative velocity of the
fluid. Mapping a vortex back to 3-D uses its plate-relative position: the point at the strip's radius
offset along the current chord and normal, i.e. the wake lies in the plane tangent to the stroke at
the strip (the seed's Figure 3 unwrapping).

Multirate: the sections advance every ``update_every`` physics steps (default: as many as keep at
least ``min_steps_per_wingbeat`` = 100 section steps per wingbeat, DESIGN 5), and their circulatory
loads are held in between; the non-circulatory (added-mass) part is evaluated every physics step.
The circulatory loads handed to MuJoCo are the running median of the last three section steps, which
removes the one-step spikes of vortices passing an edge (see :func:`_hold_section_loads`). They are
held in the section's own (inertial, unwrapped) plane and turned into the plate axes of each physics
step with the section angle integrated from that step's pitch rate, so a held force keeps its
direction while the wing pitches under it. (Held in plate axes, it turned with the wing: at stroke
reversal the Robofly wing pitches by up to 0.15 rad between two section steps at 100 per wingbeat,
and the mean lift then moved +3.7 % / -6.0 % from 100 to 200 section steps per wingbeat with
advanced / delayed rotation.)

Coupling (DESIGN 5): with ``coupling="prescribed"`` (default) the sections are driven by the wing
motion the servos are commanded to follow -- the base body's actual motion plus the *reference*
joint rates -- and the non-circulatory (added-mass) loads come from the reference accelerations and
the body's acceleration of the previous step, in plate axes ``F_t = m_a thdot v_n``,
``F_n = -m_a vdot_n``, ``M = -I_a thddot - m_a v_n v_t`` (m_a = rho pi c^2/4, I_a = rho pi c^4/128 per
unit span, about mid-chord: the impulse method's added-mass terms). The fluid loads then never feed
the wing's own velocity or acceleration error back; the servo tracking error is the price (the
Robofly in oil: up to 0.045 rad in pitch). ``coupling="explicit"`` drives the sections with the wing
body's own MuJoCo velocity and hands the sections' own added-mass impulse rate over (the naive
scheme: the actual acceleration, one step late), which is unstable when the fluid's added mass
exceeds the wing's (the Robofly in oil); it exists to show that.

Loads go to the same per-strip and per-wing arrays as the quasi-steady tier (N, N m about the
hinge, world and wing frames); each strip's force acts at its mid-chord point together with the
section's pitching moment about the span.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import vortex_kernels as vk
from .quasi_steady import (G_CHORD, G_MID, G_WIDTH, S_ALPHA, S_FORCE_WING, S_FORCE_WORLD, S_MOMENT_WORLD,
                           S_POINT_WORLD, S_SPEED, finish_wing, strip_geometry, wing_accelerations)
from .vortex2d import PRECISIONS, Amalgamation, VortexSection
from .. import _numba_cache
from . import quasi_steady as _qs

_numba_cache.invalidate_stale_cache(__file__, (vk.__file__, _qs.__file__))

__all__ = ["VortexAero", "vortex_strip_step", "wake_points_world"]

# columns of the per-section plate-axes scratch: velocity and rates at the current physics step
K_VT, K_VN, K_THD, K_DVN, K_THDD = 0, 1, 2, 3, 4
N_KIN = 5
COUPLING = {"prescribed": 0, "explicit": 1}


@njit(cache=True, fastmath=False)
def _plate_kinematics(xpos, xmat, cvel, xaxis, subtree_com, wing_body, base_body, root_body, jnt, qd_ref, prescribed,
                      wind, geom, acc, flex, out):
    """Plate-axes kinematics of every strip's mid-chord point (out[w*n + i, K_*]).

    v_t (along the chord, leading to trailing edge) and v_n (along the wing normal): the plate's
    velocity relative to the air, m/s; section pitch rate thdot = -(omega . x_wing + twist rate),
    rad/s; the normal acceleration vdot_n from the wing accelerations ``acc`` (world, see
    :func:`~fmav_mujoco.aero.quasi_steady.wing_accelerations`) and thddot.

    prescribed: the wing's angular velocity is the base body's plus the joint axes times the
    *reference* joint rates qd_ref (n_wings, 3), and its points move rigidly with the base at the
    hinge; so the loads do not feed the wing's own velocity error back (DESIGN 5). Otherwise the
    wing body's MuJoCo velocity (cvel) is used.
    """
    com = subtree_com[root_body]
    n = geom.shape[1]
    cb = cvel[base_body]
    for w in range(wing_body.shape[0]):
        b = wing_body[w]
        R = xmat[b]
        ox, oy, oz = xpos[b, 0], xpos[b, 1], xpos[b, 2]
        cv = cvel[b]
        wx, wy, wz = cv[0], cv[1], cv[2]
        # linear velocity of the com-frame reference point (MuJoCo's cvel convention)
        lx, ly, lz = cv[3], cv[4], cv[5]
        if prescribed:
            wx, wy, wz = cb[0], cb[1], cb[2]
            for j in range(3):
                a = jnt[w, j]
                wx += xaxis[a, 0] * qd_ref[w, j]
                wy += xaxis[a, 1] * qd_ref[w, j]
                wz += xaxis[a, 2] * qd_ref[w, j]
            # hinge velocity from the base's rigid motion, then re-expressed at the com point
            hx0, hy0, hz0 = ox - com[0], oy - com[1], oz - com[2]
            vhx = cb[3] + cb[1] * hz0 - cb[2] * hy0
            vhy = cb[4] + cb[2] * hx0 - cb[0] * hz0
            vhz = cb[5] + cb[0] * hy0 - cb[1] * hx0
            lx = vhx - (wy * hz0 - wz * hy0)
            ly = vhy - (wz * hx0 - wx * hz0)
            lz = vhz - (wx * hy0 - wy * hx0)
        om_x = R[0] * wx + R[3] * wy + R[6] * wz
        al = acc[w]
        alpha_x = R[0] * al[0] + R[3] * al[1] + R[6] * al[2]
        for i in range(n):
            g = geom[w, i]
            mx, my, mz = g[G_MID], g[G_MID + 1], g[G_MID + 2]
            qx = ox + R[0] * mx + R[1] * my + R[2] * mz
            qy = oy + R[3] * mx + R[4] * my + R[5] * mz
            qz = oz + R[6] * mx + R[7] * my + R[8] * mz
            rx, ry, rz = qx - com[0], qy - com[1], qz - com[2]
            vx = lx + wy * rz - wz * ry - wind[0]
            vy = ly + wz * rx - wx * rz - wind[1]
            vz = lz + wx * ry - wy * rx - wind[2]
            tw, wd, twd = flex[w, i, 0], flex[w, i, 1], flex[w, i, 2]
            ct, st_ = math.cos(tw), math.sin(tw)
            uy0 = R[1] * vx + R[4] * vy + R[7] * vz
            uz0 = R[2] * vx + R[5] * vy + R[8] * vz + wd
            # normal acceleration of the mid-chord point: a . n + v . (omega x n)
            hx, hy, hz = qx - ox, qy - oy, qz - oz
            ux = wy * hz - wz * hy
            uy = wz * hx - wx * hz
            uz = wx * hy - wy * hx
            ax = al[3] + al[1] * hz - al[2] * hy + wy * uz - wz * uy
            ay = al[4] + al[2] * hx - al[0] * hz + wz * ux - wx * uz
            az = al[5] + al[0] * hy - al[1] * hx + wx * uy - wy * ux
            nx, ny, nz = R[2], R[5], R[8]
            onx = wy * nz - wz * ny
            ony = wz * nx - wx * nz
            onz = wx * ny - wy * nx
            k = out[w * n + i]
            k[K_VT] = -(ct * uy0 + st_ * uz0)
            k[K_VN] = -st_ * uy0 + ct * uz0
            k[K_THD] = -(om_x + twd)
            k[K_DVN] = ax * nx + ay * ny + az * nz + vx * onx + vy * ony + vz * onz
            k[K_THDD] = -alpha_x


@njit(cache=True, fastmath=False)
def _advance_plate(pk, kin0, kin1, dt, started):
    """New inertial-plane plate states kin1 (vortex_kernels layout) from the plate-axes rates pk,
    integrated from kin0 with the trapezoidal rule (or set from rest at the first step)."""
    for s in range(pk.shape[0]):
        vt, vn, thd = pk[s, K_VT], pk[s, K_VN], pk[s, K_THD]
        if started:
            th = kin0[s, 2] + 0.5 * dt * (kin0[s, 5] + thd)
        else:
            th = 0.0
        c, sn = math.cos(th), math.sin(th)
        zx = c * vt - sn * vn
        zy = sn * vt + c * vn
        if started:
            kin1[s, 0] = kin0[s, 0] + 0.5 * dt * (kin0[s, 3] + zx)
            kin1[s, 1] = kin0[s, 1] + 0.5 * dt * (kin0[s, 4] + zy)
        else:
            kin1[s, 0] = 0.0
            kin1[s, 1] = 0.0
        kin1[s, 2] = th
        kin1[s, 3] = zx
        kin1[s, 4] = zy
        kin1[s, 5] = thd


@njit(cache=True, fastmath=False)
def _restart_section(prm, st, z, gam, edge, core2, kin, dt, taken, row):
    """Drop a section's wake and start it afresh from rest at plate state kin (its loads this step: 0)."""
    for k in range(st.shape[0]):
        st[k] = 0.0
    st[vk.S_LAST_TE] = -1
    st[vk.S_LAST_LE] = -1
    vk.section_start(prm, st, z, gam, edge, core2, kin, dt, taken, row)


@njit(cache=True, fastmath=False, parallel=True)
def _sections_advance(prm, st, z, gam, edge, core2, kin0, kin1, dt, work, rbuf, taken, rows, started, shed_limit,
                      restarts):
    """All sections one section step (parallel over sections); kin0 becomes kin1.

    A section whose Kutta conditions demand more than ``shed_limit`` u_ref c of new circulation in one
    step (a free vortex sitting on an edge: the point-vortex model's runaway, which otherwise grows
    for a few steps and then throws the wing) is restarted from rest; ``restarts[s]`` counts them.
    """
    ns = prm.shape[0]
    for s in prange(ns):
        if started:
            vk.section_step_serial(prm[s], st[s], z[s], gam[s], edge[s], core2[s], kin0[s], kin1[s], dt, work[s],
                                   rbuf[s], taken[s], rows[s])
            scale = prm[s, vk.P_U_REF] * prm[s, vk.P_CHORD]
            shed = abs(rows[s, vk.O_GAM_TE]) + abs(rows[s, vk.O_GAM_LE])
            bad = rows[s, vk.O_ERR] == vk.ERR_RUNAWAY or rows[s, vk.O_ERR] == vk.ERR_CAPACITY
            if shed_limit > 0.0 and (shed > shed_limit * scale or bad):
                _restart_section(prm[s], st[s], z[s], gam[s], edge[s], core2[s], kin1[s], dt, taken[s], rows[s])
                restarts[s] += 1
        else:
            vk.section_start(prm[s], st[s], z[s], gam[s], edge[s], core2[s], kin1[s], dt, taken[s], rows[s])
        for k in range(6):
            kin0[s, k] = kin1[s, k]


@njit(cache=True, fastmath=False)
def _assemble(xpos, xmat, wing_body, geom, flex, pk, circ, th_now, rho, nc_mode, strip_out, wing_out):
    """Section loads to 3-D: per-strip forces at mid-chord, per-wing force and moment about the hinge.

    circ (ns, 3): the held section loads in the section's inertial plane (x, y force N/m; moment
    N m/m, CCW); th_now (ns, 2): the section angle (rad) of this physics step and its rate, which
    turn them into the plate axes of now.
    Returns False on a non-finite result.
    """
    n = geom.shape[1]
    ok = True
    for w in range(wing_body.shape[0]):
        b = wing_body[w]
        R = xmat[b]
        ox, oy, oz = xpos[b, 0], xpos[b, 1], xpos[b, 2]
        fx_t = fy_t = fz_t = 0.0
        mx_t = my_t = mz_t = 0.0
        for i in range(n):
            s = w * n + i
            g = geom[w, i]
            c = g[G_CHORD]
            dr = g[G_WIDTH]
            vt, vn, thd = pk[s, K_VT], pk[s, K_VN], pk[s, K_THD]
            # held loads (section inertial plane) into the plate axes of now
            cth, sth = math.cos(th_now[s, 0]), math.sin(th_now[s, 0])
            ft = cth * circ[s, 0] + sth * circ[s, 1]
            fn = -sth * circ[s, 0] + cth * circ[s, 1]
            mm = circ[s, 2]
            if nc_mode == 0:
                ma = rho * math.pi * 0.25 * c * c
                ia = rho * math.pi * c * c * c * c / 128.0
                ft += ma * thd * vn
                fn += -ma * pk[s, K_DVN]
                mm += -ia * pk[s, K_THDD] - ma * vn * vt
            tw = flex[w, i, 0]
            ct, st_ = math.cos(tw), math.sin(tw)
            # plate axes in the wing frame: chord c3 = -(ct y + st z), normal n3 = -st y + ct z
            fyw = (-ct * ft - st_ * fn) * dr
            fzw = (-st_ * ft + ct * fn) * dr
            fwx = R[1] * fyw + R[2] * fzw
            fwy = R[4] * fyw + R[5] * fzw
            fwz = R[7] * fyw + R[8] * fzw
            mx, my, mz = g[G_MID], g[G_MID + 1], g[G_MID + 2]
            hx = R[0] * mx + R[1] * my + R[2] * mz
            hy = R[3] * mx + R[4] * my + R[5] * mz
            hz = R[6] * mx + R[7] * my + R[8] * mz
            ms = -mm * dr  # section CCW moment is about minus the span axis
            smx = hy * fwz - hz * fwy + ms * R[0]
            smy = hz * fwx - hx * fwz + ms * R[3]
            smz = hx * fwy - hy * fwx + ms * R[6]
            fx_t += fwx
            fy_t += fwy
            fz_t += fwz
            mx_t += smx
            my_t += smy
            mz_t += smz
            so = strip_out[w, i]
            so[S_FORCE_WORLD], so[S_FORCE_WORLD + 1], so[S_FORCE_WORLD + 2] = fwx, fwy, fwz
            so[S_POINT_WORLD], so[S_POINT_WORLD + 1], so[S_POINT_WORLD + 2] = ox + hx, oy + hy, oz + hz
            so[S_FORCE_WING], so[S_FORCE_WING + 1], so[S_FORCE_WING + 2] = 0.0, fyw, fzw
            so[S_MOMENT_WORLD], so[S_MOMENT_WORLD + 1], so[S_MOMENT_WORLD + 2] = smx, smy, smz
            u = math.sqrt(vt * vt + vn * vn)
            a_abs = math.atan2(abs(vn), -vt) if u > 1e-12 else 0.0
            so[S_ALPHA] = a_abs if a_abs <= 0.5 * math.pi else math.pi - a_abs
            so[S_SPEED] = u
        if not finish_wing(wing_out[w], R, fx_t, fy_t, fz_t, mx_t, my_t, mz_t):
            ok = False
    return ok


@njit(cache=True, fastmath=False)
def _median3(a, b, c):
    return max(min(a, b), min(max(a, b), c))


@njit(cache=True, fastmath=False)
def _hold_section_loads(rows, nc_mode, raw, count, circ):
    """Section outputs to the held loads, in the section's inertial plane (x, y force N/m; moment
    N m/m, CCW); the added-mass impulse rate is included only for the explicit scheme. Returns the
    first failing section or -1.

    raw (ns, 3, 3): the last three section steps' loads; circ gets their running median
    (each component). A free vortex passing an edge makes the Kutta condition shed one very strong
    vortex for a single step, and the impulse derivative spikes for that step only (up to ~100 times
    the dynamic pressure); the median removes one-step spikes, passes anything lasting two steps or
    more, and delays the circulatory loads by one section step. count: steps so far (the median
    starts at the third).
    """
    bad = -1
    slot = count % 3
    for s in range(rows.shape[0]):
        if rows[s, vk.O_ERR] != vk.ERR_NONE and bad < 0:
            bad = s
        fx = rows[s, vk.O_FX_C]
        fy = rows[s, vk.O_FY_C]
        m = rows[s, vk.O_M_C]
        if nc_mode == 1:
            fx += rows[s, vk.O_FX_NC]
            fy += rows[s, vk.O_FY_NC]
            m += rows[s, vk.O_M_NC]
        raw[s, slot, 0] = fx
        raw[s, slot, 1] = fy
        raw[s, slot, 2] = m
        for j in range(3):
            if count < 2:
                circ[s, j] = raw[s, slot, j]
            else:
                circ[s, j] = _median3(raw[s, 0, j], raw[s, 1, j], raw[s, 2, j])
    return bad


@njit(cache=True, fastmath=False)
def vortex_strip_step(xpos, xmat, cvel, xaxis, qvel, qacc, subtree_com, jnt, dof, qd_ref, qdd_ref, wing_body,
                      base_body, base_dof, root_body, wind, geom, rho, acc, flex, advance, dt_sec, dt, nc_mode, pk,
                      th_now, prm, st, z, gam, edge, core2, work, rbuf, taken, kin0, kin1, rows, raw, n_advanced,
                      circ, shed_limit, restarts, strip_out, wing_out, status):
    """One physics step of the vortex tier (one numba call; the section advance is parallel).

    advance: whether the sections take a section step of dt_sec now (else the held circulatory
    loads are reused, and th_now, the section angle the held loads are turned with, advances by the
    trapezoidal rule over the physics step dt); n_advanced: section steps taken so far (0: the first
    one starts from rest).
    status[0] = the first failing section (-1 if none), status[1] = its error code.
    Returns False on any failure.
    """
    status[0] = -1
    status[1] = 0
    wing_accelerations(xpos, xmat, cvel, xaxis, qvel, jnt, dof, qdd_ref, wing_body, base_body, base_dof, qacc, acc)
    _plate_kinematics(xpos, xmat, cvel, xaxis, subtree_com, wing_body, base_body, root_body, jnt, qd_ref, nc_mode == 0,
                      wind, geom, acc, flex, pk)
    if advance:
        started = n_advanced > 0
        _advance_plate(pk, kin0, kin1, dt_sec, started)
        _sections_advance(prm, st, z, gam, edge, core2, kin0, kin1, dt_sec, work, rbuf, taken, rows, started,
                          shed_limit, restarts)
        bad = _hold_section_loads(rows, nc_mode, raw, n_advanced, circ)
        if bad >= 0:
            status[0] = bad
            status[1] = int(rows[bad, vk.O_ERR])
            return False
        for s in range(pk.shape[0]):
            th_now[s, 0] = kin1[s, 2]
            th_now[s, 1] = pk[s, K_THD]
    else:
        for s in range(pk.shape[0]):
            th_now[s, 0] += 0.5 * dt * (th_now[s, 1] + pk[s, K_THD])
            th_now[s, 1] = pk[s, K_THD]
    return _assemble(xpos, xmat, wing_body, geom, flex, pk, circ, th_now, rho, nc_mode, strip_out, wing_out)


@njit(cache=True, fastmath=False)
def wake_points_world(xpos, xmat, wing_body, geom, flex, st, z, gam, edge, kin, points, gamma, wing, strip, edge_out):
    """Every free vortex in world coordinates (m); returns how many were written.

    A vortex at plate-relative position zh (section axes) sits at the strip's mid-chord point plus
    Re(zh) along the current chord (leading to trailing edge) and Im(zh) along the normal. gamma is
    its circulation (m^2/s, counter-clockwise in the section plane, i.e. about minus the span axis);
    wing, strip and edge_out (0 trailing, 1 leading) label it.
    """
    n = geom.shape[1]
    m = 0
    for w in range(wing_body.shape[0]):
        b = wing_body[w]
        R = xmat[b]
        for i in range(n):
            s = w * n + i
            g = geom[w, i]
            tw = flex[w, i, 0]
            ct, st_ = math.cos(tw), math.sin(tw)
            cx = -(ct * R[1] + st_ * R[2])
            cy = -(ct * R[4] + st_ * R[5])
            cz = -(ct * R[7] + st_ * R[8])
            nx = -st_ * R[1] + ct * R[2]
            ny = -st_ * R[4] + ct * R[5]
            nz = -st_ * R[7] + ct * R[8]
            mx, my, mz = g[G_MID], g[G_MID + 1], g[G_MID + 2]
            px = xpos[b, 0] + R[0] * mx + R[1] * my + R[2] * mz
            py = xpos[b, 1] + R[3] * mx + R[4] * my + R[5] * mz
            pz = xpos[b, 2] + R[6] * mx + R[7] * my + R[8] * mz
            zc = complex(kin[s, 0], kin[s, 1])
            rot_c = complex(math.cos(kin[s, 2]), -math.sin(kin[s, 2]))
            for k in range(int(st[s, vk.S_N])):
                if m >= points.shape[0]:
                    return m
                zh = (z[s, k] - zc) * rot_c
                points[m, 0] = px + zh.real * cx + zh.imag * nx
                points[m, 1] = py + zh.real * cy + zh.imag * ny
                points[m, 2] = pz + zh.real * cz + zh.imag * nz
                gamma[m] = gam[s, k]
                wing[m] = w
                strip[m] = i
                edge_out[m] = edge[s, k]
                m += 1
    return m


_ERRORS = {vk.ERR_NONFINITE: "non-finite values", vk.ERR_RUNAWAY: "a runaway vortex velocity",
           vk.ERR_CAPACITY: "vortex capacity exhausted", vk.ERR_SINGULAR: "a singular shedding system"}


class VortexAero:
    """The point-vortex tier behind the simulator's aero interface (``bind``, ``reset``, ``step``).

    Args:
        lev: leading-edge shedding, "kutta" (Ansari: always; the default, as in the seed), "lesp"
            (gated by the leading-edge suction parameter) or "none"; lesp_crit: the critical LESP for
            "lesp". Step convergence of the two (16 strips, 10-wingbeat means, change of the mean lift
            from 100 to 200 section steps per wingbeat, then to 500 on the Robofly / 400 on the
            clamped FMAV, MuJoCo at 400 for the latter; measured):

            ========================  ==========  ===========  ==========  ===============
            lev, lesp_crit            advanced    symmetric    delayed     FMAV
            ========================  ==========  ===========  ==========  ===============
            kutta                     -0.9/-1.4   +0.6/+4.9    -0.5/+0.4   -0.4 / +12.1 %
            lesp, sin(13.5 deg)       -0.5/-1.6   -1.0/-2.1    +0.6/-1.5   +4.5 / -1.6 %
            lesp, 0.15                -0.7/-2.1   -0.6/-2.8    +1.4/+6.3   +0.4 / +0.2 %
            lesp, 0.30                +0.4/-0.7   -1.8/-2.2    +0.1/-0.4   +1.1 / -0.8 %
            ========================  ==========  ===========  ==========  ===============

            From 100 to 200 steps every row but sin(13.5 deg) (the Dickinson & Goetz stall angle;
            the FMAV +4.5 %) stays within 2 % in every case. Beyond 200 steps sin(13.5 deg)
            (worst -2.1 %) and 0.30 (worst -2.2 %) stay close to 2 %, 0.15 moves +6.3 % (delayed),
            and the always-shedding default +4.9 % (Robofly symmetric) and +12.1 % (FMAV), mostly
            the ``drop`` threshold below. With sin(13.5 deg)
            the translating Robofly wing gives C_L 1.74 over 2-3 chords (always-shedding: 1.95;
            Dickinson's fit 1.80) and 99 steps per wingbeat mean C_L 2.41 / 2.13 / 1.58 for advanced
            / symmetric / delayed rotation (always-shedding: 2.31 / 1.95 / 1.25). At 400 steps per
            wingbeat the FMAV's three innermost strips run below the sections' ``lag``; the FMAV
            column's 400-step values are measured with it.
        wake_wingbeats: per section, the vortex budget as a length of wake history: the hard cap of
            the amalgamation is the number of vortices the section sheds in this many wingbeats (two per
            section step, one with ``lev="none"``), so the wake kept, in time, does not depend on the
            step (the default, 2, is the former fixed cap of 400 at 100 steps per wingbeat; with the
            default decay, vorticity two wingbeats old keeps e^-8 of its strength).
        max_vortices: a fixed cap instead (an integer >= 16); above it old vortices merge whatever the
            criterion (cost per step ~ strips x n^2). A fixed count keeps less wake, in time, at finer
            steps: the mean loads then depend on the step.
        merge_start: Spalart amalgamation of old wake vortices starts above this many per section
            (default: only at the hard cap; with the wake decay on, the count stays bounded without
            merging, and merged strong vortices returning to a hovering plate are what makes the
            loads spike); merge_v0: its tolerance (dimensionless, see
            :class:`~fmav_mujoco.aero.vortex2d.Amalgamation`).
        near_field: vortices closer than this to the plate (chords) are never merged nor decayed.
        decay_wingbeats: quasi-3-D wake decay time constant in wingbeats (0: the pure 2-D model).
            A 2-D strip keeps all the vorticity it ever shed around it, where in 3-D the downwash
            and the tip and root vortices carry it away within about a stroke; without this closure a
            hovering strip's old wake returns to the plate and the loads grow chaotic (see
            :func:`~fmav_mujoco.aero.vortex_kernels._decay`). drop: vortices beyond ``near_field``
            weaker than ``drop * u_ref * chord`` are removed. Known defect: a fixed strength threshold
            is not step-consistent (every vortex carries circulation ~ the step, so finer steps remove
            more of the wake, young vortices included): with trailing-edge shedding only the Robofly
            mean lift moves -2.7 % / -7.7 % from 100 to 200 / 500 section steps per wingbeat, against
            -0.3 % / -0.7 % with drop = 0; the clamped FMAV's moves -0.4 % from 100 to 200 and +12.1 %
            from 200 to 400. Scaling the threshold with the step trades one for the other (measured
            100 -> 200 on the Robofly advanced / symmetric / delayed, 100 -> 200 -> 400 on the FMAV):
            with the section step, +0.6 / +2.8 / +6.9 % and -0.0 / +1.9 %; with the sub-step (so
            with a vortex's own circulation), +1.6 / +1.9 / +4.2 % and -0.3 / +2.2 %; fixed (the
            default) -0.9 / +0.6 / -0.5 % and -0.4 / +12.1 %; with drop = 0 the Robofly symmetric /
            delayed move +0.8 / +2.6 %. A threshold at 5 % of each vortex's own circulation at birth
            (a prototype, not in this code) gives -0.8 / +1.4 / +0.7 % and -1.8 / +3.1 %, and -0.4 /
            -0.8 % with trailing-edge shedding only, but keeps ~250 vortices per strip instead of
            ~140 and runs the FMAV at 5.1-5.7 instead of 10-13 wingbeats per second. It stays on
            because it also keeps the hovering strips' amalgamation from building strong vortices:
            with drop = 0 the clamped FMAV restarted sections 1 / 7 / 21 times at 100 / 200 / 400
            steps per wingbeat (never with it), and the 2 s free flight restarted them 14 times (5 in
            one section) against once with it (measured with the former guard).
        core: vortex core radius, fraction of the local chord; None: the 2-D section's default for the
            scheme (0.025 with "euler": the Robofly symmetric-rotation mean lift changes by +0.6 % /
            +4.9 % from 99 to 198 / 496 section steps per wingbeat, 10-wingbeat means; before the held
            loads kept their direction, with the former guard, +1.2 % / +7.7 % to 198 / 331, and with a
            0.05 core +2.2 % / +9.2 %; 0.0125 with "rk2").
        eps_z, guard, capture, scheme, lag: as :class:`~fmav_mujoco.aero.vortex2d.VortexSection`. The
            lag (in the strip's c / u_ref) acts only where a strip's section step is finer than it:
            at 100 section steps per wingbeat the strips step 0.03-0.6 c / u_ref, so the Robofly and
            the default FMAV run the seed's forward Euler there (at 400 steps per wingbeat the FMAV's
            three innermost strips run lagged). precision: of the sections' pair sums,
            "single" (default: the speed target) or "double" (see ``VortexSection``).
        substep_tol: chord lengths an edge may travel per section sub-step; max_substeps: cap.
        min_steps_per_wingbeat: the sections advance every k-th physics step with the largest k that
            still gives at least this many section steps per wingbeat; update_every sets k directly.
        shed_limit: a section that must shed more than this many u_ref c of circulation in one step
            (the point-vortex runaway of a free vortex on an edge) drops its wake and restarts from rest;
            ``restarts`` counts it per section and ``warnings()`` reports it (0: never; the runaway then
            ends in :class:`~fmav_mujoco.sim.SimulationDiverged`).
        coupling: "prescribed" (the default: sections driven by the reference joint rates, added mass
            from the reference accelerations) or "explicit" (the naive hand-off of the wing's own
            MuJoCo motion and of the sections' added-mass impulse; unstable in heavy fluids).

    Attributes (after ``bind``, set from the step at ``reset``): n_sections, update_every, dt_section
    (s), steps_per_wingbeat (section steps per wingbeat), u_ref (per section reference speed, m/s),
    max_vortices (the per-section cap).
    """

    name = "vortex"

    def __init__(self, lev: str = "kutta", lesp_crit: float = 0.0, wake_wingbeats: float = 2.0,
                 max_vortices: int | None = None, merge_start: int | None = None, merge_v0: float = 1e-2,
                 near_field: float = 0.5, decay_wingbeats: float = 0.25, drop: float = 0.03,
                 core: float | None = None, eps_z: float = 0.1,
                 guard: float = 0.05, capture: bool = True, scheme: str = "euler", substep_tol: float = 0.15,
                 max_substeps: int = 8, min_steps_per_wingbeat: int = 100, update_every: int | None = None,
                 coupling: str = "prescribed", shed_limit: float = 3.0, precision: str = "single",
                 lag: float = 0.01) -> None:
        if coupling not in COUPLING:
            raise ValueError(f"coupling = {coupling!r}; allowed: {sorted(COUPLING)}")
        if not (isinstance(wake_wingbeats, (int, float)) and math.isfinite(wake_wingbeats) and wake_wingbeats > 0):
            raise ValueError(f"wake_wingbeats = {wake_wingbeats!r} must be a positive number of wingbeats")
        if max_vortices is not None and (int(max_vortices) != max_vortices or max_vortices < 16):
            raise ValueError(f"max_vortices = {max_vortices!r} must be None or an integer >= 16")
        if merge_start is not None and (int(merge_start) != merge_start or merge_start < 8
                                        or (max_vortices is not None and merge_start > max_vortices)):
            raise ValueError(f"merge_start = {merge_start!r} must be None or an integer in [8, max_vortices]")
        if not (math.isfinite(decay_wingbeats) and decay_wingbeats >= 0):
            raise ValueError(f"decay_wingbeats = {decay_wingbeats!r} must be a non-negative number (0: no decay)")
        if not (math.isfinite(near_field) and near_field >= 0):
            raise ValueError(f"near_field = {near_field!r} must be a non-negative number of chords")
        if int(min_steps_per_wingbeat) < 1:
            raise ValueError(f"min_steps_per_wingbeat = {min_steps_per_wingbeat!r} must be >= 1")
        if update_every is not None and (int(update_every) != update_every or update_every < 1):
            raise ValueError(f"update_every = {update_every!r} must be a positive integer")
        self.options = dict(lev=lev, lesp_crit=lesp_crit, core=core, eps_z=eps_z, guard=guard, capture=capture,
                            scheme=scheme, substep_tol=substep_tol, max_substeps=max_substeps, drop=drop,
                            precision=precision, lag=lag)
        self.wake_wingbeats = float(wake_wingbeats)
        self._fixed_cap = None if max_vortices is None else int(max_vortices)
        self._merge_start = None if merge_start is None else int(merge_start)
        self._merge_v0, self._near_field = float(merge_v0), float(near_field)
        #: per-section cap of the amalgamation (set from the step at ``reset``)
        self.max_vortices = self._fixed_cap
        self.decay_wingbeats = float(decay_wingbeats)
        #: the sections' amalgamation (its cap follows the step: set at ``reset``)
        self.merge: Amalgamation | None = None
        self.min_steps_per_wingbeat = int(min_steps_per_wingbeat)
        self._update_every = None if update_every is None else int(update_every)
        if not (math.isfinite(shed_limit) and shed_limit >= 0):
            raise ValueError(f"shed_limit = {shed_limit!r} must be a non-negative number (0: never restart)")
        self.shed_limit = float(shed_limit)
        self.coupling = coupling
        self._nc_mode = COUPLING[coupling]
        # validate the section options once, with the section's own messages
        VortexSection(1.0, 1.0, u_ref=1.0, capacity=1, decay_time=self.decay_wingbeats, **self.options)

    # ------------------------------------------------------------------------------------------
    def bind(self, sim) -> None:
        self.sim = sim
        self._geom = strip_geometry(sim.strips, len(sim.sides))
        self._rho = float(sim.vehicle.fluid_density)
        nw, n = len(sim.sides), sim.strips.n
        ns = nw * n
        self.n_sections = ns
        self._acc = np.zeros((nw, 6))
        self._pk = np.zeros((ns, N_KIN))
        self._th_now = np.zeros((ns, 2))
        self._circ = np.zeros((ns, 3))
        self._raw = np.zeros((ns, 3, 3))
        self._kin0 = np.zeros((ns, 6))
        self._kin1 = np.zeros((ns, 6))
        self.rows = np.zeros((ns, vk.N_OUT))
        self._status = np.zeros(2, dtype=np.int64)
        #: per section, how often its wake was dropped and restarted (see ``shed_limit``)
        self.restarts = np.zeros(ns, dtype=np.int64)
        self.capacity = 0  # the vortex arrays are sized by the step, at reset
        self._st = np.zeros((ns, vk.N_STATE))
        self._prm = np.zeros((ns, vk.N_PARAMS))

    def _configure(self) -> None:
        """Section parameters for the simulator's current time step and kinematics."""
        sim = self.sim
        f = sim.kinematics.frequency
        spw_phys = 1.0 / (f * sim.dt)
        k = self._update_every or max(1, int(math.floor(spw_phys / self.min_steps_per_wingbeat)))
        self.update_every = k
        self.dt_section = k * sim.dt
        self.steps_per_wingbeat = spw_phys / k
        u_ref = self._reference_speeds()
        if self._fixed_cap is None:
            per_step = 1 if self.options["lev"] == "none" else 2
            self.max_vortices = max(16, int(math.ceil(per_step * self.wake_wingbeats * self.steps_per_wingbeat)))
        merge_start = self._merge_start or self.max_vortices
        if merge_start > self.max_vortices:
            raise ValueError(f"merge_start = {merge_start} exceeds the cap of {self.max_vortices} vortices per "
                             f"section ({self.wake_wingbeats} wingbeats of wake at {self.steps_per_wingbeat:.4g} "
                             "steps per wingbeat)")
        self.merge = Amalgamation(limit=merge_start, hard=self.max_vortices, v0=self._merge_v0, near=self._near_field)
        # above the cap at most 8 merges per step, and near-field vortices never merge: room to spare
        capacity = 2 * self.max_vortices + 2 * int(self.options["max_substeps"]) + 64
        if capacity != self.capacity:
            self._alloc_vortices(capacity)
        n = sim.strips.n
        for w in range(len(sim.sides)):
            for i in range(n):
                s = w * n + i
                sec = VortexSection(float(sim.strips.chord[i]), self.dt_section, rho=self._rho, u_ref=float(u_ref[i]),
                                    merge=self.merge, capacity=1, label=f"wing_{sim.sides[w]} strip {i}",
                                    decay_time=self.decay_wingbeats / f, **self.options)
                self._prm[s] = sec.params
        self.u_ref = np.tile(u_ref, len(sim.sides))

    def _alloc_vortices(self, cap: int) -> None:
        ns = self.n_sections
        self.capacity = cap
        self._z = np.zeros((ns, cap), dtype=np.complex128)
        self._gam = np.zeros((ns, cap))
        self._edge = np.zeros((ns, cap), dtype=np.int8)
        self._core2 = np.zeros((ns, cap))
        self._work = np.zeros((ns, 5, cap), dtype=np.complex128)
        self._rbuf = np.zeros((ns, 9, 2 * cap), dtype=PRECISIONS[self.options["precision"]])
        self._taken = np.zeros((ns, cap), dtype=np.int8)

    def _reference_speeds(self) -> np.ndarray:
        """Per-strip reference speed: the strip radius times the peak stroke rate of the wingbeat, m/s."""
        kin = self.sim.kinematics
        q, qd, qdd = np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3))
        peak = 0.0
        for p in np.linspace(0.0, 1.0, 129)[:-1]:
            kin.evaluate(float(p), q, qd, qdd)
            peak = max(peak, float(np.abs(qd[:, :2]).max()))
        peak = max(peak, 2.0 * math.pi * kin.frequency * 0.1)
        return np.maximum(self.sim.strips.radius * peak, 1e-6)

    def reset(self) -> None:
        """Fluid at rest; section time step and reference speeds from the simulator's current time
        step and kinematics (change either, then reset)."""
        self._configure()
        self._st[:] = 0.0
        self._st[:, vk.S_LAST_TE] = -1
        self._st[:, vk.S_LAST_LE] = -1
        self._z[:] = 0.0
        self._gam[:] = 0.0
        self._core2[:] = 0.0
        self._circ[:] = 0.0
        self._count = 0
        self._n_advanced = 0
        self._raw[:] = 0.0
        self._th_now[:] = 0.0
        self.restarts[:] = 0

    @property
    def n_vortices(self) -> np.ndarray:
        """(n_wings, n_strips) free vortices per section."""
        return self._st[:, vk.S_N].astype(int).reshape(len(self.sim.sides), -1)

    def step(self, sim) -> bool:
        advance = (self._count % self.update_every) == 0
        v = sim.views
        ok = vortex_strip_step(v.xpos, v.xmat, v.cvel, v.xaxis, v.qvel, v.qacc, v.subtree_com, sim.wing_joint_ids,
                               sim.wing_dof_ids, sim.reference_qd, sim.reference_qdd, sim.wing_body_ids,
                               sim.base_body_id, sim.base_dof, sim.root_body_id, sim.wind_world, self._geom,
                               self._rho, self._acc, sim.strip_flex, advance, self.dt_section, sim.dt, self._nc_mode,
                               self._pk, self._th_now, self._prm, self._st, self._z, self._gam, self._edge, self._core2,
                               self._work, self._rbuf, self._taken, self._kin0, self._kin1, self.rows, self._raw,
                               self._n_advanced, self._circ, self.shed_limit, self.restarts, sim.loads.strip_array,
                               sim.loads.wing_array, self._status)
        if advance:
            self._n_advanced += 1
        self._count += 1
        if self._status[0] >= 0:
            from ..sim import SimulationDiverged

            s = int(self._status[0])
            n = self.sim.strips.n
            raise SimulationDiverged(
                f"vortex tier, wing_{sim.sides[s // n]} strip {s % n}: {_ERRORS.get(int(self._status[1]), 'failure')} "
                f"at t = {sim.time:.6g} s (wingbeat {sim.wingbeat}, {int(self._st[s, vk.S_N])} vortices)")
        return ok

    def warnings(self) -> dict[str, int]:
        """Counts of the tier's safeguards that acted since the reset (empty when none did)."""
        total = int(self.restarts.sum())
        return {"vortex_section_restarts": total} if total else {}

    # ------------------------------------------------------------------------------------------
    def wake_world(self) -> dict[str, np.ndarray]:
        """Every free vortex of every strip in world coordinates, for the current step.

        Returns a dict of arrays: ``points`` (N, 3) m, world; ``gamma`` (N,) m^2/s (counter-clockwise
        in the section plane, i.e. positive about minus the wing's span axis); ``wing``, ``strip``
        (N,) indices; ``edge`` (N,) 0 = trailing-edge, 1 = leading-edge sheet.
        """
        total = int(self._st[:, vk.S_N].sum())
        pts = np.zeros((total, 3))
        gamma = np.zeros(total)
        wing = np.zeros(total, dtype=np.int64)
        strip = np.zeros(total, dtype=np.int64)
        edge = np.zeros(total, dtype=np.int8)
        v = self.sim.views
        m = wake_points_world(v.xpos, v.xmat, self.sim.wing_body_ids, self._geom, self.sim.strip_flex, self._st,
                              self._z, self._gam, self._edge, self._kin0, pts, gamma, wing, strip, edge)
        return {"points": pts[:m], "gamma": gamma[:m], "wing": wing[:m], "strip": strip[:m], "edge": edge[:m]}

    def section_vortices(self, wing: int, strip: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One section's free vortices relative to its plate (section axes, m; complex x + i y with x
        from the leading to the trailing edge about mid-chord), strengths (m^2/s) and edges."""
        s = wing * self.sim.strips.n + strip
        n = int(self._st[s, vk.S_N])
        zc = complex(self._kin0[s, 0], self._kin0[s, 1])
        zh = (self._z[s, :n] - zc) * np.exp(-1j * self._kin0[s, 2])
        return zh, self._gam[s, :n].copy(), self._edge[s, :n].copy()
