"""``looming sweep``: many flights and evaluations from a sweep file, resumable (docs/sweep.md)."""

from __future__ import annotations

import argparse
import sys

from looming._cli.common import number

ORDER = 22
HELP = "run a sweep file: scenarios x seeds x datasets x modes x parameter settings, resumable"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep file (docs/sweep.md)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder; a rerun into it skips what is done (default: "
                   "out/sweep-<spec name>)")
    p.add_argument("--workers", type=number(1, 256, integer=True), default=None, metavar="N",
                   help="parallel tasks (default: every core; 1: in this process)")
    p.add_argument("--ray", action="store_true", help="run the tasks on a local Ray instance "
                   "started for the sweep (pip install 'looming[cluster]')")
    p.add_argument("--ray-address", default=None, metavar="ADDRESS",
                   help="join an existing Ray cluster: auto, HOST:6379 or ray://HOST:10001")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="STAGE.KEY=VALUE", help="fix one parameter for every task, as under "
                   "[set] (repeatable), e.g. --set proximity.crop_at_edges=true")
    p.add_argument("--no-retry", action="store_true",
                   help="keep failed tasks as failed instead of running them again")
    p.add_argument("--dry-run", action="store_true",
                   help="print the number of tasks and settings, run nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from looming.outputs import prepare_dir
    from looming.sweep import load, make, plan, run_sweep

    spec = load(args.spec, args.overrides)
    if args.dry_run:
        tasks = plan(spec)
        kinds: dict[str, int] = {}
        for t in tasks:
            kinds[t["kind"]] = kinds.get(t["kind"], 0) + 1
        print(f"{spec.name}: {len(tasks)} tasks ({', '.join(f'{n} {k}' for k, n in kinds.items())})"
              f", {len(spec.settings)} setting(s) x {len(spec.modes)} mode(s)")
        for s in spec.settings:
            print("  ", s.label)
        return 0
    out = prepare_dir(f"out/sweep-{spec.name}" if args.out is None else args.out)
    engine = make(args.workers or spec.workers, args.ray, args.ray_address)
    bar = tqdm(total=0, desc=spec.name, unit="task", disable=args.no_progress, smoothing=0.1)
    counts = {"done": 0, "failed": 0, "stored": 0}

    def on_start(todo: int, skipped: int) -> None:
        bar.reset(total=todo)
        counts["stored"] = skipped
        bar.set_postfix(counts)

    def on_record(task: dict, rec: dict) -> None:
        counts["failed" if rec.get("status") == "failed" else "done"] += 1
        bar.set_postfix(counts, refresh=False)
        bar.update(1)

    try:
        result = run_sweep(spec, out, engine, on_record, on_start, retry_failed=not args.no_retry)
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM, SIGHUP
        bar.close()
        name = getattr(exc, "signame", "SIGINT")
        print(f"looming: stopped by {name}: the finished tasks are stored in "
              f"{out}/results.jsonl and the tables of them written; the same command resumes "
              "the sweep", file=sys.stderr)
        return int(getattr(exc, "exit_code", 130))
    finally:
        bar.close()
    print((out / "summary.md").read_text(encoding="utf-8"), end="")
    print(f"{result.planned} tasks: {result.skipped} stored before, {result.ran} run now, "
          f"{result.failed} failed; {result.wall_s:.1f} s on {engine.name} "
          f"({engine.workers} worker(s)). Written: {out}/summary.md, summary.parquet, "
          f"tasks.parquet, results.jsonl", file=sys.stderr)
    return 1 if result.failed else 0
