"""Hover trim (clamped body): weight support and zero pitching moment, checked by a fresh measurement."""

import math

import mujoco
import numpy as np
import pytest

from fmav_mujoco import vehicles
from fmav_mujoco.control.trim import TrimError, trim
from fmav_mujoco.validation import checks


def _check_trim(vehicle, result):
    # re-measured with a new simulator (the trim's own numbers are not trusted): Fz = W within 1 %,
    # |My| < 1 % W R, |Fx| < 1 % W (the validation report's weight-support checks)
    results = checks.trim_checks(vehicle, result)
    for r in results:
        assert r.passed, r
    return results[0].data["force"], results[0].data["moment"]


def test_trim_of_the_default_fmav(fmav, fmav_trim):
    _check_trim(fmav, fmav_trim)
    assert math.radians(60) < fmav_trim.parameters["stroke_amplitude"] < math.radians(170)


def test_trim_with_the_centre_of_mass_moved_forward():
    v = vehicles.load("fmav")
    b = v.model.body("fmav").id
    v.model.body_ipos[b] = (0.004, 0.0, 0.0)  # CoM 4 mm ahead of the hinges
    v.model.body_sameframe[b] = 0  # MuJoCo otherwise skips the inertial offset of this body
    result = trim(v)
    _check_trim(v, result)
    # the mean stroke must move forward to bring the mean lift over the CoM
    assert result.parameters["stroke_offset"] > math.radians(2)


def test_impossible_trim_fails_with_a_clear_message():
    v = vehicles.load("fmav")
    b = v.model.body("fmav").id
    v.model.body_mass[b] *= 6.0  # six times the weight: more than 180 deg of stroke could lift
    mujoco.mj_setConst(v.model, mujoco.MjData(v.model))  # recompute the subtree masses
    with pytest.raises(TrimError, match="no hover trim .* at a bound: \\['stroke_amplitude'\\]"):
        trim(v)


def test_trim_rejects_unknown_parameters(fmav):
    with pytest.raises(TrimError, match="unknown trim parameter"):
        trim(fmav, parameters=("wing_colour",))


def test_control_derivatives_have_the_expected_signs(fmav_trim):
    d = fmav_trim.derivatives
    assert d[0, 0] > 0  # more amplitude, more lift
    assert d[1, 1] > 0  # larger left amplitude rolls right-side down (positive x moment)
    assert d[2, 2] < 0  # mean stroke forward: lift ahead of the CoM pitches the nose up (negative y)
    assert d[3, 3] != 0
    # each axis responds mainly to its own channel, for channel changes of a typical size
    # (0.1 rad of amplitude or offset, 0.02 of downstroke fraction)
    scaled = d * np.array([0.1, 0.1, 0.1, 0.02])
    for i in range(4):
        assert np.abs(np.delete(scaled[i], i)).max() < 0.1 * abs(scaled[i, i])
    rates = fmav_trim.rate_derivatives
    assert np.all(np.diag(rates) < 0)  # flapping counter-torque damps every rotation
