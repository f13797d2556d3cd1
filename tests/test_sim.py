"""The stepping loop: free fall, servo tracking, force injection, independence of simulators, errors."""

import math

import mujoco
import numpy as np
import pytest

from fmav_mujoco import SimulationDiverged, Simulator
from fmav_mujoco.kinematics import Harmonic
from fmav_mujoco.sim import wrench_to_qfrc


def test_free_fall_at_g_with_aero_off(fmav):
    sim = Simulator(fmav, aero="none")
    g = float(np.linalg.norm(sim.model.opt.gravity))
    n = sim.steps_per_wingbeat
    t, z_com, z_body = [], [], []
    for _ in range(6):  # 6 wingbeats = 0.24 s: falls 0.28 m from 0.3 m, before reaching the floor
        t.append(sim.time)
        z_com.append(sim.com_world[2])
        z_body.append(sim.body.position_world[2])
        sim.step(n)
    t = np.array(t)
    # the vehicle's CoM: internal (wing) forces cannot change its acceleration
    acc_com = 2 * np.polyfit(t, z_com, 2)[0]
    # the body itself, sampled once per wingbeat so its flapping oscillation drops out
    acc_body = 2 * np.polyfit(t, z_body, 2)[0]
    assert acc_com == pytest.approx(-g, rel=5e-3)
    assert acc_body == pytest.approx(-g, rel=5e-3)
    assert sim.warnings() == {}


def test_joints_track_the_kinematics_with_aero_off(fmav):
    sim = Simulator(fmav, aero="none")
    n = sim.steps_per_wingbeat
    err = []
    for _ in range(n):
        sim.step()
        err.append(sim.tracking_error)
    rms = np.degrees(np.sqrt(np.mean(np.square(err), axis=0)))
    assert rms.max() < 2.0, rms
    # and the reference itself moves by tens of degrees: the test is not trivially met
    q, _, _ = sim.kinematics.angles(np.linspace(0, 0.04, 50))
    assert np.degrees(np.ptp(q[:, 0, 0])) > 100


def test_wrench_injection_matches_mj_applyFT(fmav):
    sim = Simulator(fmav)
    sim.step(37)
    rng = np.random.default_rng(1)
    wing_out = rng.normal(size=(2, 12))
    ours = np.zeros(sim.model.nv)
    v = sim.views
    wrench_to_qfrc(wing_out, v.xpos, v.xmat, v.xaxis, v.xanchor, sim.wing_body_ids, sim.wing_joint_ids,
                   sim.wing_dof_ids, sim.base_body_id, sim.base_dof, ours)
    ref = np.zeros(sim.model.nv)
    for w in range(2):
        b = int(sim.wing_body_ids[w])
        mujoco.mj_applyFT(sim.model, sim.data, wing_out[w, 0:3].copy(), wing_out[w, 3:6].copy(),
                          sim.data.xpos[b].copy(), b, ref)
    np.testing.assert_allclose(ours, ref, atol=1e-14)


def test_wing_loads_are_the_sum_of_their_strips(fmav):
    sim = Simulator(fmav)
    sim.step(55)
    for side, wing in zip(sim.sides, sim.loads.wings):
        np.testing.assert_allclose(wing.force_world, wing.strip_force_world.sum(axis=0), rtol=1e-12)
        np.testing.assert_allclose(wing.moment_world, wing.strip_moment_world.sum(axis=0), rtol=1e-12)
        R = sim.data.xmat[sim.wing_body_ids[sim.sides.index(side)]].reshape(3, 3)
        np.testing.assert_allclose(wing.force_wing, R.T @ wing.force_world, atol=1e-15)
        np.testing.assert_allclose(sim.loads.strip_moment_wing(sim, side).sum(axis=0), wing.moment_wing, atol=1e-15)
    assert np.linalg.norm(sim.loads.wing_left.force_world) > 1e-3


def _trajectory(sim, n):
    out = np.zeros((n, sim.model.nq))
    for i in range(n):
        sim.step()
        out[i] = sim.data.qpos
    return out


def test_two_simulators_in_one_process_do_not_interfere(fmav):
    kin_a = Harmonic(frequency=25.0, stroke_amplitude_deg=120)
    kin_b = Harmonic(frequency=22.0, stroke_amplitude_deg=140, stroke_plane_deg=15, pitch_advance=0.05)
    alone_a = _trajectory(Simulator(fmav, kinematics=kin_a), 300)
    alone_b = _trajectory(Simulator(fmav, kinematics=kin_b), 300)
    a = Simulator(fmav, kinematics=kin_a)
    b = Simulator(fmav, kinematics=kin_b)
    both_a = np.zeros_like(alone_a)
    both_b = np.zeros_like(alone_b)
    for i in range(300):
        a.step()
        b.step()
        both_a[i] = a.data.qpos
        both_b[i] = b.data.qpos
    assert np.array_equal(both_a, alone_a)
    assert np.array_equal(both_b, alone_b)
    assert not np.array_equal(alone_a, alone_b)


def test_parameter_changes_never_make_the_stroke_jump(fmav):
    sim = Simulator(fmav, kinematics=Harmonic(frequency=25.0))
    rng = np.random.default_rng(3)

    def retune(s):
        s.kinematics.params[:, 0] = np.radians(rng.uniform(90, 160, size=2))
        s.kinematics.params[:, 1] = np.radians(rng.uniform(-15, 15, size=2))

    sim.on_half_wingbeat.append(retune)
    prev, prev_rate, _ = (a[:, 0].copy() for a in sim.reference())
    worst = 0.0
    for _ in range(2000):
        sim.step()
        cur, rate, _ = (a[:, 0].copy() for a in sim.reference())
        # a continuous reference moves by about its rate times dt; a jump would move far more
        bound = np.maximum(np.abs(rate), np.abs(prev_rate)) * sim.dt * 1.05 + 1e-9
        worst = max(worst, float(np.max(np.abs(cur - prev) / bound)))
        prev, prev_rate = cur, rate
    assert worst < 1.0
    assert sim.wingbeat == 10


def test_wingbeat_counting_and_phase(fmav):
    sim = Simulator(fmav)
    sim.step(sim.steps_per_wingbeat * 3)
    assert sim.wingbeat == 3
    assert sim.phase == pytest.approx(3.0, abs=1e-12)


class _BadAero:
    name = "bad"

    def bind(self, sim):
        pass

    def reset(self):
        pass

    def step(self, sim):
        sim.loads.wing_array[:] = np.nan
        return False


def test_non_finite_loads_raise_simulation_diverged(fmav):
    sim = Simulator(fmav, aero=_BadAero())
    with pytest.raises(SimulationDiverged, match="non-finite"):
        sim.step()


def test_a_blow_up_in_mujoco_raises_simulation_diverged(fmav):
    sim = Simulator(fmav)
    sim.wind_world[:] = (0.0, 0.0, 1e9)
    with pytest.raises(SimulationDiverged):
        sim.step(400)


def test_bad_simulator_arguments(fmav):
    with pytest.raises(ValueError, match="aero"):
        Simulator(fmav, aero="vortex-ish")
    with pytest.raises(ValueError, match="wind_world"):
        Simulator(fmav, wind_world=(0, np.nan, 0))
    sim = Simulator(fmav)
    with pytest.raises(ValueError, match="quat_wxyz"):
        sim.reset(quat_wxyz=[0, 0, 0, 0])
    with pytest.raises(TypeError, match="Kinematics"):
        sim.set_kinematics("fast")


def test_stroke_plane_angle_tilts_the_mean_force_forward(fmav):
    from fmav_mujoco.control.trim import measure_wrench

    level = measure_wrench(Simulator(fmav, clamp_body=True, kinematics=Harmonic(frequency=25.0)))[0]
    tilted = measure_wrench(Simulator(fmav, clamp_body=True, kinematics=Harmonic(frequency=25.0,
                                                                                 stroke_plane_deg=20)))[0]
    assert abs(level[0]) < 1e-6 * level[2]
    angle = math.degrees(math.atan2(tilted[0], tilted[2]))
    assert 15 < angle < 25


def test_robofly_runs_on_a_fixed_base():
    sim = Simulator("robofly")
    assert sim.vehicle.fluid_density == 880.0
    assert not sim.vehicle.free
    n = sim.steps_per_wingbeat
    sim.step(n)
    lift = 0.0
    for _ in range(n):
        sim.step()
        lift += sim.loads.total_force_world[2]
    assert lift / n > 0
    assert sim.warnings() == {}
