"""dm-control task suites for the FMAV (hover and manoeuvre), in dm-control suite style.

Usage::

    from fmav_mujoco import tasks
    env = tasks.load("fmav", "hover_still", task_kwargs={"random": 0, "aero": "quasi_steady"})
    ts = env.reset()

``load(domain, task, task_kwargs=None, environment_kwargs=None)``: ``task_kwargs`` may hold
``time_limit`` (s), ``random`` (seed or ``np.random.RandomState``) and any task argument (aero tier,
structure model, action interface, sensor options: see :mod:`.base` and :mod:`.fmav`);
``environment_kwargs`` go to ``composer.Environment``.

Collections: ``SUITE`` (per domain, dm-control ``TaggedTasks``), ``ALL_TASKS`` ((domain, task) pairs),
``TASKS_BY_DOMAIN``, and by tag ``HOVER``, ``MANOEUVRE``, ``BENCHMARKING``, ``INDOOR``, ``CI`` (the
5-wingbeat variants used by the test suite).
"""

from __future__ import annotations

import collections

from . import fmav

__all__ = ["load", "SUITE", "ALL_TASKS", "TASKS_BY_DOMAIN", "HOVER", "MANOEUVRE", "BENCHMARKING", "INDOOR", "CI",
           "DOMAINS"]

DOMAINS = {"fmav": fmav}
#: domain name -> its TaggedTasks
SUITE = {name: module.SUITE for name, module in DOMAINS.items()}


def _tagged(tag: str) -> tuple:
    return tuple((d, t) for d, s in SUITE.items() for t in s.tagged(tag))


ALL_TASKS = tuple((d, t) for d, s in SUITE.items() for t in s)
TASKS_BY_DOMAIN = collections.OrderedDict((d, tuple(s)) for d, s in SUITE.items())
HOVER = _tagged("hover")
MANOEUVRE = _tagged("manoeuvre")
BENCHMARKING = _tagged("benchmarking")
INDOOR = _tagged("indoor")
CI = _tagged("ci")


def load(domain: str, task: str, task_kwargs: dict | None = None, environment_kwargs: dict | None = None):
    """Build a task environment (``composer.Environment``).

    Args:
        domain: domain name (``"fmav"``).
        task: task name (``"hover_still"``, ..., or a ``*_ci`` variant).
        task_kwargs: ``time_limit``, ``random`` and task arguments.
        environment_kwargs: extra ``composer.Environment`` arguments.

    Raises:
        ValueError: unknown domain or task (the message lists what exists).
        TypeError: unknown task kwargs (the message lists the accepted ones).
    """
    if domain not in SUITE:
        raise ValueError(f"unknown domain {domain!r}; available domains: {sorted(SUITE)}")
    if task not in SUITE[domain]:
        raise ValueError(f"unknown task {task!r} in domain {domain!r}; available tasks: {sorted(SUITE[domain])}")
    kwargs = dict(task_kwargs or {})
    if environment_kwargs is not None:
        kwargs["environment_kwargs"] = environment_kwargs
    return SUITE[domain][task](**kwargs)
