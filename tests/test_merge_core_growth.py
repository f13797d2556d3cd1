"""Merged vortices that keep the size of what they replace (``Amalgamation(core_growth=True)``)."""

import math

import numpy as np

from fmav_mujoco.aero import vortex_kernels as vk
from fmav_mujoco.aero.vortex2d import Amalgamation, VortexSection
from fmav_mujoco.validation import checks

C = 1.0


def _merge_all(z, gam, grow, core2=None):
    """Merge vortices 0..n-1 one by one into the last with ``_merge_pair`` (plate of chord C at the
    origin, the vortices far from it); returns (position, strength, core2) of the one left."""
    n = z.size
    z, gam = z.astype(np.complex128).copy(), gam.astype(float).copy()
    core2 = np.zeros(n) if core2 is None else core2.astype(float).copy()
    a = 0.25 * C
    zeta_c = np.array([vk.to_circle(zk, a) for zk in z])
    st = np.zeros(vk.N_STATE)
    st[vk.S_LAST_TE] = st[vk.S_LAST_LE] = -1
    while n > 1:
        n = vk._merge_pair(z, gam, np.zeros(z.size, dtype=np.int8), core2, n, st, 0, n - 1, 0.0j, 1.0 + 0.0j, a, 1.0,
                           zeta_c, grow)
    return z[0], gam[0], core2[0]


def test_a_merged_vortex_takes_the_circulation_weighted_spread_of_what_it_absorbed():
    """Merging same-sign vortices one by one leaves a vortex at their circulation centroid whose squared
    core is their second moment about it, sum G |z - z_c|^2 / sum G (the parallel-axis theorem), own
    cores included; without core growth the core stays zero."""
    rng = np.random.default_rng(7)
    z = 30.0 + rng.normal(0.0, 0.4, 6) + 1j * rng.normal(0.0, 0.4, 6)
    gam = rng.uniform(0.05, 0.3, 6)
    own = rng.uniform(0.0, 0.05, 6) ** 2
    zc = (gam * z).sum() / gam.sum()
    expected = (gam * (np.abs(z - zc) ** 2 + own)).sum() / gam.sum()
    zm, gm, core2 = _merge_all(z, gam, True, own)
    assert abs(zm - zc) < 1e-12 and math.isclose(gm, gam.sum(), rel_tol=1e-15)
    assert math.isclose(core2, expected, rel_tol=1e-12)
    assert _merge_all(z, gam, False)[2] == 0.0


def test_an_opposite_sign_merge_weighs_the_spread_by_the_magnitudes():
    """+0.3 and -0.1 a chord apart: the merged core^2 is w1 w2 d^2 with w = |G| / sum |G| (3/16 c^2)."""
    _, g, core2 = _merge_all(np.array([30.0, 31.0]), np.array([0.3, -0.1]), True)
    assert math.isclose(g, 0.2, rel_tol=1e-15) and math.isclose(core2, 0.75 * 0.25, rel_tol=1e-12)


def test_own_cores_slow_a_dipole_alike_at_both_vortices():
    """A counter-rotating pair (+G, -G) b apart translates at G b / (2 pi (b^2 + delta^2 + s1^2 + s2^2)) with
    own cores s1, s2 in the pair kernel, both vortices at the same velocity (the pair's impulse is
    conserved) even when only one has a core; with no own cores the point-pair speed G / (2 pi b) up to
    the shared core delta. The images are left out (no plate)."""
    g, b, delta = 0.4, 0.3, 0.01
    for s1, s2 in ((0.0, 0.0), (0.3, 0.0), (0.2, 0.25)):
        tx, ty = np.array([0.0, b]), np.zeros(2)
        d2 = np.array([delta**2 + s1**2, delta**2 + s2**2])
        s2_src = np.array([s1**2, s2**2])
        ox, oy = np.zeros(2), np.zeros(2)
        vk.pair_sums_serial(tx, ty, d2, tx.copy(), ty.copy(), np.array([g, -g]), s2_src, 2, 2, ox, oy)
        w = (ox + 1j * oy) * (-1j / (2.0 * math.pi))  # u - i v, as in _induced_velocities
        vel = w.conj()
        speed = g * b / (2.0 * math.pi * (b * b + delta**2 + s1**2 + s2**2))
        np.testing.assert_allclose(vel, [1j * speed, 1j * speed], rtol=1e-13, atol=0.0)  # both along +y


def _hover(core_growth: bool, cycles: int = 2):
    """The delayed 2-D hover (40 steps per cycle) merging above 150 vortices by the same-sign rule."""
    a0, u_max, dt, mot = checks._wang_hover("delayed", 40)
    merge = Amalgamation(limit=150, hard=150, v0=0.0, near=1.0, gamma_max=0.5, hard_rule="same_sign",
                         sweep=(-0.5 * a0, 0.0, 0.5 * a0, 0.0), core_growth=core_growth)
    sec = VortexSection(C, dt, rho=checks.RHO, lev="kutta", u_ref=u_max, merge=merge)
    return sec, sec.run(mot, cycles * 40)


def test_core_growth_in_a_hover_gives_merged_vortices_cores_and_keeps_kelvin():
    """(That core growth off is bit for bit the model without it is the shipped ensemble's to show: its
    records match the model fingerprint.) With it, merged vortices (never the newest of a sheet)
    carry cores, the force history moves, and the circulation about plate and wake (from the velocity
    field) stays zero to 1e-12 of the wake's sum |G|."""
    sec_g, h_g = _hover(True)
    sec_p, h_p = _hover(False)
    assert np.abs(h_g.force - h_p.force).max() > 1e-3 * np.abs(h_p.force).max()
    assert np.all(sec_p.vortex_cores() == 0.0)
    cores = sec_g.vortex_cores()
    assert cores.max() > 0.05 * C and np.all(cores[-4:] == 0.0)
    z, gam, _ = sec_g.vortices()
    total = checks._far_field_circulation(sec_g, radius=4.0 * np.abs(z).max())
    assert abs(total) < 1e-12 * np.abs(gam).sum()




def test_a_vortex_with_its_own_core_leaves_the_plate_a_streamline():
    """A merged vortex with an own core of 0.4 c, 0.8 c off a plate at rest, and zero-strength probes
    1e-7 c off both faces of the plate's middle 60 %: the flow through the plate is nil (below 1e-5
    of the flow along it; 1.2e-7 measured), as for a point vortex. An image core scaled like a length
    under the inversion, (a^2/r^2)^2 instead of a^2/r^2, lets 3.5 % through (measured)."""
    a = 0.25 * C
    x = np.linspace(-0.3, 0.3, 13) * C
    probes = np.concatenate([x + 1e-7j * C, x - 1e-7j * C])
    z = np.concatenate([probes, [0.2 * C + 0.8j * C]]).astype(np.complex128)
    n = z.size
    gam = np.zeros(n)
    gam[-1] = 0.5
    core2 = np.zeros(n)
    core2[-1] = (0.4 * C) ** 2
    vel, zeta, img = np.zeros(n, np.complex128), np.zeros(n, np.complex128), np.zeros(n, np.complex128)
    rbuf = np.zeros((9, 2 * n))
    vk.induced_velocities_serial(z, gam, core2, n, 0.0j, 1.0 + 0.0j, a, 0.0, 0.0, 0.025 * C, 1e-3, 0.5, vel, zeta,
                                 img, rbuf, False)
    v = vel[:-1]
    assert np.abs(v.imag).max() < 1e-5 * np.abs(v.real).max()
    assert np.abs(v.real).max() > 0.05  # the probes do feel the vortex
