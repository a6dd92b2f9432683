"""``looming experiments``: the thesis's flight experiments (Section 5.3) in the simulator."""

from __future__ import annotations

import argparse
from pathlib import Path

from looming._cli.common import add_config_options, config_from_args, number

ORDER = 21
HELP = "fly the thesis's three experiments under the four modes and tabulate them"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runs", type=number(1, 10000, integer=True), default=5, metavar="N", help="runs per cell (default 5)")
    p.add_argument("--out", default="out/experiments", metavar="DIR",
                   help="output folder (default out/experiments)")
    p.add_argument("--seed", type=number(0, 2**32 - 1, integer=True), default=None, metavar="S",
                   help="randomisation seed (default: each scenario's own)")
    p.add_argument("--workers", type=number(1, 256, integer=True), default=None, metavar="N",
                   help="parallel processes (default: 2, or 1 on a single core)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_options(p, mode=False)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from looming.sim.experiments import markdown, run_experiments

    cfg, _ = config_from_args(args)
    bar = tqdm(total=None, desc="experiments", unit="run", disable=args.no_progress)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    report = run_experiments(args.runs, Path(args.out), args.seed, cfg, args.workers,
                             progress=progress)
    bar.close()
    print(markdown(report), end="")
    print(f"written: {Path(args.out) / 'experiments.md'}, {Path(args.out) / 'experiments.json'}")
    return 0
