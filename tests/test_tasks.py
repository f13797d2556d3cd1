"""dm-control task suite: conformance, determinism, observations, randomisation, kwargs, termination, speed.

The ci variants (5 wingbeats) keep this file to about a minute; the long evaluations (5 seeds of every
task, baseline against random) live in ``python -m benchmarks tasks``.
"""

from __future__ import annotations

import math
import time
import unittest

import mujoco
import numpy as np
import pytest
from dm_env import test_utils

from fmav_mujoco import Simulator, tasks
from fmav_mujoco.control.baseline import BaselineController, RandomController
from fmav_mujoco.sim import AERO_MODELS

CI_TASKS = [t for d, t in tasks.CI]
FULL = [t[:-3] for t in CI_TASKS]


def _load(task, seed=0, **kw):
    return tasks.load("fmav", task, task_kwargs={"random": seed, **kw})


def _random_trajectory(env, seed, episodes=2, max_steps=50):
    policy = RandomController(env, seed)
    for _ in range(episodes):
        ts = env.reset()
        yield ts
        n = 0
        while not ts.last() and n < max_steps:
            ts = env.step(policy(ts))
            n += 1
            yield ts


# ------------------------------------------------------------------------------------ suite constants
def test_suite_constants():
    assert len(tasks.ALL_TASKS) == sum(len(v) for v in tasks.TASKS_BY_DOMAIN.values())
    assert set(FULL) == {"hover_still", "hover_gust", "step_position", "yaw_turn", "climb", "forward_flight",
                         "corridor_centering", "room_obstacles"}
    assert ("fmav", "hover_still") in tasks.HOVER and ("fmav", "hover_still") in tasks.BENCHMARKING
    assert ("fmav", "yaw_turn") in tasks.MANOEUVRE
    assert all(t.endswith("_ci") for _, t in tasks.CI)


def test_invalid_names_and_kwargs_list_what_exists():
    with pytest.raises(ValueError, match=r"available domains: \['fmav'\]"):
        tasks.load("dragonfly", "hover_still")
    with pytest.raises(ValueError, match="available tasks: .*hover_still"):
        tasks.load("fmav", "hover_sill")
    with pytest.raises(TypeError, match="accepted: .*action_interface.*aero"):
        tasks.load("fmav", "hover_still_ci", task_kwargs={"aero_tier": "quasi_steady"})
    with pytest.raises(ValueError, match="available tiers"):
        tasks.load("fmav", "hover_still_ci", task_kwargs={"aero": "no_such_tier"})
    with pytest.raises(ValueError, match="available: .*wingbeat.*residual"):
        tasks.load("fmav", "hover_still_ci", task_kwargs={"action_interface": "joint"})
    with pytest.raises(ValueError, match="possible: "):
        tasks.load("fmav", "hover_still_ci", task_kwargs={"action_interface": "residual", "control_substeps": 7})
    with pytest.raises(ValueError, match="legacy_step"):
        tasks.load("fmav", "hover_still_ci", environment_kwargs={"legacy_step": False})


# ------------------------------------------------------------------------------------ dm_env conformance
def _conformance_case(task: str, **kw):
    class Case(test_utils.EnvironmentTestMixin, unittest.TestCase):
        def make_object_under_test(self):
            return _load(task, 0, **kw)

        def make_action_sequence(self):
            spec = self.environment.action_spec()
            rng = np.random.RandomState(0)
            for _ in range(12):
                yield rng.uniform(spec.minimum, spec.maximum).astype(spec.dtype)

    Case.__name__ = f"TestConformance_{task}" + ("_residual" if kw else "")
    return Case


for _t in CI_TASKS:
    globals()[f"TestConformance_{_t}"] = _conformance_case(_t)
TestConformance_residual = _conformance_case("hover_still_ci", action_interface="residual")
del _t


# ------------------------------------------------------------------------------------ dm-control suite checks
@pytest.mark.parametrize("task", CI_TASKS)
def test_deterministic_rewards_and_observations_in_range(task):
    a = list(_random_trajectory(_load(task, 3), seed=3, episodes=1))
    b = list(_random_trajectory(_load(task, 3), seed=3, episodes=1))
    assert len(a) == len(b)
    for ta, tb in zip(a, b):
        assert ta.step_type == tb.step_type and ta.reward == tb.reward and ta.discount == tb.discount
        for k in ta.observation:
            np.testing.assert_array_equal(ta.observation[k], tb.observation[k], err_msg=k)
        if not ta.first():
            assert isinstance(ta.reward, float) and 0.0 <= ta.reward <= 1.0
            assert isinstance(ta.discount, float) and ta.discount in (0.0, 1.0)
        for v in ta.observation.values():
            assert np.all(np.isfinite(v))


@pytest.mark.parametrize("task", CI_TASKS)
def test_no_constant_observation_elements_and_randomised_start(task):
    env = _load(task, 0)
    obs = {}
    for ts in _random_trajectory(env, seed=0, episodes=2):
        for k, v in ts.observation.items():
            obs.setdefault(k, []).append(np.asarray(v))
    constant = [k for k, v in obs.items() if np.any(np.all(np.array(v) == np.array(v)[0], axis=0))]
    assert not constant, f"constant observation elements in {constant}"
    env = _load(task, 42)
    o1, o2 = env.reset().observation, env.reset().observation
    assert not all(np.all(o1[k] == o2[k]) for k in o1)


def test_observation_arrays_do_not_share_memory():
    env = _load("hover_still_ci")
    first = env.reset()
    second = env.step(np.zeros(env.action_spec().shape))
    for k, v in first.observation.items():
        assert not np.may_share_memory(v, second.observation[k]), k


def test_environment_kwargs_pass_through():
    env = tasks.load("fmav", "hover_still_ci", task_kwargs={"random": 1},
                     environment_kwargs={"fixed_initial_state": True, "strip_singleton_obs_buffer_dim": False})
    o1, o2 = env.reset().observation, env.reset().observation
    assert all(np.array_equal(o1[k], o2[k]) for k in o1)  # fixed_initial_state reached the environment
    assert env.observation_spec()["target_body"].shape == (1, 3)  # and so did the buffer-dim option


def test_time_limit_and_control_steps():
    env = _load("hover_still_ci", time_limit=0.12)
    ts = env.reset()
    n = 0
    while not ts.last():
        ts = env.step(np.zeros(5))
        n += 1
    assert n == 3 and ts.discount == 1.0  # 0.12 s = 3 wingbeats of 25 Hz
    env = _load("hover_still_ci", action_interface="residual")
    assert env.action_spec().shape == (6,)
    assert env.control_timestep() == pytest.approx(0.04 / 20)


# ------------------------------------------------------------------------------------ integration design
def test_split_step_reproduces_simulator_step(fmav, fmav_trim):
    """inject_loads + mj_step2 + mj_step1 + finish_step (the composer hooks) == Simulator.step."""
    a = Simulator(fmav, kinematics=fmav_trim.kinematics.replace())
    model = mujoco.MjModel.from_xml_path(str(fmav.path))
    data = mujoco.MjData(model)
    b = Simulator(fmav, kinematics=fmav_trim.kinematics.replace(), model=model, data=data)
    off = np.array([0.003, -0.002, 0.001])
    for s in (a, b):
        s.reset(position_world=s.data.qpos[0:3] + off, quat_wxyz=[0.999, 0.02, -0.03, 0.01])
    mujoco.mj_step1(model, data)
    for _ in range(2 * a.steps_per_wingbeat):
        a.step()
        b.inject_loads()
        t = data.time
        mujoco.mj_step2(model, data)
        mujoco.mj_step1(model, data)
        b.finish_step(t)
    np.testing.assert_array_equal(a.data.qpos, data.qpos)
    np.testing.assert_array_equal(a.data.qvel, data.qvel)
    assert a.wingbeat == b.wingbeat == 2
    with pytest.raises(ValueError, match="together"):
        Simulator(fmav, model=model)


def test_reset_is_fast_and_does_not_recompile():
    env = _load("room_obstacles_ci")
    env.reset()
    physics = env.physics
    t0 = time.perf_counter()
    for _ in range(10):
        env.reset()
    assert (time.perf_counter() - t0) / 10 < 0.1
    assert env.physics is physics  # the same compiled Physics (no recompilation)


def test_reward_is_the_product_of_its_terms():
    env = _load("yaw_turn_ci")
    ts = env.reset()
    ts = env.step(np.zeros(5))
    terms = env.task.reward_terms()
    assert set(terms) == {"heading", "pos", "up"}
    assert ts.reward == pytest.approx(math.prod(terms.values()))
    assert all(0.0 <= v <= 1.0 for v in terms.values())
    env = _load("hover_still_ci", privileged=True)
    ts = env.reset()
    ts = env.step(np.zeros(5))
    assert {"position_world", "quat_wxyz", "velocity_world", "angular_velocity_body", "reward_terms"} <= set(
        ts.observation)
    assert ts.observation["reward_terms"].shape == (4,)


@pytest.mark.parametrize("failure", ["contact", "tilt", "distance", "divergence"])
def test_failures_end_the_episode_with_discount_zero(failure):
    env = _load("hover_still_ci")
    env.reset()
    t = env.task
    qa, da = t.sim._free_qadr, t.sim._free_dadr
    d = t._d
    if failure == "contact":
        d.qpos[qa + 2] = 0.005
    elif failure == "tilt":
        d.qpos[qa + 3:qa + 7] = [0.0, 1.0, 0.0, 0.0]
    elif failure == "distance":
        d.qpos[qa] += 11 * t.length
    else:
        d.qvel[da] = np.nan
    mujoco.mj_forward(t._m, d)
    ts = env.step(np.zeros(5))
    assert ts.last() and ts.discount == 0.0
    assert t.failure_reason == failure


def test_wingbeat_actions_latch_at_the_start_of_a_downstroke():
    env = _load("hover_still_ci")
    env.reset()
    t = env.task
    env.step(np.array([0.0, 0.0, 0.0, 0.0, 1.0]))  # given at a wingbeat start: taken up at once
    assert t.sim.kinematics.frequency == pytest.approx(t.frequency * (1 + t.ACTION_SCALES[4]))
    assert t.sim.phase % 1.0 > 0.01  # the faster wingbeat no longer ends with the control step
    a0 = t.sim.kinematics.params[:, 0].copy()
    t.before_step(env.physics, np.array([0.5, 0.0, 0.0, 0.0, 1.0]), env.random_state)
    np.testing.assert_array_equal(t.sim.kinematics.params[:, 0], a0)  # pending until the next downstroke
    t.sim.step(t.sim.steps_per_wingbeat)  # the next stroke reversal into a downstroke takes it up
    assert t.sim.kinematics.params[0, 0] == pytest.approx(t._base_params[0, 0] + 0.5 * t.ACTION_SCALES[0])


# ------------------------------------------------------------------------------------ controllers
def _mean_reward(task, controller, seed, time_limit=None):
    env = _load(task, seed, **({} if time_limit is None else {"time_limit": time_limit}))
    ctl = BaselineController(env) if controller == "baseline" else RandomController(env, seed)
    ts = env.reset()
    rs = []
    while not ts.last():
        ts = env.step(ctl(ts))
        rs.append(ts.reward)
    return float(np.mean(rs)), env.task.failure_reason


@pytest.mark.parametrize("task", ["hover_still", "yaw_turn"])
def test_baseline_beats_random_short(task):
    base = [_mean_reward(task, "baseline", s, time_limit=1.0) for s in (0, 1)]
    rand = [_mean_reward(task, "random", s, time_limit=1.0) for s in (0, 1)]
    assert all(f == "" for _, f in base), base
    assert min(r for r, _ in base) >= 0.7
    assert max(r for r, _ in rand) < 0.5 * min(r for r, _ in base)


def test_vortex_tier_hover_still_ci():
    if "vortex" not in AERO_MODELS:
        pytest.skip("the vortex tier is not registered in fmav_mujoco.sim.AERO_MODELS yet")
    env = _load("hover_still_ci", aero="vortex")
    ts = env.reset()
    while not ts.last():
        ts = env.step(np.zeros(5))
    assert env.task.failure_reason in ("", "distance")


def test_cli_fly_writes_a_recording(tmp_path):
    from fmav_mujoco.cli import main

    out = tmp_path / "flight.npz"
    assert main(["fly", "hover_still_ci", "--controller", "baseline", "--seed", "1", "--out", str(out)]) == 0
    z = np.load(out)
    assert z["reward"].shape == (5,) and z["position_world"].shape == (5, 3)
    assert list(z["reward_term_names"]) == ["pos", "up", "calm", "effort"]
    assert main(["fly", "no_such_task"]) == 2
