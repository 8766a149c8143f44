"""Worker processes for commands that fan out (eval episodes, dataset kitchens, benchmarks).

Workers are spawned (never forked: a forked child of a process holding a GL context deadlocks) and
ignore SIGINT: Ctrl-C in a terminal reaches the whole process group, and only the parent should
react (print one line, exit 130, terminate the pool) instead of every worker printing a traceback.
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.pool
import signal


def ignore_interrupts() -> None:
    """Pool initializer: leave Ctrl-C to the parent, which terminates the pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def spawn_pool(processes: int) -> multiprocessing.pool.Pool:
    """A pool of ``processes`` spawned workers that ignore Ctrl-C (use as a context manager)."""
    return mp.get_context("spawn").Pool(processes, initializer=ignore_interrupts)


def run_jobs(fn, jobs: list, workers: int, on_done=None) -> None:
    """``fn`` on every job: over ``workers`` spawned processes (in this process for one worker), calling
    ``on_done(result)`` as each finishes (in completion order). ``fn`` must be picklable."""
    if jobs and workers > 1:
        with spawn_pool(min(workers, len(jobs))) as pool:  # spawned, Ctrl-C left to the parent
            for result in pool.imap_unordered(fn, jobs):
                if on_done is not None:
                    on_done(result)
        return
    for job in jobs:
        result = fn(job)
        if on_done is not None:
            on_done(result)
