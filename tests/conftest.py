"""Shared fixtures: the trim of the default FMAV is computed once per session (it takes seconds)."""

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "disable")


@pytest.fixture(scope="session")
def fmav():
    from fmav_mujoco import vehicles

    return vehicles.load("fmav")


@pytest.fixture(scope="session")
def fmav_trim(fmav):
    """The default FMAV's trim, shared with the validation checks (``checks.fmav_trim``, cached)."""
    from fmav_mujoco.control.trim import control_derivatives
    from fmav_mujoco.validation.checks import fmav_trim as cached_trim

    vehicle, result = cached_trim()
    if result.derivatives is None:
        control_derivatives(result, vehicle)
    return result
