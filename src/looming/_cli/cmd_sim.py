"""``looming sim SCENARIO``: closed-loop simulated flights with the pipeline deciding."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from looming._cli.common import add_config_options, config_from_args

ORDER = 20
HELP = "fly the pipeline in the simulator (a scenario .toml or single-tree, two-trees, two-cars)"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario file (.toml) or built-in name: single-tree, "
                   "two-trees, two-cars")
    p.add_argument("--runs", type=int, default=1, metavar="N", help="number of runs (default 1)")
    p.add_argument("--seed", type=int, default=None, metavar="S",
                   help="randomisation seed (default: the scenario's [randomize] seed)")
    p.add_argument("--out", default="out/sim", metavar="DIR", help="output folder (default out/sim)")
    p.add_argument("--video", action="store_true", help="write DIR/run_K.mp4 with the overlays")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_options(p)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from looming.errors import LoomingError
    from looming.sim import runner
    from looming.sim.plots import paths_png
    from looming.sim.scenario import load
    from looming.sim.video import VideoWriter

    if args.runs < 1:
        raise LoomingError("--runs must be at least 1")
    cfg, mode = config_from_args(args)
    sc = load(args.scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = []
    bar = tqdm(total=args.runs, desc=f"sim {sc.name} ({mode.value})", unit="run",
               disable=args.no_progress)
    for k in range(args.runs):
        writer = VideoWriter(out / f"run_{k}.mp4", sc.camera.fps) if args.video else None
        try:
            res = runner.fly(sc, k, args.seed, mode, cfg, on_frame=writer)
        finally:
            if writer is not None:
                writer.close()
        results.append(res.to_json())
        bar.update(1)
        bar.set_postfix_str(f"run {k}: {res.end}")
    bar.close()
    doc = {"scenario": sc.name, "mode": mode.value, "seed": args.seed,
           "summary": runner.summary_of(results), "runs": results}
    (out / "results.json").write_text(json.dumps(doc, indent=1), encoding="utf-8")
    paths_png(out / "paths.png", sc, results, f"{sc.name}, {mode.value}")
    for r in results:
        what = r["end"] + (f" with {r['collided_with']}" if r["collided_with"] else "")
        clear = r["min_clearance_m"]
        print(f"run {r['run']}: {what} after {r['time_s']:.1f} s, avoided "
              f"{r['obstacles_avoided']}/{r['obstacles_total']}, min clearance "
              f"{'-' if clear is None else f'{clear:.2f} m'}")
    s = doc["summary"]
    print(f"{s['successes']}/{s['runs']} runs reached the goal; obstacles avoided "
          f"{s['obstacles_avoided']}/{s['obstacles_total']}")
    print(f"results: {out / 'results.json'}")
    print(f"path plot: {out / 'paths.png'}")
    if args.video:
        print(f"onboard video: {out / 'run_0.mp4'}" + (" ..." if args.runs > 1 else ""))
    return 0
