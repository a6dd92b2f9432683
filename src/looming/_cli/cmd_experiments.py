"""``looming experiments``: the thesis's flight experiments (Section 5.3) in the simulator."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from looming._cli.common import add_config_options, config_from_args, number

ORDER = 21
HELP = "fly the thesis's three experiments (and the new worlds) under the four modes and tabulate them"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runs", type=number(1, 10000, integer=True), default=5, metavar="N", help="runs per cell (default 5)")
    p.add_argument("--out", default="out/experiments", metavar="DIR",
                   help="output folder (default out/experiments)")
    p.add_argument("--seed", type=number(0, 2**32 - 1, integer=True), default=None, metavar="S",
                   help="randomisation seed (default: each scenario's own)")
    p.add_argument("--suite", choices=("thesis", "worlds", "all", "faults"), default="thesis",
                   help="thesis: the three experiments (default); worlds: the worlds real "
                   "flights meet (docs/simulator.md); all: both; faults: experiment 1 with "
                   "each injected fault, through the fail-safe")
    p.add_argument("--modes", default=None, metavar="M,M",
                   help="modes to fly, comma-separated (default: all four; proposed for "
                   "--suite faults)")
    p.add_argument("--seeds", default=None, metavar="S,S",
                   help="fly --runs runs with each of these seeds ('d' = the scenario's own)")
    p.add_argument("--workers", type=number(1, 256, integer=True), default=None, metavar="N",
                   help="parallel processes (default: 2, or 1 on a single core)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_options(p, mode=False, flight=True)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from looming.bounds import parse_number
    from looming.config import Mode
    from looming.errors import ConfigError, Stopped
    from looming.sim.experiments import MODES, SUITES, markdown, run_experiments

    cfg, _ = config_from_args(args)
    default = (Mode.PROPOSED,) if args.suite == "faults" else MODES
    modes = default if not args.modes else tuple(Mode.parse(m.strip())
                                                  for m in args.modes.split(","))
    if len(set(modes)) < len(modes):
        raise ConfigError(f"--modes {args.modes}: a mode is named twice (each would be flown "
                          "twice, as one cell)")
    seeds = None
    if args.seeds:
        seeds = tuple(None if s.strip() == "d" else
                      parse_number("--seeds", s, 0, 2**32 - 1, integer=True)
                      for s in args.seeds.split(","))
        if len(set(seeds)) < len(seeds):
            raise ConfigError(f"--seeds {args.seeds}: a seed is named twice (the same flights "
                              "twice)")
    bar = tqdm(total=None, desc="experiments", unit="run", disable=args.no_progress)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    out = Path(args.out)
    try:
        report = run_experiments(args.runs, out, args.seed, cfg, args.workers,
                                 scenarios=SUITES[args.suite], modes=modes, progress=progress,
                                 seeds=seeds)
    except Stopped as exc:
        bar.close()
        try:
            doc = json.loads((out / "experiments.json").read_text(encoding="utf-8"))
            kept = f"kept the {doc['runs_done']} of {doc['runs_planned']} runs that finished"
        except (OSError, ValueError, KeyError, TypeError):
            kept = "nothing was written"
        print(f"looming: stopped by {exc.signame}; {kept} in {out / 'experiments.json'} "
              f"(ended: {exc.signame}) and {out / 'experiments.md'}", file=sys.stderr)
        return exc.exit_code
    finally:
        bar.close()
    print(markdown(report), end="")
    print(f"written: {Path(args.out) / 'experiments.md'}, {Path(args.out) / 'experiments.json'}")
    return 0
