"""The recording options shared by ``run``, ``fly``, ``sim``, ``ros1`` and ``ros2``: ``--record``,
``--foxglove`` (``--foxglove-host``, ``--foxglove-port``), ``--rerun``, ``--rerun-save``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from looming._cli.common import number
from looming.record import Background, RecordOptions


def add_record_options(p: argparse.ArgumentParser, runs: bool = False) -> None:
    """The options; ``runs``: the command flies several runs (one file each: FILE_runK.mcap)."""
    g = p.add_argument_group("recording and live view (docs/record.md)"
                             + ("; with --runs N > 1 each run gets FILE_runK.mcap / .rrd"
                                if runs else ""))
    g.add_argument("--record", metavar="FILE.mcap", default=None,
                   help="write every frame, its overlay, threat, command, risk, timings (and "
                   "what was sent, the vehicle's state, the 3-D scene where there are) to an MCAP "
                   "file for Foxglove (pip install 'looming[foxglove]')")
    g.add_argument("--foxglove", action="store_true",
                   help="stream the same channels live to the Foxglove app (WebSocket server)")
    g.add_argument("--foxglove-host", default="127.0.0.1", metavar="ADDRESS",
                   help="address the live server binds (default 127.0.0.1: this computer only; "
                   "0.0.0.0 lets anyone on the network watch the camera, unauthenticated)")
    g.add_argument("--foxglove-port", type=number(0, 65535, integer=True), default=8765,
                   metavar="PORT",
                   help="port of the live server (default 8765; 0: any free port)")
    g.add_argument("--rerun", action="store_true",
                   help="spawn a Rerun viewer and stream to it (pip install 'looming[rerun]')")
    g.add_argument("--rerun-save", metavar="FILE.rrd", default=None,
                   help="write a Rerun recording (.rrd) of the same content")


def record_options(args: argparse.Namespace) -> RecordOptions:
    from looming.errors import LoomingError

    port = getattr(args, "foxglove_port", 8765)
    if not 0 <= port <= 65535:
        raise LoomingError(f"--foxglove-port {port}: a port is 0-65535")
    return RecordOptions(mcap=getattr(args, "record", None),
                         foxglove=getattr(args, "foxglove", False),
                         foxglove_host=getattr(args, "foxglove_host", "127.0.0.1"),
                         foxglove_port=port, rerun=getattr(args, "rerun", False),
                         rerun_save=getattr(args, "rerun_save", None))


def per_run(args: argparse.Namespace, k: int, runs: int) -> argparse.Namespace:
    """``args`` with run ``k``'s file names (``flight_run3.mcap``) when there are several runs."""
    if runs <= 1:
        return args
    out = argparse.Namespace(**vars(args))
    for key in ("record", "rerun_save"):
        value = getattr(args, key, None)
        if value:
            path = Path(value)
            setattr(out, key, str(path.with_name(f"{path.stem}_run{k}{path.suffix}")))
    return out


def start_recording(args: argparse.Namespace, lossless: bool, config: Any = None,
                    **metadata: str) -> Background | None:
    """The recorders asked for on the command line, started (``None`` when none is). The MCAP
    file keeps ``config`` (as TOML), the looming version and ``metadata``."""
    opts = record_options(args)
    if not opts.any:
        return None
    items = dict(metadata)
    if config is not None:
        from looming import __version__
        from looming.config import to_toml

        items.update(config=to_toml(config, comments=False), looming_version=__version__)
    bg = opts.with_metadata(**items).open(lossless=lossless)
    if bg is not None:
        for rec in bg.recorders:
            port = getattr(rec, "port", None)
            if port is not None:
                host = getattr(rec, "host", "127.0.0.1")
                print(f"Foxglove: open a connection to ws://{host}:{port}", file=sys.stderr)
    return bg


def finish_recording(bg: Background | None, out_dir: str | Path | None) -> dict[str, Any] | None:
    """Close the recorders, print where things went, and add their counts to ``summary.json``
    (``record``) when ``out_dir`` has one."""
    if bg is None:
        return None
    bg.close()
    summary = bg.summary()
    for rec in bg.recorders:
        print(f"{rec.describe()}")
    if summary["dropped"]:
        print(f"the recorders fell behind: {summary['dropped']} of {summary['submitted']} frames "
              "not recorded (dropped, the flight loop did not wait)")
    for name, err in summary["errors"].items():
        print(f"the {name} recorder failed: {err}", file=sys.stderr)
    if out_dir is not None:
        path = Path(out_dir) / "summary.json"
        if path.exists():
            doc = json.loads(path.read_text(encoding="utf-8"))
            doc["record"] = summary
            path.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return summary
