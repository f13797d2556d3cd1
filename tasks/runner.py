"""Run one episode of a task with a controller and record it (what ``fmav fly`` does).

The recording is a compressed ``.npz`` with one row per control step: ``time`` (s), ``position_world``
(m), ``quat_wxyz``, ``velocity_world`` (m/s), ``angular_velocity_body`` (rad/s), ``action`` (the
task's action units, [-1, 1]), ``reward``, ``discount``, ``reward_terms`` (columns named in
``reward_term_names``), every observation as ``obs/<name>``, plus scalars ``task``, ``controller``,
``seed``, ``aero``, ``failure`` ("" if none) and ``success``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["EpisodeResult", "run_episode", "CONTROLLERS"]

CONTROLLERS = ("baseline", "random")


@dataclass
class EpisodeResult:
    """Summary of one episode.

    Attributes:
        task: task name; controller: controller name; seed: the episode seed.
        steps: control steps; wingbeats: wingbeats flown; sim_time: s; wall_time: s (stepping only).
        mean_reward: mean reward per control step; failure: failure reason or "".
        success: the task's success condition was met; path: the recording, if written.
        rewards: (steps,) rewards.
    """

    task: str
    controller: str
    seed: int
    steps: int
    wingbeats: int
    sim_time: float
    wall_time: float
    mean_reward: float
    failure: str
    success: bool
    rewards: np.ndarray
    path: Path | None = None


def run_episode(task: str, controller: str = "baseline", seed: int = 0, out: str | Path | None = None,
                task_kwargs: dict | None = None, domain: str = "fmav") -> EpisodeResult:
    """Fly one episode of ``domain/task`` with the ``baseline`` or ``random`` controller.

    Args:
        task: task name (see ``fmav_mujoco.tasks.ALL_TASKS``).
        controller: "baseline" (sensor-fed loops, wingbeat interface) or "random" (uniform actions).
        seed: seed of the environment's random state (and of the random controller).
        out: ``.npz`` path for the recording (None: no recording).
        task_kwargs: extra task arguments (e.g. ``{"aero": "vortex"}``).
        domain: suite domain.
    """
    from . import load
    from fmav_mujoco.control.baseline import BaselineController, RandomController

    if controller not in CONTROLLERS:
        raise ValueError(f"controller = {controller!r}; available: {CONTROLLERS}")
    if out is not None:
        out = Path(out)
        if not out.parent.is_dir():
            raise ValueError(f"output folder {out.parent} does not exist")
    kwargs = dict(task_kwargs or {})
    kwargs["random"] = seed
    env = load(domain, task, task_kwargs=kwargs)
    ctl = BaselineController(env) if controller == "baseline" else RandomController(env, seed)
    t = env.task
    rows: dict[str, list] = {k: [] for k in ("time", "position_world", "quat_wxyz", "velocity_world",
                                             "angular_velocity_body", "action", "reward", "discount",
                                             "reward_terms")}
    obs_rows: dict[str, list] = {}
    ts = env.reset()
    names: list[str] = []
    t0 = time.perf_counter()
    while not ts.last():
        action = ctl(ts)
        ts = env.step(action)
        d, qa, da = t._d, t.sim._free_qadr, t.sim._free_dadr
        terms = t.reward_terms()
        names = list(terms)
        rows["time"].append(float(d.time))
        rows["position_world"].append(d.qpos[qa:qa + 3].copy())
        rows["quat_wxyz"].append(d.qpos[qa + 3:qa + 7].copy())
        rows["velocity_world"].append(d.qvel[da:da + 3].copy())
        rows["angular_velocity_body"].append(d.qvel[da + 3:da + 6].copy())
        rows["action"].append(np.asarray(action, dtype=float).copy())
        rows["reward"].append(float(ts.reward))
        rows["discount"].append(float(ts.discount))
        rows["reward_terms"].append(np.array(list(terms.values())))
        for k, v in ts.observation.items():
            obs_rows.setdefault(k, []).append(np.asarray(v).copy())
    wall = time.perf_counter() - t0
    rewards = np.asarray(rows["reward"])
    res = EpisodeResult(task=task, controller=controller, seed=seed, steps=len(rewards), wingbeats=t.sim.wingbeat,
                        sim_time=float(t._d.time), wall_time=wall,
                        mean_reward=float(rewards.mean()) if rewards.size else 0.0, failure=t.failure_reason,
                        success=t.success, rewards=rewards)
    if out is not None:
        arrays = {k: np.asarray(v) for k, v in rows.items()}
        arrays.update({f"obs/{k}": np.asarray(v) for k, v in obs_rows.items()})
        np.savez_compressed(out, task=task, controller=controller, seed=seed, aero=t.aero_name,
                            failure=t.failure_reason, success=t.success, reward_term_names=np.array(names),
                            **arrays)
        res.path = out
    return res
