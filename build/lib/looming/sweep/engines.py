"""Where the tasks run. Every engine calls :func:`~looming.sweep.tasks.run_task` on each task
and hands each record back as soon as it finishes; only the place differs:

* :class:`SerialEngine`: in this process, one task after another;
* :class:`ProcessEngine` (the default): a pool of local processes, one per core;
* :class:`RayEngine`: Ray tasks, on a local Ray instance it starts or on an existing cluster.
"""

from __future__ import annotations

import itertools
import logging
import multiprocessing
import os
import time
from collections.abc import Callable
from typing import Any

from looming.errors import LoomingError, require
from looming.pool import StoppablePool, window
from looming.sweep.tasks import failure, run_task

log = logging.getLogger(__name__)

OnRecord = Callable[[dict[str, Any]], None]


def _init_worker() -> None:
    # each worker is one core: keep the numeric libraries from starting threads of their own
    # (the stop signals are the driver's: looming.pool.quiet_worker)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


class SerialEngine:
    """Every task in this process, in order (``--workers 1``)."""

    name = "serial"

    def __init__(self) -> None:
        self.workers = 1
        self.startup_s = 0.0

    def run(self, tasks: list[dict[str, Any]], on_record: OnRecord) -> None:
        for task in tasks:
            on_record(run_task(task))


class ProcessEngine:
    """A pool of ``workers`` local processes (default: every core), started fresh (``spawn``)."""

    name = "processes"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or os.cpu_count() or 1
        self.startup_s = 0.0

    def run(self, tasks: list[dict[str, Any]], on_record: OnRecord) -> None:
        if not tasks:
            return
        t0 = time.perf_counter()
        ctx = multiprocessing.get_context("spawn")
        # a stop signal kills the workers at once: the running tasks are lost (a rerun does
        # them), the stored ones are kept
        with StoppablePool(min(self.workers, len(tasks)), mp_context=ctx,
                           initializer=_init_worker) as pool:
            results = pool.as_done(run_task, tasks)
            self.startup_s = time.perf_counter() - t0
            for task, fut in results:
                try:
                    rec = fut.result()
                except Exception as exc:  # the worker died (a crash, the OOM killer)
                    rec = failure(task, f"the worker process died: {type(exc).__name__}: "
                                  f"{exc}")
                on_record(rec)


class RayEngine:
    """Ray tasks (one CPU each): on a local instance of ``workers`` CPUs (default: every core),
    or on the cluster at ``address`` (``auto``, ``HOST:6379`` or ``ray://HOST:10001``)."""

    name = "ray"

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        self.address = address
        self.workers = workers
        self.startup_s = 0.0

    def run(self, tasks: list[dict[str, Any]], on_record: OnRecord) -> None:
        ray = require("ray", "ray", "cluster", "looming sweep --ray")
        t0 = time.perf_counter()
        try:
            if self.address:
                ray.init(address=self.address, logging_level=logging.WARNING,
                         log_to_driver=False)
            else:
                # Ray lowers its workers' priority by 15 (nice) by default: on a shared machine
                # the sweep's tasks would then yield to everything else, the driver included
                os.environ.setdefault("RAY_worker_niceness", "0")
                ray.init(num_cpus=self.workers or os.cpu_count() or 1, include_dashboard=False,
                         logging_level=logging.WARNING, log_to_driver=False)
        except (ConnectionError, RuntimeError, ValueError, OSError) as exc:
            where = f"join the Ray cluster at {self.address}" if self.address else \
                "start a local Ray instance"
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise LoomingError(f"cannot {where}: {first}") from None
        try:
            self.workers = int(ray.cluster_resources().get("CPU", 1))
            remote = ray.remote(num_cpus=1, max_retries=0)(run_task)
            queue = iter(tasks)
            pending = {remote.remote(t): t for t in itertools.islice(queue, window(self.workers))}
            self.startup_s = time.perf_counter() - t0
            while pending:
                done, _ = ray.wait(list(pending), num_returns=min(len(pending), 16),
                                   timeout=0.5)
                for t in itertools.islice(queue, len(done)):
                    pending[remote.remote(t)] = t
                for ref in done:
                    task = pending.pop(ref)
                    try:
                        rec = ray.get(ref)
                    except Exception as exc:  # a worker or a node was lost
                        rec = failure(task, f"Ray could not run the task: {type(exc).__name__}: "
                                      f"{exc}")
                    on_record(rec)
        finally:
            ray.shutdown()


def make(workers: int | None = None, ray: bool = False, ray_address: str | None = None
         ) -> SerialEngine | ProcessEngine | RayEngine:
    """The engine the command line asks for."""
    if ray or ray_address:
        return RayEngine(ray_address, workers)
    if workers == 1:
        return SerialEngine()
    return ProcessEngine(workers)
