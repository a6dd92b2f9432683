"""``looming report DIR``: one self-contained HTML page of a run, flight, simulator or evaluation
output folder (video, plots, summary, per-sequence tables) that opens offline."""

from __future__ import annotations

import argparse
import sys

from looming._cli.common import number

ORDER = 45
HELP = "write one self-contained HTML page (video, plots, tables) for an output folder"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", metavar="DIR", help="the output folder of looming run, fly, sim or eval")
    p.add_argument("--out", default=None, metavar="FILE.html",
                   help="where to write the page (default: DIR/report.html)")
    p.add_argument("--max-video-mb", type=number(0.0, 100000.0, unit="MB"), default=None,
                   metavar="MB",
                   help="inline videos up to this size, link larger ones written beside the page "
                   "(default 40)")


def run(args: argparse.Namespace) -> int:
    from looming.record.report import DEFAULT_MAX_VIDEO_MB, build

    limit = DEFAULT_MAX_VIDEO_MB if args.max_video_mb is None else args.max_video_mb
    path = build(args.dir, args.out, limit,
                 progress=lambda what: print(f"report: {what}", file=sys.stderr))
    print(f"wrote {path} (open it in a browser; it needs no network)")
    return 0
