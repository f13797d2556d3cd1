"""The mean-force reading of the hover wake bar: the 95 % ellipse of the change vector against
closed forms (Hotelling's quantile, the norm range of a circle and of a segment) and against its
coverage over seeded synthetic ensembles."""

import math

import numpy as np
import pytest

from fmav_mujoco.validation.mean_force_change import (ellipse_boundary, ellipse_norm_range, force_change,
                                                        hotelling_radius95)


@pytest.mark.parametrize("n", [3, 5, 12, 100])
def test_hotelling_radius_against_the_closed_form_f_quantile(n):
    # F(2, v) has cdf 1 - (1 + 2 x / v)^(-v / 2), so its p-quantile is (v / 2) ((1 - p)^(-2 / v) - 1)
    v = n - 2
    f95 = 0.5 * v * (0.05 ** (-2.0 / v) - 1.0)
    assert hotelling_radius95(n) == pytest.approx(math.sqrt(2.0 * (n - 1) / v * f95), rel=1e-10)


def test_hotelling_radius_tends_to_the_chi_square_quantile():
    # chi^2 with 2 degrees of freedom: 95 % quantile -2 ln 0.05 = 5.9915
    assert hotelling_radius95(10**7) == pytest.approx(math.sqrt(-2.0 * math.log(0.05)), rel=1e-5)
    assert math.isinf(hotelling_radius95(2))


@pytest.mark.parametrize("center", [(0.01, 0.0), (0.002, -0.003), (0.0, 0.0), (-0.02, 0.02)])
def test_norm_range_of_a_circle(center):
    s, r = 0.002, 2.5  # a circle of radius r s about the centre
    c = np.array(center)
    nearest, farthest = ellipse_norm_range(c, s**2 * np.eye(2), r)
    d = float(np.hypot(*c))
    assert farthest == pytest.approx(d + r * s, rel=1e-6)
    assert nearest == pytest.approx(max(0.0, d - r * s), abs=1e-9)


def test_norm_range_of_a_segment_along_and_across_the_centre():
    c, s, r = np.array([0.02, 0.0]), 0.003, 2.0
    along = ellipse_norm_range(c, np.diag([s**2, 0.0]), r)  # degenerate: the segment c +- r s e_x
    assert along == pytest.approx((0.02 - r * s, 0.02 + r * s), rel=1e-6)
    across = ellipse_norm_range(c, np.diag([0.0, s**2]), r)
    assert across == pytest.approx((0.02, math.hypot(0.02, r * s)), rel=1e-6)


def test_norm_range_of_a_point_and_of_a_flat_ellipse_through_the_origin():
    c = np.array([0.006, -0.008])
    assert ellipse_norm_range(c, np.diag([1e-6, 4e-6]), 0.0) == pytest.approx((0.01, 0.01), rel=1e-9)
    e = c / 0.01  # a segment along c, of half-length 0.02: through the origin
    near, far = ellipse_norm_range(c, 1e-4 * np.outer(e, e), 2.0)
    assert near == 0.0 and far == pytest.approx(0.03, rel=1e-9)
    near, far = ellipse_norm_range(c, 1e-4 * np.outer(e, e), 0.5)  # half-length 0.005: short of it
    assert near == pytest.approx(0.005, rel=1e-9) and far == pytest.approx(0.015, rel=1e-9)


@pytest.mark.parametrize("center", [(0.01, 0.004), (0.0005, -0.0002), (-0.03, 0.01)])
def test_norm_range_of_a_tilted_ellipse_against_a_dense_scan(center):
    cov = np.array([[4e-6, 3e-6], [3e-6, 9e-6]])
    r = 2.45
    c = np.array(center)
    # independent reference: the norms over a dense polar grid of the interior (radial and angular)
    chol = np.linalg.cholesky(cov)
    phi = np.linspace(0.0, 2.0 * math.pi, 20001)
    rho = np.linspace(0.0, 1.0, 401)
    pts = c[:, None, None] + np.einsum("ij,jab->iab", r * chol, np.stack([np.outer(np.cos(phi), rho),
                                                                           np.outer(np.sin(phi), rho)]))
    norms = np.hypot(pts[0], pts[1])
    near, far = ellipse_norm_range(c, cov, r)
    inside = c @ np.linalg.solve(cov, c) <= r**2
    assert far == pytest.approx(norms.max(), rel=1e-6)
    assert near == (0.0 if inside else pytest.approx(norms.min(), rel=1e-4, abs=1e-7))
    b = ellipse_boundary(c, cov, r)
    q = np.einsum("ia,ij,ja->a", b - c[:, None], np.linalg.inv(cov), b - c[:, None])
    assert np.allclose(q, r**2, rtol=1e-9)


def test_norm_range_rejects_bad_input():
    with pytest.raises(ValueError, match="symmetric"):
        ellipse_norm_range(np.zeros(2), np.array([[1.0, 0.5], [0.0, 1.0]]), 1.0)
    with pytest.raises(ValueError, match="semi-definite"):
        ellipse_norm_range(np.zeros(2), np.diag([1.0, -1.0]), 1.0)
    with pytest.raises(ValueError, match="finite"):
        ellipse_norm_range(np.array([math.nan, 0.0]), np.eye(2), 1.0)
    with pytest.raises(ValueError, match="radius"):
        ellipse_norm_range(np.zeros(2), np.eye(2), -1.0)


def _synthetic(rng, n, delta_true, f_u=(1.95, 0.28), sd=(0.1, 0.07), corr=0.3):
    """n pairs whose arms have means f_u and f_u + delta_true |f_u| (drag, lift): each run's drag and
    lift independent normals of SD ``sd``, the pair's two runs correlated by ``corr``."""
    f_u = np.array(f_u)
    f_m = f_u + np.array(delta_true) * np.hypot(*f_u)
    cov1 = np.diag(np.square(sd))
    cov = np.block([[cov1, corr * cov1], [corr * cov1, cov1]])
    x = rng.multivariate_normal(np.concatenate([f_m, f_u]), cov, size=n)
    return x[:, 0], x[:, 1], x[:, 2], x[:, 3]


@pytest.mark.parametrize("n", [8, 40])
def test_the_95_percent_ellipse_covers_the_true_change_95_percent_of_the_time(n):
    """Coverage of the true change over seeded synthetic ensembles; at 8 pairs a chi-square radius
    (no Hotelling correction) would cover about 84 %, a 1-D radius of 1.96 fewer still."""
    rng = np.random.default_rng(20261224 + n)
    delta_true = np.array([0.007, -0.007])
    reps, hits = 2000, 0
    for _ in range(reps):
        fc = force_change(*_synthetic(rng, n, delta_true))
        e = delta_true - np.array(fc.delta)
        hits += e @ np.linalg.solve(fc.covariance, e) <= fc.radius**2
    # binomial SD of the fraction: 0.5 %; the delta method's error is far smaller here
    assert 0.93 <= hits / reps <= 0.97, hits / reps


def test_verdicts_against_the_bar():
    rng = np.random.default_rng(7)
    # a lift change of -5 % of a small lift is -0.7 % of the force: inside the disc
    inside = force_change(*_synthetic(rng, 400, [0.0, -0.05 * 0.28 / math.hypot(1.95, 0.28)]))
    assert inside.verdict == "pass" and inside.farthest < 0.03
    outside = force_change(*_synthetic(rng, 400, [0.06, 0.0]))
    assert outside.verdict == "fail" and outside.nearest > 0.03
    few = force_change(*_synthetic(rng, 10, [0.02, 0.0]))
    assert few.verdict == "undecided" and few.nearest < 0.03 < few.farthest
    straddle = force_change(*_synthetic(rng, 400, [0.029, 0.0], sd=(0.05, 0.02)))  # the ellipse holds |d| = 3 %
    assert straddle.verdict == "undecided" and straddle.nearest < 0.03 < straddle.farthest < 0.04
    two = force_change(*_synthetic(rng, 2, [0.0, 0.0]))
    assert two.verdict == "undecided" and math.isinf(two.farthest)


def test_covariance_against_a_finite_difference_delta_method():
    """A large change (30 % of drag, -20 % of lift), where the Jacobian's second term matters: the
    covariance against J S J^T / n with J by central differences of delta over the four means."""
    rng = np.random.default_rng(3)
    arms = _synthetic(rng, 50, [0.3, -0.2], sd=(0.2, 0.1), corr=0.5)
    fc = force_change(*arms)
    x = np.column_stack(arms)
    mean = x.mean(axis=0)

    def delta(m):
        return (m[:2] - m[2:]) / math.hypot(*m[2:])

    h = 1e-6
    jac = np.column_stack([(delta(mean + h * e) - delta(mean - h * e)) / (2 * h) for e in np.eye(4)])
    expected = jac @ np.cov(x.T) @ jac.T / len(x)
    assert np.allclose(fc.covariance, expected, rtol=1e-6, atol=0.0)
    assert fc.delta == pytest.approx(tuple(delta(mean)), rel=1e-12)


def test_point_estimate_is_the_change_of_the_means():
    dm, lm, du, lu = np.array([2.0, 2.2]), np.array([0.3, 0.2]), np.array([2.0, 2.0]), np.array([0.25, 0.35])
    fc = force_change(dm, lm, du, lu)
    size = math.hypot(2.0, 0.3)
    assert fc.delta == pytest.approx((0.1 / size, -0.05 / size))
    assert fc.norm == pytest.approx(math.hypot(0.1, 0.05) / size)


@pytest.mark.parametrize("arrays, match", [
    (([1.0, 2.0], [0.1, 0.2], [1.0], [0.1]), "equal length"),
    (([1.0, math.nan, 1.0], [0.1] * 3, [1.0] * 3, [0.1] * 3), "finite"),
    (([1.0] * 3, [0.1] * 3, [0.0] * 3, [0.0] * 3), "zero"),
    (([], [], [], []), "no complete pair"),
])
def test_force_change_rejects_bad_input(arrays, match):
    with pytest.raises(ValueError, match=match):
        force_change(*[np.array(a) for a in arrays])


@pytest.mark.parametrize("bar", [0.0, -0.03, math.inf, math.nan])
def test_force_change_rejects_a_bad_bar(bar):
    with pytest.raises(ValueError, match="bar"):
        force_change(*[np.ones(3)] * 4, bar=bar)


def test_force_change_rejects_arrays_that_are_not_one_value_per_pair():
    with pytest.raises(ValueError, match="1-D"):
        force_change(*[np.ones((2, 3))] * 4)


def test_batch_means_error_sees_correlated_neighbours():
    """Independent pairs: the batch-means error agrees with the delta method's; pairs whose blocks of
    10 share an offset (correlated neighbours): it is far larger, as it should be."""
    rng = np.random.default_rng(11)
    n = 400
    arms = _synthetic(rng, n, [0.005, -0.005])
    fc = force_change(*arms)
    se = np.sqrt(np.diag(fc.covariance))
    # the batch estimate over 40 blocks scatters by about 1 / sqrt(2 * 39) = 11 %
    assert np.allclose(fc.batch_standard_error, se, rtol=0.35)
    shift = np.repeat(rng.normal(0.0, 0.15, n // 10), 10)  # the managed drag of each block of 10 moved together
    correlated = force_change(arms[0] + shift, *arms[1:])
    assert correlated.batch_standard_error[0] > 1.8 * math.sqrt(correlated.covariance[0, 0])
    assert math.isnan(force_change(*_synthetic(rng, 15, [0.0, 0.0])).batch_standard_error[0])
    with pytest.raises(ValueError, match="block"):
        force_change(*arms, block=0)


def test_degenerate_scatter_gives_an_ellipse_not_an_error():
    """Identical arms (every pair's change exactly 0) and arms a constant apart leave the delta-method
    covariance singular, where rounding gives an eigenvalue just below 0: the ellipse is then a point
    or a segment (formerly a ValueError). The change is the constant's, by hand."""
    rng = np.random.default_rng(11)
    drag = 1.9 + 0.1 * rng.standard_normal(40)
    lift = 0.3 + 0.08 * rng.standard_normal(40)
    same = force_change(drag, lift, drag, lift)
    assert same.norm == 0.0 and same.farthest < 1e-9 and same.verdict == "pass"
    shifted = force_change(drag + 0.1, lift + 0.05, drag, lift)
    expected = np.array([0.1, 0.05]) / np.hypot(drag.mean(), lift.mean())
    assert np.allclose(shifted.delta, expected, rtol=1e-12)
    assert shifted.nearest <= np.linalg.norm(expected) <= shifted.farthest
    assert np.linalg.eigvalsh(shifted.covariance).min() >= 0.0
