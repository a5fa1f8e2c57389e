"""Worker processes for the analyses: one way to start them and to map tasks over them.

Workers are started with ``spawn`` (a fresh interpreter: nothing of the parent's Drake objects is
inherited, and what crosses the process boundary is plain data such as YAML text and arrays); a
script that uses them must guard its entry point with ``if __name__ == "__main__":`` (``python -m
twmr_drake`` and the ``twmr-drake`` script do).  :func:`process_map` returns the results in task
order, so deterministic tasks give the same results whatever the number of workers.
"""

import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager

__all__ = ["MAX_WORKERS", "check_workers", "spawn_pool", "process_pool", "process_map"]

#: The most worker processes any command or analysis starts (each imports pydrake: ~150 MB).
MAX_WORKERS = 32
#: How often a worker checks that the process that started it is still there [s].
PARENT_POLL = 1.0


def _exit_with_parent(parent: int) -> None:
    """Worker initializer: a daemon thread ends the worker once its parent is gone.  A parent
    killed outright (SIGKILL, or SIGTERM to it alone) would otherwise leave its workers running
    their queued tasks (an SOS certificate: minutes) with nobody to take the results.  A task
    that holds the GIL in C++ (one solver call) ends first."""

    def watch():
        while True:
            time.sleep(PARENT_POLL)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="twmr-parent-watch", daemon=True).start()


def check_workers(workers) -> int:
    """``workers`` if it is an integer in [1, :data:`MAX_WORKERS`], else a ValueError naming it."""
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"workers must be an integer in [1, {MAX_WORKERS}], got {workers!r}")
    return workers


def spawn_pool(workers: int) -> ProcessPoolExecutor:
    """A ``ProcessPoolExecutor`` of ``workers`` processes started with ``spawn`` (caller shuts
    it), each ending itself once this process is gone (:func:`_exit_with_parent`)."""
    check_workers(workers)
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_exit_with_parent,
        initargs=(os.getpid(),),
    )


@contextmanager
def process_pool(workers: int) -> Iterator[Executor | None]:
    """``with process_pool(n) as pool``: a :func:`spawn_pool` for n > 1, None (this process) for
    1."""
    if workers == 1:
        yield None
        return
    with spawn_pool(workers) as pool:
        yield pool


def process_map(
    fn: Callable, tasks: Sequence, workers: int = 1, *, pool: Executor | None = None
) -> Iterator:
    """The results ``fn(task)`` of ``tasks``, in task order, as they come (an iterator).

    Runs on ``pool``; without one, on a :func:`spawn_pool` of ``workers`` processes for the time of
    the iteration, or in this process when ``workers`` is 1 or there is at most one task.  ``fn``
    must be a module-level function (it is pickled by reference).
    """
    tasks = list(tasks)
    if pool is not None:
        yield from pool.map(fn, tasks)
    elif workers == 1 or len(tasks) <= 1:
        yield from map(fn, tasks)
    else:
        with spawn_pool(workers) as own:
            yield from own.map(fn, tasks)
