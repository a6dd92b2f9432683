"""The thesis's flight experiments (Section 5.3) in the simulator: three scenarios under the four
modes, tabulated beside the thesis's Tables 5.5, 5.7 and 5.9 (runs, obstacles avoided).

Runs are independent, so they go to a process pool (each worker has its own Panda3D engine).
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from looming.config import Config, Mode, from_dict, to_dict
from looming.sim import runner
from looming.sim.plots import paths_png
from looming.sim.scenario import load

log = logging.getLogger(__name__)

EXPERIMENTS = (
    ("single-tree", "Experiment 1: single narrow obstacle", "Table 5.5"),
    ("two-trees", "Experiment 2: two narrow obstacles", "Table 5.7"),
    ("two-cars", "Experiment 3: two wide obstacles", "Table 5.9"),
)
MODES = (Mode.PROPOSED, Mode.NO_FOREGROUND, Mode.FLOW_ONLY, Mode.TEMPLATE_ONLY)

#: The thesis's obstacles avoided in 5 runs (Tables 5.5, 5.7, 5.9).
THESIS = {
    "single-tree": {"proposed": 5, "no-foreground": 2, "flow-only": 5, "template-only": 4},
    "two-trees": {"proposed": 10, "no-foreground": 2, "flow-only": 10, "template-only": 7},
    "two-cars": {"proposed": 8, "no-foreground": 2, "flow-only": 5, "template-only": 0},
}
THESIS_RUNS = 5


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
    res = runner.fly(sc, job.run, job.seed, job.mode, from_dict(job.config))
    return job.scenario, job.mode, res.to_json()


def run_experiments(runs: int = 5, out: str | Path | None = None, seed: int | None = None,
                    config: Config | None = None, workers: int | None = None,
                    scenarios: tuple[str, ...] | None = None, modes: tuple[Mode, ...] = MODES,
                    progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Fly every experiment under every mode; write ``experiments.json``/``.md`` and path plots
    to ``out`` when given. ``progress(done, total)`` is called after each run."""
    cfg = to_dict(config or Config())
    names = scenarios or tuple(e[0] for e in EXPERIMENTS)
    jobs = [_Job(s, m.value, k, seed, cfg) for s in names for m in modes for k in range(runs)]
    workers = workers or min(2, os.cpu_count() or 1)
    results: dict[str, dict[str, list[dict[str, Any]]]] = {
        s: {m.value: [] for m in modes} for s in names}
    t0 = time.perf_counter()
    done = 0
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for s, m, r in pool.map(_fly, jobs):
                results[s][m].append(r)
                done += 1
                if progress:
                    progress(done, len(jobs))
    else:
        for job in jobs:
            s, m, r = _fly(job)
            results[s][m].append(r)
            done += 1
            if progress:
                progress(done, len(jobs))
    wall = time.perf_counter() - t0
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
            })
    report = {"runs_per_cell": runs, "seed": seed, "wall_time_s": round(wall, 1),
              "workers": workers, "table": table, "results": results}
    if out is not None:
        write(report, Path(out))
    return report


def markdown(report: dict[str, Any]) -> str:
    """The tables in the thesis's form, with the thesis's numbers beside ours."""
    lines = ["# Flight experiments in the simulator (thesis Section 5.3)", ""]
    titles = {e[0]: (e[1], e[2]) for e in EXPERIMENTS}
    names = list(dict.fromkeys(row["experiment"] for row in report["table"]))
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
    lines.append(f"Wall time: {report['wall_time_s']} s with {report['workers']} worker(s).")
    return "\n".join(lines) + "\n"


def write(report: dict[str, Any], out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "experiments.json").write_text(json.dumps(report, indent=1), encoding="utf-8")
    (out / "experiments.md").write_text(markdown(report), encoding="utf-8")
    for s, by_mode in report["results"].items():
        sc = load(s)
        for m, rs in by_mode.items():
            if rs:
                paths_png(out / f"paths_{s}_{m}.png", sc, rs, f"{s}, {m}")
        if "proposed" in by_mode and by_mode["proposed"]:
            paths_png(out / f"paths_{s}.png", sc, by_mode["proposed"], f"{s}, proposed")
