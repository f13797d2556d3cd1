"""The dm-control task suite: speed against bare physics, reset time, and baseline against random rewards.

``python -m benchmarks tasks`` (``--quick`` for a smoke run). Two tables:

1. **Speed** of hover_still (quasi-steady tier), measured interleaved in one process, best of several
   repeats after a warm-up: environment steps per second and wingbeats per wall-second with each
   action interface (the wingbeat interface driven by the baseline controller, the residual
   interface by zero residuals), next to the bare Simulator (:meth:`Simulator.step`, no dm-control)
   and bare ``mujoco.mj_step`` of the same compiled model (no aerodynamics), and the mean episode
   reset time.
2. **Rewards**: mean reward per control step of the baseline controller and of a uniform random
   policy on every task over seeds 0..4 (quick: the ci variants, 1 seed), with the failures and,
   for the indoor tasks, the number of episodes completed without contact.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from fmav_mujoco import Simulator
from fmav_mujoco.control.baseline import BaselineController, RandomController
from fmav_mujoco.tasks import load


def _best(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def speed(quick: bool = False) -> dict[str, tuple[float, float]]:
    """{case: (steps per second, wingbeats per wall-second)}; prints the table."""
    wingbeats = 10 if quick else 50
    repeats = 2 if quick else 5
    env_wb = load("fmav", "hover_still", task_kwargs={"random": 0, "time_limit": 1e6})
    env_res = load("fmav", "hover_still", task_kwargs={"random": 0, "time_limit": 1e6, "action_interface": "residual"})
    task = env_wb.task
    spw = task.steps_per_wingbeat
    ctl = BaselineController(env_wb)
    per_wb_res = spw // env_res.task.physics_steps_per_control_step
    zero6 = np.zeros(6)
    bare_model = env_wb.physics.model.ptr
    bare_data = mujoco.MjData(bare_model)
    sim = Simulator(task.vehicle, kinematics=task.trim.kinematics.replace())
    state = {}

    def run_wb():
        ts = state.get("wb") or env_wb.reset()
        for _ in range(wingbeats):
            ts = env_wb.step(ctl(ts))
            if ts.last():
                ts = env_wb.reset()
        state["wb"] = ts

    def run_res():
        env_res.reset()
        for _ in range(wingbeats * per_wb_res):
            env_res.step(zero6)

    def run_sim():
        sim.reset()
        sim.step(wingbeats * spw)

    def run_bare():
        mujoco.mj_resetData(bare_model, bare_data)
        for _ in range(wingbeats * spw):
            mujoco.mj_step(bare_model, bare_data)

    cases = {"task, wingbeat interface (baseline)": (run_wb, wingbeats),
             "task, residual interface (zero)": (run_res, wingbeats * per_wb_res),
             "bare Simulator.step (QS, no dm-control)": (run_sim, wingbeats * spw),
             "bare mj_step (same model, no aero)": (run_bare, wingbeats * spw)}
    for fn, _ in cases.values():
        fn()
    times = {k: float("inf") for k in cases}
    for _ in range(repeats):
        for k, (fn, _) in cases.items():
            times[k] = min(times[k], _best(fn, 1))
    env_wb.reset()
    t0 = time.perf_counter()
    n_reset = 5 if quick else 20
    for _ in range(n_reset):
        env_wb.reset()
    reset = (time.perf_counter() - t0) / n_reset
    print(f"\nTask-suite speed: hover_still (quasi-steady), {spw} physics steps per wingbeat, {wingbeats} wingbeats "
          f"per case, best of {repeats}")
    print(f"{'case':<42} {'steps/s':>10} {'wingbeats/s':>12} {'x bare mj_step':>15}")
    base = times["bare mj_step (same model, no aero)"]
    out = {}
    for k, (_, n) in cases.items():
        t = times[k]
        out[k] = (n / t, wingbeats / t)
        print(f"{k:<42} {n / t:10.0f} {wingbeats / t:12.1f} {t / base:15.2f}")
    print(f"episode reset (no recompilation): {1e3 * reset:.2f} ms")
    best_task = out["task, wingbeat interface (baseline)"][1]
    print(f"targets: wingbeat interface >= 200 wingbeats/s: {'met' if best_task >= 200 else 'NOT met'} "
          f"({best_task:.1f}); reset < 0.1 s: {'met' if reset < 0.1 else 'NOT met'}")
    out["reset_s"] = (reset, reset)
    return out


def rewards(quick: bool = False) -> dict:
    """Mean reward per step, baseline vs random, per task over the seeds; prints the table."""
    seeds = range(1 if quick else 5)
    names = ["hover_still", "hover_gust", "step_position", "yaw_turn", "climb", "forward_flight",
             "corridor_centering", "room_obstacles"]
    if quick:
        names = [n + "_ci" for n in names]
    print(f"\nBaseline vs random policy, mean reward per control step over seeds {list(seeds)} (quasi-steady)")
    print(f"{'task':<24} {'baseline':>9} {'min':>6} {'random':>8} {'baseline failures':<30} "
          f"{'completed w/o contact':>22}")
    out = {}
    for name in names:
        res = {}
        for ctl_name in ("baseline", "random"):
            means, fails, done = [], [], 0
            for s in seeds:
                env = load("fmav", name, task_kwargs={"random": s})
                ctl = BaselineController(env) if ctl_name == "baseline" else RandomController(env, s)
                ts = env.reset()
                rs = []
                while not ts.last():
                    ts = env.step(ctl(ts))
                    rs.append(ts.reward)
                means.append(float(np.mean(rs)))
                fails.append(env.task.failure_reason or "-")
                done += int(env.task.success and not env.task.failure_reason)
            res[ctl_name] = (means, fails, done)
        b, r = res["baseline"], res["random"]
        indoor = name.startswith(("corridor", "room"))
        print(f"{name:<24} {np.mean(b[0]):9.3f} {np.min(b[0]):6.3f} {np.mean(r[0]):8.3f} {','.join(b[1]):<30} "
              f"{(str(b[2]) + '/' + str(len(seeds))) if indoor else '':>22}")
        out[name] = res
        base = name.removesuffix("_ci")
        if quick:
            continue  # the ci variants are too short for the full tasks' targets
        if base in ("hover_still", "hover_gust", "step_position", "yaw_turn"):
            verdict = "met" if np.mean(b[0]) >= 0.7 else "NOT met"
            print(f"  target baseline mean >= 0.7: {verdict}")
        elif indoor:
            need = 4 if len(seeds) == 5 else len(seeds)
            print(f"  target completed without contact >= {need}/{len(seeds)}: {'met' if b[2] >= need else 'NOT met'}")
    return out


def run(quick: bool = False) -> dict:
    return {"speed": speed(quick), "rewards": rewards(quick)}


if __name__ == "__main__":
    run()
