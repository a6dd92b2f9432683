"""A whole sweep: plan the tasks, skip those already stored, run the rest on an engine, store
each record as it comes, then write the tables and the plots (docs/sweep.md)."""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from looming.errors import ended_by
from looming.sweep.engines import ProcessEngine, RayEngine, SerialEngine
from looming.sweep.plots import axis_plots
from looming.sweep.spec import Spec
from looming.sweep.store import ResultStore, write_atomic
from looming.sweep.tables import markdown, summary_frame, task_frame, write_tables
from looming.sweep.tasks import code_version, plan

log = logging.getLogger(__name__)

Engine = SerialEngine | ProcessEngine | RayEngine


@dataclass
class SweepResult:
    """What a sweep did: ``planned`` tasks, ``skipped`` (stored before), ``ran``, ``failed``
    (of all planned, after this run), the tables and the wall time."""

    out: Path
    planned: int
    skipped: int
    ran: int
    failed: int
    wall_s: float
    summary: Any
    tasks: Any
    written: list[Path] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)


def _load() -> list[float]:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:  # pragma: no cover
        return []


def run_sweep(spec: Spec, out: str | Path, engine: Engine | None = None,
              on_record: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
              on_start: Callable[[int, int], None] | None = None,
              retry_failed: bool = True) -> SweepResult:
    """Run ``spec`` into ``out``; ``on_start(todo, skipped)`` is called before the first task and
    ``on_record(task, record)`` after each. Tasks stored ok (and failed ones when not
    ``retry_failed``) are not run again."""
    out = Path(out)
    engine = engine or ProcessEngine(spec.workers)
    tasks = plan(spec)
    by_key = {t["key"]: t for t in tasks}
    store = ResultStore(out)
    load_start = _load()
    with store:
        t0 = time.perf_counter()
        records = store.read()
        lines_before = store.count()
        done = {k for k, r in records.items()
                if r.get("status") == "ok" or (not retry_failed and r.get("status") == "failed")}
        todo = [t for t in tasks if t["key"] not in done]
        skipped = len(tasks) - len(todo)
        if on_start is not None:
            on_start(len(todo), skipped)
        ran = 0
        first_s: float | None = None

        def record(rec: dict[str, Any]) -> None:
            nonlocal ran, first_s
            if first_s is None:
                first_s = time.perf_counter() - t0
            task = by_key[rec["key"]]
            rec = {**rec, "engine": engine.name,
                   "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                   "task": {k: v for k, v in task.items() if k != "config"}}
            store.append(rec)
            records[rec["key"]] = rec
            ran += 1
            if on_record is not None:
                on_record(task, rec)

        stop: KeyboardInterrupt | None = None
        try:
            engine.run(todo, record)
        except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM, SIGHUP: write what is stored
            stop = exc
        wall = time.perf_counter() - t0
        # what the file holds, not what record() got through: a stop signal raised between a
        # record's fsync and the count would otherwise leave a stored record out of the tables
        records = store.read()
        ran = store.count() - lines_before
        meta = {"name": spec.name, "spec": str(spec.path), "code": code_version(),
                "engine": engine.name, "workers": engine.workers,
                "startup_s": round(engine.startup_s, 3),
                "first_result_s": None if first_s is None else round(first_s, 3),
                "planned": len(tasks),
                "skipped": skipped, "ran": ran, "wall_s": round(wall, 3),
                "load_start": load_start, "load_end": _load(), "cpus": os.cpu_count(),
                "interrupted": stop is not None, "ended": ended_by(stop),
                "finished": datetime.now(timezone.utc).isoformat(timespec="seconds")}
        df = task_frame(tasks, records, spec.axes)
        summary = summary_frame(df, spec.axes)
        plots = axis_plots(out, df, spec.axes)
        md = markdown(summary, df, spec.name, meta, plots, spec.axes)
        written = write_tables(out, df, summary, md)
        write_atomic(out / "sweep.json", (json.dumps(meta, indent=1) + "\n").encode())
        written += [out / "sweep.json", *(out / p for p in plots)]
    if stop is not None:
        raise stop
    failed = int((df["status"] == "failed").sum())
    return SweepResult(out, len(tasks), skipped, ran, failed, wall, summary, df, written, meta)
