"""Fly the worlds, the hold-out layouts and the thesis's park one flight at a time, round by
round (run k of every scenario before run k + 1), appending each flight to a JSON-lines file, so
that an interrupted comparison keeps every flight done and two settings compare on the flights
both flew. Used for the tables of docs/simulator.md ("Where it stands"):

    python scripts/worlds_pairs.py out/gaps.jsonl --set decision.strategy=gaps
    python scripts/worlds_pairs.py out/space.jsonl --set decision.strategy=gaps \\
        --set space.enabled=true
    python scripts/worlds_pairs.py --compare out/gaps.jsonl out/space.jsonl

Each flight is what ``looming experiments --suite all --config course --set ...`` (and
``looming sim sweeps/holdout/NAME.toml --config course``) flies with the scenario's own seed.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
from collections import defaultdict
from pathlib import Path

WORLDS = ["street", "crossing", "pulling-out", "wall-gap", "hedge", "pole", "white-wall",
          "clutter", "gusty-trees"]
HOLDOUT = [f"sweeps/holdout/{n}.toml" for n in ("staggered-cars", "fence-gap", "mixed", "pillar")]
PARK = ["single-tree", "two-trees", "two-cars"]


GROUPS = {"worlds": WORLDS, "hold-outs": HOLDOUT, "park": PARK}


def fly(out: Path, overrides: list[str], config: str, runs: int,
        groups: tuple[str, ...] = tuple(GROUPS)) -> None:
    import cv2

    from looming.config import build
    from looming.sim import runner
    from looming.sim.metrics import flight_costs
    from looming.sim.scenario import load

    cv2.setNumThreads(1)
    cfg = build(config, overrides=overrides)
    done = set()
    if out.exists():
        done = {(r["scenario"], r["run"]) for r in map(json.loads, out.read_text().splitlines())}
    for k in range(runs):
        for name in [n for g in groups for n in GROUPS[g]]:
            if (name, k) in done:
                continue
            sc = load(name)
            r = runner.fly(sc, k, None, "proposed", cfg).to_json()
            r.update(flight_costs(sc, r, None))
            keep = ("success", "end", "collided_with", "detour_m", "avoidances",
                    "false_avoidances", "distance_m", "obstacles_avoided", "obstacles_in_reach",
                    "time_s")
            rec = {"scenario": name, "run": k, **{key: r[key] for key in keep}, **_how(r)}
            with out.open("a") as f:
                f.write(json.dumps(rec) + "\n")
            print(name, k, r["end"], r["collided_with"] or "", flush=True)


def _how(r: dict) -> dict:
    """What the flight did, to sort the failures: its largest turn from the start's heading,
    how many times it stopped and began a sideways move, and its last command."""
    cmds = [c for _, c in r["commands"]]
    starts = {c: sum(1 for a, b in zip(cmds, cmds[1:], strict=False) if b == c and a != c)
              for c in ("stop", "left", "right")}
    return {"max_yaw_deg": round(max((abs(math.degrees(p[3])) for p in r["path"]), default=0.0), 1),
            "stops": starts["stop"], "sidesteps": starts["left"] + starts["right"],
            "last_command": cmds[-1] if cmds else None}


def _cell(rs: list[dict]) -> tuple[int, int, int, int, float, float]:
    dist = sum(r["distance_m"] for r in rs)
    return (sum(r["success"] for r in rs), len(rs), sum(r["end"] == "collision" for r in rs),
            sum(r["end"] == "timeout" for r in rs),
            100.0 * sum(r["false_avoidances"] for r in rs) / dist if dist else 0.0,
            statistics.median(r["detour_m"] for r in rs))


def compare(a_path: Path, b_path: Path) -> None:
    def load(p: Path) -> dict:
        return {(r["scenario"], r["run"]): r for r in map(json.loads, p.read_text().splitlines())}

    a, b = load(a_path), load(b_path)
    common = set(a) & set(b)
    by: dict[str, list] = defaultdict(list)
    for key in common:
        by[key[0]].append(key)
    print("| scenario | flights | before: goal | collisions | timeouts | false / 100 m | detour m "
          "| after: goal | collisions | timeouts | false / 100 m | detour m |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for group, names in GROUPS.items():
        keys = []
        for s in names:
            if not by[s]:
                continue
            keys += by[s]
            x, y = _cell([a[k] for k in by[s]]), _cell([b[k] for k in by[s]])
            name = Path(s).stem if s.endswith(".toml") else s
            print(f"| {name} | {x[1]} | {x[0]}/{x[1]} | {x[2]} | {x[3]} | {x[4]:.1f} | {x[5]:.2f} "
                  f"| {y[0]}/{y[1]} | {y[2]} | {y[3]} | {y[4]:.1f} | {y[5]:.2f} |")
        if keys:
            x, y = _cell([a[k] for k in keys]), _cell([b[k] for k in keys])
            print(f"| **{group}** | {x[1]} | {x[0]}/{x[1]} | {x[2]} | {x[3]} | {x[4]:.1f} | "
                  f"{x[5]:.2f} | {y[0]}/{y[1]} | {y[2]} | {y[3]} | {y[4]:.1f} | {y[5]:.2f} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", type=Path, nargs="?", help="JSON-lines file to append the flights to")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--config", default="course", help="base configuration (default course)")
    p.add_argument("--runs", type=int, default=12, help="rounds: runs 0..N-1 of each scenario")
    p.add_argument("--groups", default=",".join(GROUPS),
                   help="the scenario groups to fly, comma-separated (default all: "
                   + ", ".join(GROUPS) + ")")
    p.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"))
    args = p.parse_args()
    if args.compare:
        compare(*args.compare)
    elif args.out is None:
        p.error("give an output file or --compare BEFORE AFTER")
    else:
        groups = tuple(g.strip() for g in args.groups.split(",") if g.strip())
        unknown = [g for g in groups if g not in GROUPS]
        if unknown:
            p.error(f"unknown group {unknown[0]!r}: choose from {', '.join(GROUPS)}")
        fly(args.out, args.set, args.config, args.runs, groups)


if __name__ == "__main__":
    main()
