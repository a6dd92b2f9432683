"""Issue 11's goals and "keep the rest" checks in one command (docs/eval.md, "Issue 11 in one
command").

    .venv/bin/python scripts/issue11_check.py [--set stage.key=value ...] [--config FILE]
        [--fps 10] [--out out/issue11] [--bench] [--closed-loop]

1. ``looming eval collision`` pooled over dronet-zurich-bicycle and pulp-himax-collision at
   ``--fps`` (10): the per-sequence pilot table, then the goals: an alarm before every approach,
   a median lead of at least 0.5 s, false alarms on at most 5 % of clear frames, frame F1 of at
   least 0.90. The report, the onset pictures and contact sheets go to ``--out``.
2. The bottle clip (``looming run ../shared/data/looming-bottle/approach_bottle_1.mp4``): the
   first avoidance command by frame 40.
3. ``--bench``: ``looming bench --input bikes --size 640x360`` on one thread: at most 8 ms
   median and 16 ms p99 (a shared machine inflates both: ``--passes 3`` takes each frame's
   fastest of three passes as well).
4. ``--closed-loop``: ``sweeps/closed-loop.toml`` with ``--config`` and ``--set`` on top (six
   seeds, 90 flights, 150 obstacles; about 4 minutes on two idle cores, stored in
   ``OUT/closed-loop``, so a rerun skips what is done): at least 146 avoided.

5. ``--stress DIR``: the same evaluation on each copy of the data that
   ``scripts/stress_data.py DIR`` wrote (resized, re-exposed, noisy, mirrored, rolled, frames
   dropped), one row per copy (as recorded first), to ``OUT/stress.json``: a change that helps
   the sequences as recorded and hurts a copy is not an improvement.

6. Before -> after per sequence: against ``scripts/issue11_baseline.json`` (main 0d4633e's
   pipeline, the issue's "before", 10 fps, clear 3 s, gap carry) when the settings match, or
   against ``--compare OUT/collision.json`` of any earlier run.

Prints PASS/FAIL per goal; the exit status is 1 when any checked goal fails. The data folder is
``../shared/data`` beside the repository, or ``LOOMING_DATA``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("LOOMING_DATA", ROOT.parent / "shared" / "data"))
DATASETS = ("dronet-zurich-bicycle", "pulp-himax-collision")
BOTTLE = "looming-bottle/approach_bottle_1.mp4"
BOTTLE_BY_FRAME = 40
BENCH_MEDIAN_MS, BENCH_P99_MS = 8.0, 16.0
CLOSED_LOOP_MIN = 146
LEAD_MIN_S, FALSE_ALARM_MAX, F1_MIN = 0.5, 0.05, 0.90


def _line(ok: bool, what: str, value: str) -> str:
    return f"{'PASS' if ok else 'FAIL'}  {what}: {value}"


def check_collision(args: argparse.Namespace, cfg, mode) -> list[tuple[bool, str]]:  # type: ignore[no-untyped-def]
    from looming.eval.collision import evaluate_collision

    roots = [DATA / d for d in DATASETS]
    rep = evaluate_collision(roots, cfg, mode, fps=args.fps, progress=True,
                             clear_s=args.clear_s, gap=args.gap)
    rep.write(args.out)
    heading, text = rep.sections[0]
    print(f"\n{heading}\n{text}\n")
    before_path = Path(args.compare) if args.compare else ROOT / "scripts" / "issue11_baseline.json"
    if not args.no_compare and before_path.is_file():
        before = json.loads(before_path.read_text())
        after = json.loads((Path(args.out) / "collision.json").read_text())  # as written
        same = all(before.get(k) == rep.data[k] for k in ("fps", "clear_s", "gap"))
        if args.compare or same:
            print(f"Before ({before_path.name}: {before.get('about', before.get('mode', ''))}) "
                  f"-> after (this run)\n{compare(before, after)}\n")
        else:
            print(f"(no before -> after: {before_path.name} is at fps {before.get('fps')}, "
                  f"clear {before.get('clear_s')} s, gap {before.get('gap')}; pass --compare)\n")
    o = rep.overall
    lead = o["lead_s_median"]
    fa = o["false_alarm_rate"]
    return [
        (o["warned"] == o["events"], _line(o["warned"] == o["events"],
         "an alarm before every approach", f"{o['warned']} of {o['events']} warned "
         f"({o['late']} late, {o['missed']} missed; {o['warned_onset_clear']} of the warnings "
         "on since clear flight)")),
        (lead is not None and lead >= LEAD_MIN_S, _line(lead is not None and lead >= LEAD_MIN_S,
         f"median lead >= {LEAD_MIN_S} s", "missed" if lead is None else f"{lead:.2f} s")),
        (fa is not None and fa <= FALSE_ALARM_MAX, _line(fa is not None and fa <= FALSE_ALARM_MAX,
         f"false alarms <= {FALSE_ALARM_MAX:.0%} of clear frames",
         f"{fa:.1%} ({o['false_alarm_frames']} of {o['clear_frames']})")),
        (o["f1"] is not None and o["f1"] >= F1_MIN, _line(o["f1"] is not None and o["f1"] >= F1_MIN,
         f"frame F1 >= {F1_MIN}", f"{o['f1']:.3f} (always-alarm {o['f1_always_alarm']:.3f})")),
    ]


def _cell(d: dict, key: str) -> str:  # type: ignore[type-arg]
    v = d.get(key)
    if key == "warned":
        if not d.get("events"):
            return "-"
        if "late" in d and d.get("events") == 1:
            return "yes" if d["warned"] else "late" if d["late"] else "missed"
        return f"{v} of {d['events']}"
    if key == "lead_s" and "lead_s_median" in d and "contact_frame" not in d:
        v = d["lead_s_median"]
    if v is None:
        return "missed" if key == "lead_s" and d.get("events") else "-"
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def compare(before: dict, after: dict) -> str:  # type: ignore[type-arg]
    """A Markdown table of before -> after per sequence and pooled."""
    from looming.eval.common import table

    cols = [("warned", "warned"), ("lead_s", "lead s"), ("false_alarm_rate", "false-alarm rate"),
            ("false_onsets", "false onsets"), ("f1", "F1"), ("auc", "AUC clock")]
    rows = []
    names = list(after["sequences"])
    for name in names + ["overall"]:
        b = before["overall"] if name == "overall" else before["sequences"].get(name)
        a = after["overall"] if name == "overall" else after["sequences"][name]
        if b is None:
            continue
        rows.append([name] + [f"{_cell(b, k)} -> {_cell(a, k)}" for k, _ in cols])
    return table(["sequence"] + [h for _, h in cols], rows)


def check_stress(args: argparse.Namespace, cfg, mode) -> None:  # type: ignore[no-untyped-def]
    """The pooled figures on each copy under ``args.stress``, one row each (module doc, 5)."""
    from looming.eval.collision import evaluate_collision
    from looming.eval.common import table

    root = Path(args.stress)
    copies = [("as recorded", DATA)] + [
        (q.name, q) for q in sorted(root.iterdir())
        if q.is_dir() and all((q / d).is_dir() for d in DATASETS)]
    if len(copies) == 1:
        print(f"(--stress: no copies under {root}: write them with scripts/stress_data.py {root})")
        return
    rows, data = [], {}
    for name, base in copies:
        rep = evaluate_collision([base / d for d in DATASETS], cfg, mode, fps=args.fps,
                                 progress=True, clear_s=args.clear_s, gap=args.gap, onsets=False)
        rep.close()  # its plots are not written: one row of the table is all it gives
        o = rep.overall
        keys = ("events", "warned", "warned_onset_clear", "lead_s_median", "false_alarm_rate",
                "f1")
        data[name] = {k: o[k] for k in keys}
        data[name]["sequences"] = {  # which approach broke, and how
            seq: {k: d.get(k) for k in ("events", "warned", "warning_onset_clear", "late",
                                        "lead_s", "false_alarm_rate", "f1")}
            for seq, d in rep.data["sequences"].items()}
        lead, fa, f1 = o["lead_s_median"], o["false_alarm_rate"], o["f1"]
        rows.append([name, f"{o['warned']} of {o['events']}", str(o["warned_onset_clear"]),
                     "missed" if lead is None else f"{lead:.1f}",
                     "-" if fa is None else f"{fa:.1%}", "-" if f1 is None else f"{f1:.3f}"])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "stress.json").write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    print(f"\nThe copies of {root} (pooled, {args.fps:g} fps)\n"
          + table(["copy", "warned", "of them on since clear", "median lead s", "false alarms",
                   "F1"], rows)
          + f"\n('on since clear': the warning's alarm came on on a clear frame, more than "
          f"{args.clear_s:g} s before contact: a long lead, or a false alarm still on at contact, "
          "as the false alarms tell)\n")


def check_bottle(cfg, mode) -> tuple[bool, str]:  # type: ignore[no-untyped-def]
    from looming import runner
    from looming.perception.pipeline import Pipeline
    from looming.sources.files import open_source

    with tempfile.TemporaryDirectory() as tmp:
        summary = runner.run(Pipeline(cfg, mode), open_source(str(DATA / BOTTLE)), tmp,
                             video=False)
    av = summary["first_avoid"]
    ok = av is not None and av["frame"] <= BOTTLE_BY_FRAME
    return ok, _line(ok, f"bottle clip: first avoidance by frame {BOTTLE_BY_FRAME}",
                     "none" if av is None else f"frame {av['frame']} ({av['command']})")


def _config_args(args: argparse.Namespace) -> list[str]:
    out = ["--mode", args.mode]
    if args.config:
        out += ["--config", args.config]
    for o in args.overrides:
        out += ["--set", o]
    return out


def check_bench(args: argparse.Namespace) -> list[tuple[bool, str]]:
    cmd = [sys.executable, "-m", "looming", "bench", "--input", "bikes", "--size", "640x360",
           "--threads", "1", "--json", "--no-progress", "--passes", str(args.passes),
           *_config_args(args)]
    print("$", " ".join(cmd), flush=True)
    out = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        return [(False, _line(False, "bench", out.stderr.strip() or "failed"))]
    rec = json.loads(out.stdout.strip().splitlines()[-1])
    t = rec["total"]
    res = [(t["median_ms"] <= BENCH_MEDIAN_MS and t["p99_ms"] <= BENCH_P99_MS,
            _line(t["median_ms"] <= BENCH_MEDIAN_MS and t["p99_ms"] <= BENCH_P99_MS,
                  f"bench bikes 640x360, 1 thread: median <= {BENCH_MEDIAN_MS:g} ms, p99 <= "
                  f"{BENCH_P99_MS:g} ms", f"{t['median_ms']:.2f} ms, p99 {t['p99_ms']:.1f} ms"))]
    fast = rec.get("total_fastest")
    if fast:
        res.append((True, f"      each frame's fastest of {args.passes} passes: median "
                          f"{fast['median_ms']:.2f} ms, p99 {fast['p99_ms']:.1f} ms"))
    return res


def check_closed_loop(args: argparse.Namespace) -> tuple[bool, str]:
    """``sweeps/closed-loop.toml`` (six seeds, 90 flights, 150 obstacles) with ``--config`` and
    ``--set`` on top, on local processes; its results are stored in ``OUT/closed-loop``."""
    from looming.sweep import make, parse, run_sweep

    text = (ROOT / "sweeps" / "closed-loop.toml").read_text(encoding="utf-8")
    if args.config:
        cfg = Path(args.config)
        name = str(cfg.resolve()) if cfg.exists() else args.config
        text = text.replace("[sweep]\n", f"[sweep]\nconfig = {json.dumps(name)}\n", 1)
    spec = parse(text, str(ROOT / "sweeps" / "closed-loop.toml"), args.overrides)
    out = Path(args.out) / "closed-loop"
    print(f"$ looming sweep sweeps/closed-loop.toml --out {out}"
          + (f" (config {args.config})" if args.config else "")
          + "".join(f" --set {o}" for o in args.overrides), flush=True)
    res = run_sweep(spec, out, make(None, False, None))
    t = res.tasks
    if res.failed or "obstacles_avoided" not in t:
        return False, _line(False, "closed loop", f"{res.failed} flights failed ({out})")
    avoided, total = int(t["obstacles_avoided"].sum()), int(t["obstacles_total"].sum())
    ok = avoided >= CLOSED_LOOP_MIN
    return ok, _line(ok, f"closed loop, six seeds: >= {CLOSED_LOOP_MIN} avoided",
                     f"{avoided} of {total}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--mode", default="proposed")
    p.add_argument("--config", metavar="FILE.toml", help="a TOML file or a preset (thesis)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="STAGE.KEY=VALUE", help="override one parameter (repeatable)")
    p.add_argument("--fps", type=float, default=10.0, help="frame rate of the sequences (10)")
    p.add_argument("--clear-s", type=float, default=3.0, help="clear window, s (3)")
    p.add_argument("--gap", choices=("carry", "reset"), default="carry",
                   help="state at a gap in the frame numbers (carry)")
    p.add_argument("--out", default="out/issue11", help="report folder (out/issue11)")
    p.add_argument("--compare", metavar="COLLISION.json", default=None,
                   help="before -> after against this earlier collision.json (default: "
                   "scripts/issue11_baseline.json, main 0d4633e, when the settings match)")
    p.add_argument("--no-compare", action="store_true", help="no before -> after table")
    p.add_argument("--bench", action="store_true", help="also the bench line")
    p.add_argument("--passes", type=int, default=3, help="bench passes (3)")
    p.add_argument("--stress", metavar="DIR", default=None,
                   help="also score each copy scripts/stress_data.py wrote to DIR")
    p.add_argument("--closed-loop", action="store_true",
                   help="also the simulator closed loop (six seeds, long)")
    args = p.parse_args(argv)

    from looming.config import Mode, build
    from looming.errors import LoomingError

    try:
        cfg = build(args.config, args.overrides)
        mode = Mode.parse(args.mode)
        for d in DATASETS:
            if not (DATA / d).is_dir():
                raise LoomingError(f"{DATA / d} not found: set LOOMING_DATA to the data folder")
        if args.compare and not Path(args.compare).is_file():
            raise LoomingError(f"--compare: {args.compare} not found")
        if args.stress and not Path(args.stress).is_dir():
            raise LoomingError(f"--stress: {args.stress} is not a folder (write it with "
                               f"scripts/stress_data.py {args.stress})")
        results = check_collision(args, cfg, mode)
        if args.stress:
            check_stress(args, cfg, mode)
        results.append(check_bottle(cfg, mode))
        if args.bench:
            results += check_bench(args)
        if args.closed_loop:
            results.append(check_closed_loop(args))
    except LoomingError as exc:
        print(f"issue11_check: error: {exc}", file=sys.stderr)
        return 2
    print("\n".join(line for _, line in results))
    print(f"(report, onset pictures and contact sheets in {args.out}/)")
    return 0 if all(ok for ok, _ in results) else 1


if __name__ == "__main__":
    sys.exit(main())
