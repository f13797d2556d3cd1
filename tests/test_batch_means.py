"""Batch means (fmav_mujoco.validation.batch_means) against hand values and the AR(1) closed form."""

import math

import numpy as np
import pytest

from fmav_mujoco.validation.batch_means import batch_standard_error


def test_hand_values_one_and_two_columns():
    """[1, 2, 3, 4, 5] in blocks of 2: block means 1.5 and 3.5 (the 5 dropped), their SD sqrt(2),
    so the error is sqrt(2) / sqrt(2) = 1; a second column of 10x the first gives 10."""
    assert batch_standard_error(np.array([1.0, 2.0, 3.0, 4.0, 5.0]), 2) == pytest.approx(1.0)
    two = np.column_stack([[1.0, 2.0, 3.0, 4.0], [10.0, 20.0, 30.0, 40.0]])
    assert np.allclose(batch_standard_error(two, 2), [1.0, 10.0])


def test_under_two_blocks_is_nan():
    assert math.isnan(batch_standard_error(np.arange(19.0), 10))
    assert np.isnan(batch_standard_error(np.ones((19, 2)), 10)).all()


def test_ar1_error_matches_the_closed_form():
    """AR(1) x_i = rho x_(i-1) + e_i (unit stationary variance): the variance of a block mean of b
    is (1/b^2) [b + 2 sum_(k<b) (b - k) rho^k]; over n_b blocks the error of the grand mean is that
    over sqrt(n_b). 200 blocks scatter the estimate by about 1 / sqrt(2 * 199) = 5 %."""
    rng = np.random.default_rng(7)
    rho, b, n_b = 0.6, 100, 200
    n = b * n_b
    e = rng.standard_normal(n) * math.sqrt(1.0 - rho**2)
    x = np.empty(n)
    x[0] = rng.standard_normal()
    for i in range(1, n):
        x[i] = rho * x[i - 1] + e[i]
    k = np.arange(1, b)
    var_block = (b + 2.0 * np.sum((b - k) * rho**k)) / b**2
    expected = math.sqrt(var_block / n_b)
    got = batch_standard_error(x, b)
    assert got == pytest.approx(expected, rel=0.15)
    # the i.i.d. error is too small by about sqrt((1 + rho) / (1 - rho)) = 2
    assert got > 1.7 * x.std(ddof=1) / math.sqrt(n)


@pytest.mark.parametrize("block", [0, -1, 2.5, True])
def test_bad_block(block):
    with pytest.raises(ValueError, match="block"):
        batch_standard_error(np.ones(40), block)


def test_bad_values():
    with pytest.raises(ValueError, match="finite"):
        batch_standard_error(np.array([1.0, math.nan, 2.0, 3.0]), 2)
    with pytest.raises(ValueError, match="1-D or 2-D"):
        batch_standard_error(np.ones((4, 2, 2)), 2)
