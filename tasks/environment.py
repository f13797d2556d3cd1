"""``FlightEnvironment``: ``composer.Environment`` with a lean physics-step loop (same hooks, same order).

A flapping vehicle needs ~200 physics steps per wingbeat, each with a force injection, so the
environment's own per-step Python overhead matters as much as the aerodynamics. ``step`` here runs
exactly the composer sequence per control step (``before_step`` hooks, observation schedule, then per
physics step ``before_substep`` hooks -> ``mj_step2`` -> ``mj_step1`` -> ``after_substep`` hooks ->
observation update, ``after_step`` hooks, reward, discount, termination), with three savings:

* MuJoCo's warning counters are checked once per control step (one ``check_invalid_state`` context
  around the physics-step loop) instead of once per physics step; the Simulator also checks its
  state every wingbeat;
* ``mj_step2`` / ``mj_step1`` are called directly (``legacy_step`` semantics; RK4 is refused: it cannot
  be split, DESIGN 5);
* the observation updater is only entered on physics steps where an observable is due (its step
  counter advances in between), which is what ``Updater.update`` would do anyway;
* when the task's ``before_substep`` / ``after_substep`` are the only substep hooks (no entity or
  extra hooks), the task's ``physics_substep()`` runs them and the two MuJoCo calls in one method call.

If the installed dm-control's updater does not expose its schedule the loop falls back to calling
``update`` every physics step.
"""

from __future__ import annotations

import dm_env
import mujoco
from dm_control import composer
from dm_control.rl import control

__all__ = ["FlightEnvironment"]


class FlightEnvironment(composer.Environment):
    """A ``composer.Environment`` for FMAV flight tasks (arguments as ``composer.Environment``)."""

    def _recompile_physics(self):
        super()._recompile_physics()
        if self._physics.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            raise ValueError("the RK4 integrator cannot be split into mj_step1 / mj_step2: use Euler or implicitfast")

    def _fused_substep(self):
        """The task's one-call physics step, if the task's own substep hooks are the only ones."""
        fused = getattr(self._task, "physics_substep", None)
        if fused is None:
            return None
        for name in ("_before_substep", "_after_substep"):
            hook = getattr(self._hooks, name, None)
            if hook is None or hook.entity_hooks or hook.extra_hooks:
                return None
        return fused

    def _next_due(self, updater) -> float:
        due = float("inf")
        for enabled in updater._enabled_list:
            sched = enabled.update_schedule
            if sched and sched[0][0] < due:
                due = sched[0][0]
        return due

    def step(self, action):
        """Advance one control step (see the module docstring); returns a ``dm_env.TimeStep``."""
        if self._reset_next_step:
            self._reset_next_step = False
            return self.reset()
        hooks = self._hooks
        proxy = self._physics_proxy
        rs = self._random_state
        updater = self._observation_updater
        hooks.before_step(proxy, action, rs)
        updater.prepare_for_next_control_step()
        m, d = self._physics.model.ptr, self._physics.data.ptr
        n = self._n_sub_steps
        lean = hasattr(updater, "_enabled_list") and hasattr(updater, "_step_counter")
        due = self._next_due(updater) if lean else 0.0
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        before, after = hooks.before_substep, hooks.after_substep
        fused = self._fused_substep()
        try:
            with self._physics.check_invalid_state():
                for i in range(n):
                    if fused is not None:
                        fused()
                    else:
                        before(proxy, action, rs)
                        step2(m, d)
                        step1(m, d)
                        after(proxy, rs)
                    if i < n - 1:
                        if not lean:
                            updater.update()
                        elif updater._step_counter + 1 >= due:
                            updater.update()
                            due = self._next_due(updater)
                        else:
                            updater._step_counter += 1
            divergent = False
        except control.PhysicsError as exc:
            if not self._raise_exception_on_physics_error:
                divergent = True
                mark = getattr(self._task, "mark_diverged", None)
                if mark is not None:
                    mark(str(exc))
            else:
                raise
        hooks.after_step(proxy, rs)
        updater.update()
        if not divergent:
            reward = self._task.get_reward(proxy)
            discount = self._task.get_discount(proxy)
            terminating = self._task.should_terminate_episode(proxy) or self._physics.time() >= self._time_limit
        else:
            reward, discount, terminating = 0.0, 0.0, True
        obs = updater.get_observation()
        if not terminating:
            return dm_env.TimeStep(dm_env.StepType.MID, reward, discount, obs)
        self._reset_next_step = True
        return dm_env.TimeStep(dm_env.StepType.LAST, reward, discount, obs)
