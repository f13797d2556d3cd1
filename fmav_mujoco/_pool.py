"""Spawned worker processes for long jobs (sweeps, validation ensembles)."""

from __future__ import annotations

import multiprocessing
from typing import Any, Callable, Iterable


def ignore_sigint() -> None:
    """Worker initializer: Ctrl-C in a terminal reaches the whole process group; the parent handles it."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_spawned(func: Callable[[Any], Any], jobs: Iterable[Any], workers: int, on_result: Callable[[Any], None],
                initializer: Callable[[], None] = ignore_sigint) -> None:
    """``on_result(func(job))`` for every job, in order of completion, on ``workers`` spawned processes
    (no forked MuJoCo or numba state). ``func`` and ``initializer`` must be importable module-level
    functions. On any exception in this process (KeyboardInterrupt included) the workers are
    terminated before it propagates; a job is either handed to ``on_result`` whole or not at all."""
    jobs = list(jobs)
    ctx = multiprocessing.get_context("spawn")
    pool = ctx.Pool(processes=max(1, min(int(workers), len(jobs))), initializer=initializer)
    try:
        for result in pool.imap_unordered(func, jobs):
            on_result(result)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()
