"""The tasks of a sweep and the one function that runs a task, whatever the engine.

A task is a JSON-able dictionary: one flight (scenario, seed, run), one evaluation of one dataset,
or a probe (sleeps; measures an engine). Its ``key`` is a hash of everything its result depends
on: the code version (:func:`code_version`), the full configuration, the mode, the scenario's
content or the dataset's files, the seed and the run. Equal keys mean equal results.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import os
import socket
import sys
import time
import traceback
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

from looming.config import Mode, from_dict, to_dict
from looming.errors import LoomingError
from looming.sweep.spec import Setting, Spec

log = logging.getLogger(__name__)

#: Packages whose version is part of the code version (their results can differ between versions).
PINNED = ("numpy", "opencv-contrib-python-headless", "panda3d")
_PACKAGE = Path(__file__).resolve().parents[1]


#: Files of the package that cannot change a task's result (the command line, and how the sweep
#: schedules, stores and tabulates): not in the code version, so editing them recomputes nothing.
NOT_HASHED = ("_cli/", "sweep/engines.py", "sweep/store.py", "sweep/run.py", "sweep/tables.py",
              "sweep/plots.py")


@lru_cache(maxsize=1)
def code_version() -> str:
    """16 hex digits: a hash of every file of the ``looming`` package (sources, scenarios,
    textures, presets) but :data:`NOT_HASHED`, the Python version and the versions of
    :data:`PINNED`."""
    h = hashlib.sha256()
    for p in sorted(_PACKAGE.rglob("*")):
        rel = p.relative_to(_PACKAGE).as_posix()
        if rel.startswith(NOT_HASHED):
            continue
        if p.is_file() and "__pycache__" not in p.parts and p.suffix not in (".pyc", ".pyo"):
            h.update(rel.encode() + b"\0")
            h.update(p.read_bytes())
    h.update(f"python {sys.version_info.major}.{sys.version_info.minor}".encode())
    for name in PINNED:
        try:
            h.update(f"{name} {metadata.version(name)}".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{name} -".encode())
    return h.hexdigest()[:16]


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


@lru_cache(maxsize=64)
def scenario_digest(ref: str) -> str:
    """A hash of the scenario's content (not of its file name)."""
    from looming.sim.scenario import load

    sc = dataclasses.replace(load(ref), source="")
    return _digest(dataclasses.asdict(sc))


@lru_cache(maxsize=64)
def dataset_digest(folder: str) -> str:
    """A hash of every file in the dataset folder: relative names and contents."""
    h = hashlib.sha256()
    root = Path(folder)
    for p in sorted(root.rglob("*")):
        if p.is_file():
            h.update(p.relative_to(root).as_posix().encode() + b"\0")
            with p.open("rb") as f:
                for chunk in iter(lambda: f.read(1 << 20), b""):
                    h.update(chunk)
    return h.hexdigest()


def plan(spec: Spec) -> list[dict[str, Any]]:
    """Every task of the sweep, each with its ``key``; tasks with equal keys appear once."""
    code = code_version()
    tasks: list[dict[str, Any]] = []
    seen: set[str] = set()

    def add(task: dict[str, Any], target_digest: str, setting: Setting | None) -> None:
        hashed = {k: v for k, v in task.items() if k not in ("target", "setting")}
        task["key"] = _digest({"code": code, "target": target_digest, **hashed})[:24]
        task["code"] = code
        task["setting"] = setting.as_dict() if setting is not None else {}
        if task["key"] not in seen:
            seen.add(task["key"])
            tasks.append(task)

    for setting in spec.settings:
        cfg = to_dict(spec.config_for(setting))
        for mode in spec.modes:
            for sc in spec.scenarios:
                dig = scenario_digest(sc)
                for seed in spec.seeds:
                    for run in range(spec.runs):
                        add({"kind": "flight", "mode": mode.value, "config": cfg, "target": sc,
                             "seed": seed, "run": run}, dig, setting)
            for ev in spec.evals:
                groups = [ev.datasets] if ev.pooled else [(ds,) for ds in ev.datasets]
                for group in groups:
                    target = [str(d) for d in group]
                    add({"kind": ev.kind, "mode": mode.value, "config": cfg,
                         "target": target[0] if len(target) == 1 else target,
                         "options": dict(ev.options)},
                        "+".join(dataset_digest(d) for d in target), setting)
    for i in range(spec.probe_tasks):
        add({"kind": "probe", "index": i, "sleep_s": spec.probe_sleep_s}, "probe", None)
    return tasks


# ---------------------------------------------------------------------------------------------
# Running one task (in a worker: a process of the pool, a Ray worker, or the driver itself)


def _flight(task: dict[str, Any]) -> dict[str, Any]:
    from looming.sim.runner import fly
    from looming.sim.scenario import load

    r = fly(load(task["target"]), task["run"], task["seed"], task["mode"],
            from_dict(task["config"]))
    return flight_metrics(r.to_json())


def flight_metrics(r: dict[str, Any]) -> dict[str, Any]:
    """The figures of one flight (a :meth:`RunResult.to_json` dictionary) that a sweep keeps.

    ``detour_m``: metres flown beyond the straight line from the start to where the flight
    ended; ``max_offset_m``: the largest sideways distance from the start; ``avoid_fraction``:
    the share of processed frames whose command was not forward; ``first_avoid_s``: the time of
    the first such command (``None``: never)."""
    path = r.get("path") or []
    length, offset = 0.0, 0.0
    if len(path) >= 2:
        for a, b in zip(path, path[1:], strict=False):  # rows [t_s, x_m, y_m, ...]
            length += math.hypot(b[1] - a[1], b[2] - a[2])
        straight = math.hypot(path[-1][1] - path[0][1], path[-1][2] - path[0][2])
        offset = max(abs(p[2] - path[0][2]) for p in path)
        detour = max(0.0, length - straight)
    else:
        detour = 0.0
    commands = r.get("commands") or []
    avoid = [c for c in commands if c[1] != "forward"]
    return {
        "success": bool(r["success"]), "end": r["end"], "collided_with": r.get("collided_with"),
        "obstacles_avoided": int(r["obstacles_avoided"]),
        "obstacles_total": int(r["obstacles_total"]),
        "time_s": float(r["time_s"]), "min_clearance_m": r.get("min_clearance_m"),
        "path_m": round(length, 4), "detour_m": round(detour, 4),
        "max_offset_m": round(offset, 4), "frames": int(r.get("frames", 0)),
        "avoid_fraction": round(len(avoid) / len(commands), 4) if commands else 0.0,
        "first_avoid_s": float(avoid[0][0]) if avoid else None, "seed": r.get("seed"),
    }


def _evaluation(task: dict[str, Any]) -> dict[str, Any]:
    rep = evaluate(task["kind"], task["target"], from_dict(task["config"]), task["mode"],
                   **task.get("options", {}))
    if rep.plots:  # the sweep keeps the figures, not the pictures: free them in a long worker
        import matplotlib.pyplot as plt

        for _, fig in rep.plots:
            plt.close(fig)
    return {k: v for k, v in rep.overall.items()
            if isinstance(v, (int, float, str, bool)) or v is None}


def evaluate(kind: str, path: str | list[str], config: Any, mode: str, **options: Any) -> Any:
    """Run the evaluation ``kind`` on ``path`` (a list: collision datasets pooled); returns its
    :class:`~looming.eval.common.Report`."""
    m = Mode.parse(mode)
    roots: list[str | Path] = [path] if isinstance(path, str) else list(path)
    if kind == "collision":
        options = {"onsets": False, **options}  # a sweep keeps figures, not onset pictures
    from looming.eval.registry import evaluate as registered

    if kind != "collision" and len(roots) != 1:
        raise LoomingError(f"eval {kind} takes one dataset at a time, got {len(roots)}")
    return registered(kind, roots if kind == "collision" else roots[0], config, m, **options)


def _probe(task: dict[str, Any]) -> dict[str, Any]:
    if task["sleep_s"] > 0:
        time.sleep(task["sleep_s"])
    return {"index": task["index"]}


_RUNNERS = {"flight": _flight, "collision": _evaluation, "foreground": _evaluation,
            "tracking": _evaluation, "probe": _probe}


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """Run one task and return its record: ``status`` ok with ``result``, or failed with
    ``error`` (one line) and ``traceback``. Never raises for a task's own failure: a failure is
    a result. The same function runs in every engine."""
    t0, c0 = time.perf_counter(), time.process_time()
    rec: dict[str, Any] = {"key": task["key"], "host": socket.gethostname(), "pid": os.getpid()}
    try:
        import cv2

        cv2.setNumThreads(1)  # one task, one core: the engine gives the parallelism
        here = code_version()
        if task.get("code") not in (None, here):
            raise LoomingError(
                f"this worker runs looming code {here}, the sweep was planned with "
                f"{task['code']}: install the same looming on every node")
        rec["result"] = _RUNNERS[task["kind"]](task)
        rec["status"] = "ok"
    except Exception as exc:  # a task's failure is data, recorded with its message
        rec["status"] = "failed"
        rec["error"] = f"{type(exc).__name__}: {exc}".splitlines()[0][:500]
        rec["traceback"] = "".join(traceback.format_exception(exc)[-6:])[-4000:]
    rec["wall_s"] = round(time.perf_counter() - t0, 4)
    rec["cpu_s"] = round(time.process_time() - c0, 4)
    return rec


def failure(task: dict[str, Any], message: str) -> dict[str, Any]:
    """The record of a task that an engine could not run (a worker died, a node was lost)."""
    return {"key": task["key"], "status": "failed", "error": message.splitlines()[0][:500],
            "host": None, "pid": None, "wall_s": None, "cpu_s": None}
