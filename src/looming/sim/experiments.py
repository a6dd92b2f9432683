"""The thesis's flight experiments (Section 5.3) in the simulator: three scenarios under the four
modes, tabulated beside the thesis's Tables 5.5, 5.7 and 5.9 (runs, obstacles avoided); and the
worlds that real flights meet (:data:`WORLDS`), in one table of success rate, obstacles avoided,
collisions, median detour and false avoidances (``suite = "all"``).

Runs are independent, so they go to a process pool (each worker has its own Panda3D engine).
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from looming.config import Config, Mode, from_dict, to_dict
from looming.errors import LoomingError, OutputError, cause, ended_by
from looming.outputs import prepare_dir, write_json
from looming.pool import StoppablePool
from looming.sim import runner
from looming.sim.metrics import flight_costs
from looming.sim.plots import paths_png
from looming.sim.scenario import load

log = logging.getLogger(__name__)

EXPERIMENTS = (
    ("single-tree", "Experiment 1: single narrow obstacle", "Table 5.5"),
    ("two-trees", "Experiment 2: two narrow obstacles", "Table 5.7"),
    ("two-cars", "Experiment 3: two wide obstacles", "Table 5.9"),
)
#: The worlds beyond the thesis's park (docs/simulator.md): what real flights meet.
WORLDS = ("street", "crossing", "pulling-out", "wall-gap", "hedge", "pole", "white-wall",
          "clutter", "gusty-trees")
#: Experiment 1 with each fault of docs/simulator.md "Faults", through the real fail-safe; the
#: fault-free single-tree first, as the reference.
FAULTS = ("single-tree", "faults-drop", "faults-stall", "faults-latency", "faults-frozen",
          "faults-black", "faults-white", "faults-exposure", "faults-pipeline", "faults-link")
SUITES = {"thesis": tuple(e[0] for e in EXPERIMENTS), "worlds": WORLDS,
          "all": tuple(e[0] for e in EXPERIMENTS) + WORLDS, "faults": FAULTS}
MODES = (Mode.PROPOSED, Mode.NO_FOREGROUND, Mode.FLOW_ONLY, Mode.TEMPLATE_ONLY)

#: The thesis's obstacles avoided in 5 runs (Tables 5.5, 5.7, 5.9).
THESIS = {
    "single-tree": {"proposed": 5, "no-foreground": 2, "flow-only": 5, "template-only": 4},
    "two-trees": {"proposed": 10, "no-foreground": 2, "flow-only": 10, "template-only": 7},
    "two-cars": {"proposed": 8, "no-foreground": 2, "flow-only": 5, "template-only": 0},
}
THESIS_RUNS = 5
#: what ``looming experiments`` writes; an earlier run's files are removed first.
EXPERIMENT_OUTPUTS = ("experiments.json", "experiments.md", "paths_*.png")


@dataclass(frozen=True)
class _Job:
    scenario: str
    mode: str
    run: int
    seed: int | None
    config: dict[str, Any]


def _fly(job: _Job) -> tuple[str, str, dict[str, Any]]:
    import cv2

    cv2.setNumThreads(1)
    sc = load(job.scenario)
    res = runner.fly(sc, job.run, job.seed, job.mode, from_dict(job.config)).to_json()
    res.update(flight_costs(sc, res, job.seed))
    res["seed_arg"] = job.seed
    return job.scenario, job.mode, res


def _fly_numbered(item: tuple[int, _Job]) -> tuple[str, str, dict[str, Any]]:
    return _fly(item[1])


def run_experiments(runs: int = 5, out: str | Path | None = None, seed: int | None = None,
                    config: Config | None = None, workers: int | None = None,
                    scenarios: tuple[str, ...] | None = None, modes: tuple[Mode, ...] = MODES,
                    progress: Callable[[int, int], None] | None = None,
                    seeds: tuple[int | None, ...] | None = None) -> dict[str, Any]:
    """Fly every experiment under every mode; write ``experiments.json``/``.md`` and path plots
    to ``out`` when given. ``progress(done, total)`` is called after each run. ``seeds`` flies
    ``runs`` runs with each seed (``None``: the scenario's own); default ``(seed,)``.

    Stopped (a stop signal, :class:`~looming.errors.Stopped`) or failed part of the way, it
    writes the runs that finished, with ``ended`` (``SIGINT``, ``SIGTERM``, ``SIGHUP``,
    ``error``) and ``runs_done`` of ``runs_planned``, then lets the exception go on; the pool's
    workers are stopped at once."""
    base = config or Config()
    cfg = to_dict(base)
    names = scenarios or tuple(e[0] for e in EXPERIMENTS)
    seed_list = seeds if seeds else (seed,)
    jobs = [_Job(s, m.value, k, sd, cfg) for s in names for m in modes for sd in seed_list
            for k in range(runs)]
    workers = workers or min(2, os.cpu_count() or 1)
    folder = prepare_dir(out, EXPERIMENT_OUTPUTS) if out is not None else None
    t0 = time.perf_counter()
    finished: dict[int, dict[str, Any]] = {}  # job number -> its run

    def report_of(ended: str) -> dict[str, Any]:
        results: dict[str, dict[str, list[dict[str, Any]]]] = {
            s: {m.value: [] for m in modes} for s in names}
        for i in sorted(finished):  # in the jobs' order, whatever order they finished in
            results[jobs[i].scenario][jobs[i].mode].append(finished[i])
        return {"runs_per_cell": runs, "seed": seed, "strategy": base.decision.strategy,
                "space": base.space.enabled,
                "wall_time_s": round(time.perf_counter() - t0, 1), "workers": workers,
                "ended": ended, "runs_planned": len(jobs), "runs_done": len(finished),
                "table": _table(names, modes, results), "results": results}

    written = {"at": -1e9, "cost": 0.0}

    def done(i: int, run: dict[str, Any]) -> None:
        finished[i] = run
        # the runs so far, on disk (a crash or kill -9 keeps them): after the first run, then
        # at most every 2 s, and never more than a tenth of the time (the file grows)
        now = time.perf_counter()
        if folder is not None and now - written["at"] >= max(2.0, 10 * written["cost"]):
            write_json(folder / "experiments.json", report_of("running"))
            written.update(at=now, cost=time.perf_counter() - now)
        if progress:
            progress(len(finished), len(jobs))

    failure: BaseException | None = None
    try:
        if workers > 1:
            # a stop signal kills the workers at once; the runs handed back are kept
            with StoppablePool(workers) as pool:
                for (i, _), fut in pool.as_done(_fly_numbered, list(enumerate(jobs))):
                    done(i, fut.result()[2])
        else:
            for i, job in enumerate(jobs):
                done(i, _fly(job)[2])
    except BaseException as exc:  # a stop signal or an error: the finished runs are written
        failure = exc
    report = report_of(ended_by(failure))
    if isinstance(failure, LoomingError):
        report["error"] = str(failure)
    if folder is not None:
        try:
            write(report, folder)
        except LoomingError:
            if failure is None:
                raise
            log.error("%s could not be written", folder / "experiments.json")
    if failure is not None:
        raise failure
    return report


def _table(names: tuple[str, ...], modes: tuple[Mode, ...],
           results: dict[str, dict[str, list[dict[str, Any]]]]) -> list[dict[str, Any]]:
    table = []
    for s in names:
        for m in modes:
            rs = results[s][m.value]
            table.append({
                "experiment": s, "mode": m.value, "runs": len(rs),
                "obstacles_avoided": sum(r["obstacles_avoided"] for r in rs),
                "obstacles_total": sum(r["obstacles_total"] for r in rs),
                "successes": sum(r["success"] for r in rs),
                "collisions": sum(r["end"] == "collision" for r in rs),
                "timeouts": sum(r["end"] == "timeout" for r in rs),
                "thesis_runs": THESIS_RUNS, "thesis_obstacles_avoided": THESIS[s][m.value]
                if s in THESIS else None,
                **_costs(rs), **_failsafe(rs, s),
            })
    return table


def _median(xs: list[float]) -> float | None:
    xs = sorted(xs)
    n = len(xs)
    return round((xs[(n - 1) // 2] + xs[n // 2]) / 2, 3) if n else None


def _failsafe(rs: list[dict[str, Any]], scenario: str) -> dict[str, Any]:
    """The fail-safe's part: landings, and how long after the scenario's first fault it first
    hovered and landed (medians over the runs where it did), s."""
    start = load(scenario).faults
    t0 = min((f.start_s for f in start), default=None)
    fs = [r.get("failsafe", {}) for r in rs]
    hover = []  # the first hover at or after the fault's start (a landing at the goal is none)
    for f in fs:
        t = next((c[0] for c in f.get("health_changes", []) if t0 is not None
                  and c[0] >= t0 - 1e-6 and c[1] in ("stale", "perception-error", "link-lost")),
                 None)
        if t is not None:
            hover.append(t - t0)
    landed = [r["failsafe"]["landed_at_s"] - t0 for r in rs
              if t0 is not None and r["end"] == "landed" and r["failsafe"].get("landed_at_s")]
    return {"fault_start_s": t0, "landings": sum(r["end"] == "landed" for r in rs),
            "hover_after_fault_s": _median(hover), "land_after_fault_s": _median(landed),
            "perception_errors": sum(f.get("perception_errors", 0) for f in fs),
            "repeated_frames": sum(f.get("repeated_frames", 0) for f in fs),
            "blank_frames": sum(f.get("blank_frames", 0) for f in fs)}


def faults_markdown(report: dict[str, Any]) -> str:
    """The fault suite's table: outcome per scenario, and when the fail-safe acted."""
    lines = ["| Scenario | Mode | Flights | Reached goal | Landed (fail-safe) | Collisions | "
             "Obstacles avoided | Hover after the fault (median s) | Landed after the fault "
             "(median s) | Pipeline errors | Repeated frames | Blank frames |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def s(x: float | None) -> str:
        return "" if x is None else f"{x:.2f}"

    for row in report["table"]:
        if row["experiment"] not in FAULTS:
            continue
        lines.append(
            f"| {row['experiment']} | {row['mode']} | {row['runs']} | {row['successes']} | "
            f"{row['landings']} | {row['collisions']} | {row['obstacles_avoided']}/"
            f"{row['obstacles_total']} | {s(row['hover_after_fault_s'])} | "
            f"{s(row['land_after_fault_s'])} | {row['perception_errors']} | "
            f"{row['repeated_frames']} | {row['blank_frames']} |")
    return "\n".join(lines) + "\n"


def _costs(rs: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(rs)
    dist = sum(r.get("distance_m", 0.0) for r in rs)
    false = sum(r.get("false_avoidances", 0) for r in rs)
    detours = sorted(r.get("detour_m", 0.0) for r in rs)
    mid = (detours[(n - 1) // 2] + detours[n // 2]) / 2 if n else 0.0
    return {"success_rate": round(sum(r["success"] for r in rs) / n, 4) if n else 0.0,
            "median_detour_m": round(mid, 2), "avoidances": sum(r.get("avoidances", 0) for r in rs),
            "false_avoidances": false, "distance_m": round(dist, 1),
            "obstacles_in_reach": sum(r.get("obstacles_in_reach", r["obstacles_total"]) for r in rs),
            "false_per_100m": round(100.0 * false / dist, 2) if dist > 0 else 0.0}


def table_markdown(report: dict[str, Any]) -> str:
    """One table of every scenario and mode: success rate, obstacles avoided, collisions,
    timeouts, median detour and false avoidances (per 100 m flown)."""
    lines = ["| Scenario | Mode | Flights | Reached goal | Obstacles avoided | Collisions | "
             "Timeouts | Median detour (m) | False avoidances | per 100 m |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in report["table"]:
        lines.append(
            f"| {row['experiment']} | {row['mode']} | {row['runs']} | "
            f"{100 * row['success_rate']:.0f} % | {row['obstacles_avoided']}/{row['obstacles_in_reach']}"
            f" | {row['collisions']} | {row['timeouts']} | {row['median_detour_m']:.2f} | "
            f"{row['false_avoidances']} | {row['false_per_100m']:.1f} |")
    by_mode: dict[str, list[dict[str, Any]]] = {}
    for row in report["table"]:
        if row["experiment"] in WORLDS:
            by_mode.setdefault(row["mode"], []).append(row)
    for m, rows in by_mode.items():
        n = sum(r["runs"] for r in rows)
        ok = sum(round(r["success_rate"] * r["runs"]) for r in rows)
        lines.append(f"| **all new worlds** | {m} | {n} | {100 * ok / max(1, n):.0f} % | "
                     f"{sum(r['obstacles_avoided'] for r in rows)}/"
                     f"{sum(r['obstacles_in_reach'] for r in rows)} | "
                     f"{sum(r['collisions'] for r in rows)} | {sum(r['timeouts'] for r in rows)}"
                     " | | "
                     f"{sum(r['false_avoidances'] for r in rows)} | |")
    return "\n".join(lines) + "\n"


def markdown(report: dict[str, Any]) -> str:
    """The tables in the thesis's form, with the thesis's numbers beside ours, then the table of
    every scenario (:func:`table_markdown`)."""
    lines = ["# Flight experiments in the simulator (thesis Section 5.3)", ""]
    titles = {e[0]: (e[1], e[2]) for e in EXPERIMENTS}
    names = [s for s in dict.fromkeys(row["experiment"] for row in report["table"])
             if s in titles]
    for s in names:
        title, ref = titles.get(s, (s, ""))
        lines += [f"## {title} (`{s}`, thesis {ref})", "",
                  "| Method | Number of runs | Obstacles avoided | of | Reached goal | Thesis: runs | Thesis: obstacles avoided |",
                  "|---|---|---|---|---|---|---|"]
        for row in report["table"]:
            if row["experiment"] != s:
                continue
            th = row["thesis_obstacles_avoided"]
            lines.append(f"| {row['mode']} | {row['runs']} | {row['obstacles_avoided']} | "
                         f"{row['obstacles_total']} | {row['successes']} | {row['thesis_runs']} | "
                         f"{'' if th is None else th} |")
        lines += ["", f"![paths](paths_{s}.png)", ""]
    if any(row["experiment"] in FAULTS[1:] for row in report["table"]):
        lines += ["# Faults (through the fail-safe)", "", faults_markdown(report)]
    lines += ["# Every scenario", "", table_markdown(report)]
    if "strategy" in report:
        space = "on" if report.get("space") else "off"
        lines.append(f"Controller: `{report['strategy']}` (decision.strategy), the space stage "
                     f"{space}.")
    lines.append(f"Wall time: {report['wall_time_s']} s with {report['workers']} worker(s).")
    return "\n".join(lines) + "\n"


def write(report: dict[str, Any], out: Path) -> None:
    """``experiments.json`` and ``.md`` (each replaced whole) and the path plots."""
    write_json(out / "experiments.json", report)
    md = out / "experiments.md"
    tmp = md.with_name(f".{md.name}.tmp")
    try:
        tmp.write_text(markdown(report), encoding="utf-8")
        os.replace(tmp, md)
    except OSError as exc:
        raise OutputError(f"cannot write {md}: {cause(exc)}") from None
    for s, by_mode in report["results"].items():
        sc = load(s)
        for m, rs in by_mode.items():
            if rs:
                paths_png(out / f"paths_{s}_{m}.png", sc, rs, f"{s}, {m}")
        if "proposed" in by_mode and by_mode["proposed"]:
            paths_png(out / f"paths_{s}.png", sc, by_mode["proposed"], f"{s}, proposed")
