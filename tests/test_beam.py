"""The lumped wing beam, its integrators and the coupling scheme, against closed forms (structure.md 1-6)."""

import numpy as np
import pytest

from fmav_mujoco.structure.beam import LumpedBeam
from fmav_mujoco.structure.integrators import GeneralizedAlpha, Newmark
from fmav_mujoco.validation import checks


def test_n3_matrix_is_the_seeds_eqn_2():
    r = checks.beam_seed_eqn2()  # entry by entry, rtol 1e-12 (atol 1e-12 max|Eqn 2|), five random draws
    assert r.passed, r


@pytest.mark.parametrize("n, a", checks.BEAM_FLEXIBILITY_CASES)
def test_condensed_stiffness_inverts_to_the_exact_flexibility(n, a):
    r = checks.beam_flexibility(n, a)  # stepped EI, rtol 1e-10 (atol 1e-10 max|exact|)
    assert r.passed, r
    ei = np.random.default_rng(n).uniform(0.2, 5.0, n)  # the check's stepped EI
    # the seed's sign convention changes nothing in the condensed matrix
    np.testing.assert_allclose(LumpedBeam(0.05, n, ei, 0.1, a=a, theta_sign=-1).K_tilde, r.data["beam"].K_tilde,
                               rtol=1e-12)


def test_uniform_cantilever_bending_and_tip_load():
    for r in (checks.beam_bending_frequencies(), checks.beam_tip_deflection()):  # 2 %; P L^3/(3 EI) to 1e-9
        assert r.passed, r


def test_torsion_frequencies_and_the_accuracy_rule():
    rule = checks.beam_accuracy_rule()
    assert rule.passed and rule.measured == 20, rule  # n > 9 pi / sqrt(2) = 19.99
    r = checks.beam_torsion_frequencies()  # within 2.1 %
    assert r.passed, r
    # reported, not hidden: mode 5 misses the seed's 2 % by a little (the rule's 0.96 factor, structure.md 3.3)
    assert 0.020 < abs(r.data["errors"][4]) < 0.021


def test_bending_torsion_coupling_against_the_exact_transfer_matrix_values():
    r = checks.beam_coupled_modes()  # structure.md 2.3, within 1.2 %
    assert r.passed, r
    # e -> 0 recovers the uncoupled spectra
    plain = LumpedBeam(1.0, 20, 1.0, 1.0, gj=0.5, ip=0.01, e=0.0)
    both = np.sort(np.concatenate([plain.bending_modes().omega, plain.torsion_modes().omega]))
    np.testing.assert_allclose(plain.coupled_modes().omega, both, rtol=1e-9)


@pytest.mark.parametrize("spin", checks.BEAM_SPIN_RATES)
def test_centrifugal_stiffening_of_a_spinning_beam(spin):
    r = checks.beam_spinning(spin)  # flapwise spin Omega_bar = 1, 2: structure.md 5.3, rel 0.2 %
    assert r.passed, r


@pytest.mark.parametrize("steps_per_period", checks.NEWMARK_STEPS_PER_PERIOD)
def test_newmark_period_error(steps_per_period):
    r = checks.beam_newmark_period(steps_per_period)  # (omega h)^2 / 12 within 10 %
    assert r.passed, r


@pytest.mark.parametrize("rho", checks.GENALPHA_RHO)
def test_generalized_alpha_high_frequency_spectral_radius(rho):
    r = checks.beam_genalpha_radius(rho)  # rho_inf within 1e-3
    assert r.passed, r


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


def test_added_mass_coupling_staggered_diverges_aitken_matches_monolithic():
    r = checks.beam_aitken_coupling()  # Aitken matches the monolithic solution to 1e-6
    assert r.passed, r
    mono, stag = r.data["monolithic"], r.data["staggered"]
    assert not np.all(np.isfinite(stag)) or np.abs(stag).max() > 1e3 * np.abs(mono).max()


def test_quasi_static_base_rotation_tip_deflection():
    r = checks.beam_base_rotation()  # 11 mu theta_dd L^5 / (120 EI) within 1 %
    assert r.passed, r


@pytest.mark.parametrize("kwargs, name", [
    (dict(length=1.0, n=5, ei=0.0, mu=1.0), "ei"),
    (dict(length=1.0, n=5, ei=1.0, mu=-1.0), "mu"),
    (dict(length=1.0, n=5, ei=1.0, mu=1.0, gj=-2.0, ip=1.0), "gj"),
    (dict(length=1.0, n=0, ei=1.0, mu=1.0), "n = 0"),
    (dict(length=1.0, n=5, ei=1.0, mu=1.0, a=6.0), "root-element ratio"),
    (dict(length=-1.0, n=5, ei=1.0, mu=1.0), "length"),
    (dict(length=1.0, n=3, ei=[1.0, 2.0], mu=1.0), "ei"),
    (dict(length=1.0, n=5, ei=[1.0, 2.0, -1.0, 1.0, 1.0], mu=1.0), "ei"),
    (dict(length=1.0, n=5, ei=1.0, mu=0.0), "mu"),
    (dict(length=1.0, n=5, ei=1.0, mu=1.0, gj=0.0, ip=1.0), "gj"),
    (dict(length=1.0, n=5, ei=1.0, mu=1.0, gj=1.0, ip=0.0), "ip"),
    (dict(length=1.0, n=-3, ei=1.0, mu=1.0), "n = -3"),
    (dict(length=1.0, n=2.5, ei=1.0, mu=1.0), "n = 2.5"),
    (dict(length=1.0, n=5, ei=1.0, mu=1.0, a=0.0), "root-element ratio"),
])
def test_bad_beam_input_names_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        LumpedBeam(**kwargs)
