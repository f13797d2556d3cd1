"""The lumped wing beam, its integrators and the coupling scheme, against closed forms (structure.md 1-6)."""

import math

import numpy as np
import pytest

from fmav_mujoco.structure.aeroelastic import AitkenCoupler
from fmav_mujoco.structure.beam import (CANTILEVER_BETA_L, LumpedBeam, cantilever_flexibility,
                                        lumps_for_accuracy)
from fmav_mujoco.structure.inertial import applied_inertial_load, rotating_stiffness
from fmav_mujoco.structure.integrators import GeneralizedAlpha, Newmark


def test_n3_matrix_is_the_seeds_eqn_2():
    rng = np.random.default_rng(7)
    for _ in range(5):
        a, l, E = rng.uniform(0.3, 2.0), rng.uniform(0.01, 1.0), rng.uniform(1e3, 1e9)
        I1, I2, I3 = rng.uniform(1e-12, 1e-9, 3)
        R = l * (2 + a)
        beam = LumpedBeam(R, 3, [E * I1, E * I2, E * I3], 1.0, a=a, theta_sign=-1)
        eqn2 = (2 * E / l**3) * np.array([
            [6 / a**3 * I1 + 6 * I2, -6 * I2, 0, (3 / a**2 * I1 - 3 * I2) * l, -3 * I2 * l, 0],
            [-6 * I2, 6 * I2 + 6 * I3, -6 * I3, 3 * I2 * l, (3 * I2 - 3 * I3) * l, -3 * I3 * l],
            [0, -6 * I3, 6 * I3, 0, 3 * I3 * l, 3 * I3 * l],
            [(3 / a**2 * I1 - 3 * I2) * l, 3 * I2 * l, 0, (2 / a * I1 + 2 * I2) * l**2, I2 * l**2, 0],
            [-3 * I2 * l, (3 * I2 - 3 * I3) * l, 3 * I3 * l, I2 * l**2, (2 * I2 + 2 * I3) * l**2, I3 * l**2],
            [0, -3 * I3 * l, 3 * I3 * l, 0, I3 * l**2, 2 * I3 * l**2]])
        np.testing.assert_allclose(beam.K_full, eqn2, rtol=1e-12, atol=1e-12 * np.abs(eqn2).max())


@pytest.mark.parametrize("n, a", [(1, 1.0), (3, 0.5), (7, 2.0), (20, 1.0), (33, 0.25)])
def test_condensed_stiffness_inverts_to_the_exact_flexibility(n, a):
    rng = np.random.default_rng(n)
    ei = rng.uniform(0.2, 5.0, n)  # stepped EI
    beam = LumpedBeam(0.05, n, ei, 0.1, a=a)
    exact = cantilever_flexibility(beam.x, beam.edges, beam.ei)
    np.testing.assert_allclose(beam.flexibility(), exact, rtol=1e-10, atol=1e-10 * np.abs(exact).max())
    # the seed's sign convention changes nothing in the condensed matrix
    np.testing.assert_allclose(LumpedBeam(0.05, n, ei, 0.1, a=a, theta_sign=-1).K_tilde, beam.K_tilde, rtol=1e-12)


def test_uniform_cantilever_bending_and_tip_load():
    EI, mu, L = 2.0, 0.3, 0.8
    beam = LumpedBeam(L, 20, EI, mu)
    omega = beam.bending_modes().omega[:5]
    exact = np.array(CANTILEVER_BETA_L) ** 2 * math.sqrt(EI / (mu * L**4))
    assert np.all(np.abs(omega / exact - 1) < 0.02)
    P = 0.7
    tip = beam.static_deflection(P * np.eye(20)[-1])[-1]
    assert tip == pytest.approx(P * L**3 / (3 * EI), rel=1e-9)


def test_torsion_frequencies_and_the_accuracy_rule():
    GJ, ip, L = 0.5, 0.01, 1.0
    n = lumps_for_accuracy(5, 2.0)
    assert n == 20  # n > 9 pi / sqrt(2) = 19.99
    beam = LumpedBeam(L, n, 1.0, 1.0, gj=GJ, ip=ip)
    omega = beam.torsion_modes().omega[:5]
    exact = (2 * np.arange(1, 6) - 1) * math.pi / 2 * math.sqrt(GJ / (ip * L**2))
    err = omega / exact - 1
    assert np.all(np.abs(err) < 0.021)
    # reported, not hidden: mode 5 misses the seed's 2 % by a little (the rule's 0.96 factor, structure.md 3.3)
    assert 0.020 < abs(err[4]) < 0.021


def test_bending_torsion_coupling_against_the_exact_transfer_matrix_values():
    exact = np.array([3.4727, 12.7201, 21.1815, 38.2770, 51.9306, 68.3491])  # structure.md 2.3
    beam = LumpedBeam(1.0, 20, 1.0, 1.0, gj=0.5, ip=0.01, e=0.05)
    omega = beam.coupled_modes().omega[:6]
    assert np.all(np.abs(omega / exact - 1) < 0.012)
    # e -> 0 recovers the uncoupled spectra
    plain = LumpedBeam(1.0, 20, 1.0, 1.0, gj=0.5, ip=0.01, e=0.0)
    both = np.sort(np.concatenate([plain.bending_modes().omega, plain.torsion_modes().omega]))
    np.testing.assert_allclose(plain.coupled_modes().omega, both, rtol=1e-9)


def test_centrifugal_stiffening_of_a_spinning_beam():
    # flapwise spin, non-dimensional Omega_bar = 1 and 2: 3.6816 and 4.1373 (structure.md 5.3)
    beam = LumpedBeam(1.0, 20, 1.0, 1.0)
    for spin, expected in ((1.0, 3.6816), (2.0, 4.1373)):
        w1 = beam.bending_modes(rotating_stiffness(beam, (0.0, 0.0, spin))).omega[0]
        assert w1 == pytest.approx(expected, rel=0.002)


def _period(d, h):
    s = np.sign(d)
    crossings = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    t = crossings * h - d[crossings] / (d[crossings + 1] - d[crossings]) * h
    return np.mean(np.diff(t))


@pytest.mark.parametrize("steps_per_period", [10, 20, 50])
def test_newmark_period_error(steps_per_period):
    omega = 2 * math.pi
    h = 1.0 / steps_per_period
    nm = Newmark([[1.0]], [[omega**2]], h=h)
    d, v = np.array([0.0]), np.array([1.0])
    a = nm.initial_acceleration(d, v, [0.0])
    hist = []
    for _ in range(40 * steps_per_period):
        d, v, a = nm.step(d, v, a, [0.0])
        hist.append(d[0])
    elongation = _period(np.array(hist), h) - 1.0
    assert elongation == pytest.approx((omega * h) ** 2 / 12, rel=0.1)


@pytest.mark.parametrize("rho", [0.0, 0.5, 0.8, 0.9])
def test_generalized_alpha_high_frequency_spectral_radius(rho):
    omega, h = 1e6, 1.0  # omega h -> infinity
    ga = GeneralizedAlpha([[1.0]], [[omega**2]], h=h, rho_inf=rho)
    A = np.zeros((3, 3))
    for j in range(3):
        state = np.zeros(3)
        state[j] = 1.0
        A[:, j] = np.concatenate(ga.step(state[0:1], state[1:2], state[2:3], [0.0]))
    assert max(abs(np.linalg.eigvals(A))) == pytest.approx(rho, abs=1e-3)


@pytest.mark.parametrize("make", [lambda M, K, h: Newmark(M, K, h=h), lambda M, K, h: GeneralizedAlpha(M, K, h=h)])
def test_stiff_beam_stays_bounded_far_above_the_explicit_limit(make):
    beam = LumpedBeam(1.0, 20, 1.0, 1.0)
    M, K = np.diag(beam.masses), beam.K_tilde
    w_max = beam.bending_modes().omega[-1]
    assert w_max / beam.bending_modes().omega[0] > 700
    h = 100 * 2.0 / w_max  # 100 times the explicit (central difference) limit
    integ = make(M, K, h)
    rng = np.random.default_rng(0)
    d, v = rng.normal(size=20) * 1e-3, np.zeros(20)
    a = integ.initial_acceleration(d, v, np.zeros(20))
    e0 = 0.5 * v @ M @ v + 0.5 * d @ K @ d
    for _ in range(2000):
        d, v, a = integ.step(d, v, a, np.zeros(20))
    energy = 0.5 * v @ M @ v + 0.5 * d @ K @ d
    assert np.isfinite(energy) and energy <= e0 * (1 + 1e-9)


def _single_dof(scheme, ratio, steps=400):
    """m x'' + k x = F with F = -m_a x'' + f(t): the added-mass case of structure.md 6.3."""
    m, k, ma = 1.0, (2 * math.pi) ** 2, ratio
    h = 0.01
    f = lambda t: math.sin(3.0 * t)  # noqa: E731
    if scheme == "monolithic":
        nm = Newmark([[m + ma]], [[k]], h=h)
        d, v = np.zeros(1), np.zeros(1)
        a = nm.initial_acceleration(d, v, [f(0)])
        out = []
        for i in range(steps):
            d, v, a = nm.step(d, v, a, [f((i + 1) * h)])
            out.append(d[0])
        return np.array(out)
    nm = Newmark([[m]], [[k]], h=h)
    d, v, a = np.zeros(1), np.zeros(1), np.zeros(1)
    a = np.array([f(0) / (m + ma)])
    coupler = AitkenCoupler(tol=1e-13, max_iter=200)
    out = []
    for i in range(steps):
        t1 = (i + 1) * h
        if scheme == "staggered":
            F = np.array([-ma * a[0] + f(t1)])  # last step's acceleration
        else:
            F = coupler.solve(lambda F: np.array([-ma * nm.step(d, v, a, F)[2][0] + f(t1)]), -ma * a + f(t1))
        d, v, a = nm.step(d, v, a, F)
        out.append(d[0])
    return np.array(out)


def test_added_mass_coupling_staggered_diverges_aitken_matches_monolithic():
    mono = _single_dof("monolithic", 1.1)
    stag = _single_dof("staggered", 1.1)
    aitken = _single_dof("aitken", 1.1)
    assert not np.all(np.isfinite(stag)) or np.abs(stag).max() > 1e3 * np.abs(mono).max()
    assert np.abs(aitken - mono).max() < 1e-6 * np.abs(mono).max()


def test_quasi_static_base_rotation_tip_deflection():
    EI, mu, L = 1.0, 1.0, 1.0
    beam = LumpedBeam(L, 20, EI, mu)
    w1 = beam.bending_modes().omega[0]
    omega = 0.04 * w1
    theta0 = 1e-3
    M, K = np.diag(beam.masses), beam.K_tilde
    h = 2 * math.pi / omega / 400
    nm = Newmark(M, K, h=h, beta=0.25, gamma=0.5)

    def load(t):
        qdot = -theta0 * omega**2 * math.sin(omega * t)   # angular acceleration about the chord axis y
        q = theta0 * omega * math.cos(omega * t)
        return applied_inertial_load(beam, (0.0, q, 0.0), (0.0, qdot, 0.0))

    # start on the quasi-static solution (deflection and its rate) so the first mode is not excited
    d = beam.static_deflection(load(0.0))
    v = (beam.static_deflection(load(1e-6 * h)) - beam.static_deflection(load(-1e-6 * h))) / (2e-6 * h)
    a = nm.initial_acceleration(d, v, load(0.0))
    n_quarter = 100
    for i in range(n_quarter):
        d, v, a = nm.step(d, v, a, load((i + 1) * h))
    qdot = -theta0 * omega**2  # at omega t = pi / 2
    expected = 11 * mu * qdot * L**5 / (120 * EI)
    assert d[-1] == pytest.approx(expected, rel=0.01)


@pytest.mark.parametrize("kwargs, name", [
    (dict(length=1.0, n=5, ei=0.0, mu=1.0), "ei"),
    (dict(length=1.0, n=5, ei=1.0, mu=-1.0), "mu"),
    (dict(length=1.0, n=5, ei=1.0, mu=1.0, gj=-2.0, ip=1.0), "gj"),
    (dict(length=1.0, n=0, ei=1.0, mu=1.0), "n = 0"),
    (dict(length=1.0, n=5, ei=1.0, mu=1.0, a=6.0), "root-element ratio"),
    (dict(length=-1.0, n=5, ei=1.0, mu=1.0), "length"),
    (dict(length=1.0, n=3, ei=[1.0, 2.0], mu=1.0), "ei"),
])
def test_bad_beam_input_names_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        LumpedBeam(**kwargs)
