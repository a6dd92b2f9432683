"""Process pools that stop when the work is stopped.

A :class:`concurrent.futures.ProcessPoolExecutor` left by an exception waits for every task it
was given (``shutdown(wait=True)``): a Ctrl-C or ``kill`` then stops nothing until the whole pool
is through. :class:`StoppablePool` hands out a few tasks at a time and, when the block is left by
an exception (a stop signal: :class:`~looming.errors.Stopped`), kills its workers at once and
cancels the rest; the results already handed back are the caller's to keep.

The workers leave SIGINT and SIGHUP to the driver (:func:`quiet_worker`): a Ctrl-C or a closed
terminal reaches the whole process group, and a worker that stopped by itself would report an
interrupted task as its result. SIGTERM keeps its default (a worker killed with it dies).
"""

from __future__ import annotations

import contextlib
import itertools
import os
import signal
import sys
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, TypeVar

T = TypeVar("T")
#: prctl(2): the signal a process gets when its parent dies.
_PR_SET_PDEATHSIG = 1


def window(workers: int) -> int:
    """Tasks handed out at a time: enough to keep every worker busy while results travel back,
    few enough that a million tasks hold only these in memory and in the queue."""
    return 2 * workers + 8


def quiet_worker(driver_pid: int | None = None) -> None:
    """A pool worker's initializer: SIGINT and SIGHUP are the driver's to handle; SIGTERM kills
    (its default, also when the worker was forked from a process that handles it); and on Linux
    the worker is killed when the driver dies (``PR_SET_PDEATHSIG``), so a driver killed with
    ``kill -9`` leaves no worker flying on (``driver_pid``: the driver's process id, to tell
    whether it died before this worker got here)."""
    for name in ("SIGINT", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):  # no libc prctl: the worker outlives a kill -9
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL))
    if driver_pid is not None and os.getppid() != driver_pid:  # the driver died already
        os._exit(1)


def kill_workers(pool: ProcessPoolExecutor) -> None:
    """End every worker process of ``pool`` now (SIGKILL: a worker deep in a task does not
    finish it first)."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            proc.kill()


class StoppablePool:
    """A process pool of ``workers`` that stops at once when its block is left by an exception.

    >>> with StoppablePool(2) as pool:                        # doctest: +SKIP
    ...     for job, future in pool.as_done(work, jobs):
    ...         keep(job, future.result())

    ``mp_context``: a :mod:`multiprocessing` context (``spawn`` for a fresh interpreter per
    worker); ``initializer`` runs in each worker after :func:`quiet_worker`.
    """

    def __init__(self, workers: int, mp_context: Any = None,
                 initializer: Callable[[], None] | None = None) -> None:
        self.workers = max(1, int(workers))
        self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=mp_context,
                                         initializer=_init,
                                         initargs=(initializer, os.getpid()))

    def as_done(self, fn: Callable[[T], Any], jobs: Iterable[T]) -> Iterator[tuple[T, Future[Any]]]:
        """``(job, future)`` for each job as it finishes (not in order), with at most
        :func:`window` jobs submitted at a time."""
        queue = iter(jobs)
        pending: dict[Future[Any], T] = {}
        for job in itertools.islice(queue, window(self.workers)):
            pending[self._pool.submit(fn, job)] = job
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for job in itertools.islice(queue, len(done)):
                pending[self._pool.submit(fn, job)] = job
            for fut in done:
                yield pending.pop(fut), fut

    def __enter__(self) -> StoppablePool:
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc is not None:
            kill_workers(self._pool)
        self._pool.shutdown(wait=True, cancel_futures=True)


def _init(extra: Callable[[], None] | None, driver_pid: int) -> None:
    quiet_worker(driver_pid)
    if extra is not None:
        extra()
