"""Wall time of one sweep on each engine, alternated, and the engines' per-task overhead.

    python benchmarks/sweep_engines.py sweeps/closed-loop.toml --rounds 1
    python benchmarks/sweep_engines.py --probe 200 --rounds 3       # trivial tasks: the overhead

Each run goes to a fresh folder (nothing is skipped). Prints one JSON object per run (engine,
workers, wall and start-up seconds, the tasks' summed wall and CPU seconds, the load average
before and after) and a Markdown table of the medians per engine. docs/sweep.md quotes it.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

from looming.sweep import ProcessEngine, RayEngine, SerialEngine, load, parse, run_sweep

ENGINES = {"serial": lambda w: SerialEngine(), "processes": ProcessEngine,
           "ray": lambda w: RayEngine(None, w)}


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("spec", nargs="?", help="a sweep file (default: --probe tasks only)")
    ap.add_argument("--probe", type=int, default=0, metavar="N",
                    help="instead of a sweep file: N tasks that do nothing")
    ap.add_argument("--sleep", type=float, default=0.0, help="seconds each probe task sleeps")
    ap.add_argument("--engines", default="serial,processes,ray")
    ap.add_argument("--workers", type=int, default=None, help="default: every core")
    ap.add_argument("--rounds", type=int, default=1)
    args = ap.parse_args(argv)
    if args.spec:
        spec = load(args.spec)
    else:
        spec = parse(f"[probe]\ntasks = {args.probe or 200}\nsleep_s = {args.sleep}\n",
                     "probe.toml")
    names = args.engines.split(",")
    runs: list[dict] = []
    for r in range(args.rounds):
        order = names if r % 2 == 0 else names[::-1]  # alternate: no engine always goes first
        for name in order:
            with tempfile.TemporaryDirectory(prefix=f"sweep-{name}-") as out:
                res = run_sweep(spec, Path(out), ENGINES[name](args.workers))
                t = res.tasks
                row = {"engine": name, "round": r, "workers": res.meta["workers"],
                       "tasks": res.ran, "failed": res.failed, "wall_s": round(res.wall_s, 3),
                       "startup_s": res.meta["startup_s"],
                       "first_result_s": res.meta["first_result_s"],
                       "task_wall_s": round(float(t["wall_s"].sum()), 3),
                       "task_cpu_s": round(float(t["cpu_s"].sum()), 3),
                       "load_start": res.meta["load_start"], "load_end": res.meta["load_end"]}
                if "obstacles_avoided" in t:
                    row["avoided"] = int(t["obstacles_avoided"].sum())
                    row["obstacles"] = int(t["obstacles_total"].sum())
                print(json.dumps(row), flush=True)
                runs.append(row)
    print("\n| engine | workers | runs | tasks | wall s (median) | start-up s | "
          "first result s | after it, s per task | x workers | task CPU s (sum) | load 1-min |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        rs = [x for x in runs if x["engine"] == name]
        wall = statistics.median(x["wall_s"] for x in rs)
        first = statistics.median(x["first_result_s"] or 0 for x in rs)
        n = rs[0]["tasks"] or 1
        w = rs[0]["workers"]
        steady = (wall - first) / max(1, n - 1)
        print(f"| {name} | {w} | {len(rs)} | {n} | {wall:.2f} | "
              f"{statistics.median(x['startup_s'] for x in rs):.2f} | "
              f"{first:.2f} | {steady:.4f} | {steady * w:.4f} | "
              f"{statistics.median(x['task_cpu_s'] for x in rs):.1f} | "
              f"{', '.join(str(x['load_start'][0]) for x in rs)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
