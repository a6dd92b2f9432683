"""Closed-loop check of a setting: proposed mode, the three thesis experiments x RUNS runs x seeds.

    .venv/bin/python scripts/closed_loop.py [stage.key=value ...]
    SEEDS=d,7,3,11,5,13 RUNS=5 WORKERS=2 .venv/bin/python scripts/closed_loop.py foreground.model_sampling=all

Prints the obstacles avoided per scenario and seed ("d" = the scenario's own seed) and the total,
then the runs that did not avoid everything. This is how docs/performance.md and docs/eval.md
compare settings over 100-150 flights: single flights are chaotic, so judge a change on totals
(a difference of 1-2 in 50 is noise).
"""

from __future__ import annotations

import os
import sys
from concurrent.futures import ProcessPoolExecutor

SCENARIOS = ("single-tree", "two-trees", "two-cars")


def _fly(job: tuple[str, int | None, int, list[str]]) -> tuple[str, int | None, int, int, int, str]:
    name, seed, run, overrides = job
    import cv2

    from looming.config import Config, apply_overrides
    from looming.sim.runner import fly
    from looming.sim.scenario import load

    cv2.setNumThreads(1)
    cfg = apply_overrides(Config(), overrides) if overrides else Config()
    r = fly(load(name), run, seed, "proposed", cfg, None)
    return name, seed, run, r.obstacles_avoided, r.obstacles_total, r.end


def main(argv: list[str]) -> int:
    seeds = [None if s == "d" else int(s) for s in os.environ.get("SEEDS", "d,7").split(",")]
    runs = int(os.environ.get("RUNS", "5"))
    workers = int(os.environ.get("WORKERS", "2"))
    jobs = [(n, s, k, argv) for s in seeds for n in SCENARIOS for k in range(runs)]
    with ProcessPoolExecutor(workers) as ex:
        results = list(ex.map(_fly, jobs))
    table: dict[tuple[str, int | None], list] = {}
    for name, seed, _run, avoided, total, end in results:
        row = table.setdefault((name, seed), [0, 0, []])
        row[0] += avoided
        row[1] += total
        row[2].append(end if avoided < total else "")
    cells = " ".join(f"{n}{'' if s is None else '@' + str(s)}:{a}/{t}"
                     for (n, s), (a, t, _) in table.items())
    print(" ".join(argv) or "defaults", "|", cells, "| total",
          sum(v[0] for v in table.values()), "/", sum(v[1] for v in table.values()))
    for (n, s), (a, t, ends) in table.items():
        if a < t:
            print("  ", n, "seed", "scenario" if s is None else s, "runs:", ends)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
