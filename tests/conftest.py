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
    from fmav_mujoco.control.trim import control_derivatives, trim

    result = trim(fmav)
    control_derivatives(result, fmav)
    return result
