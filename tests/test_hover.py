"""Closed-loop hover of the default FMAV: 5 s from a 1 cm / 5 deg disturbance, within one wing length."""

import math

import numpy as np
import pytest

from fmav_mujoco.hover import fly_hover


@pytest.mark.parametrize("direction, tilt_axis", [((1, 0, 0), (1, 1, 0)), ((0, -1, 1), (-1, 0, 1))])
def test_hover_five_seconds_from_a_disturbance(fmav, fmav_trim, direction, tilt_axis):
    res = fly_hover(fmav, duration=5.0, offset_m=0.01, tilt_deg=5.0, direction=direction, tilt_axis=tilt_axis,
                    trim_result=fmav_trim)
    sim = res.sim
    assert sim.wingbeat >= 100
    assert res.max_deviation < fmav.planform.length
    assert np.all(np.isfinite(sim.data.qpos)) and np.all(np.isfinite(sim.data.qvel))
    assert sim.warnings() == {}
    assert res.mean_lift_over_weight == pytest.approx(1.0, abs=0.01)
    # it settles: the last second stays within a centimetre
    assert np.linalg.norm(sim.body.position_world - res.setpoint_world) < 0.01
    assert math.degrees(res.max_tilt) < 20


def test_without_control_the_vehicle_does_not_hover(fmav, fmav_trim):
    """The open-loop trimmed vehicle is unstable: the controller is doing real work above."""
    from fmav_mujoco import Simulator
    from fmav_mujoco.hover import disturbed_start

    sim = Simulator(fmav, kinematics=fmav_trim.kinematics.replace())
    start = sim.data.xpos[sim.root_body_id].copy()
    off, quat = disturbed_start()
    sim.reset(position_world=start + off, quat_wxyz=quat)
    sim.step(sim.steps_per_wingbeat * 50)
    assert np.linalg.norm(sim.body.position_world - start) > fmav.planform.length
