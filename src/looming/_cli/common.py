"""Options shared by several subcommands."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from looming.bounds import parse_number
from looming.config import Config, Mode, build
from looming.errors import ConfigError


def number(lo: float, hi: float, *, unit: str = "", integer: bool = False
           ) -> Callable[[str], Any]:
    """An argparse ``type=`` that takes a finite number in ``[lo, hi]`` (an integer when
    ``integer``) and refuses anything else, NaN and infinity included, with one sentence naming
    the value and the range (``argument --duration: must be a number in [0.1, 86400] s, got
    'nan'``)."""

    def parse(text: str) -> Any:
        try:
            return parse_number("value", text, lo, hi, unit=unit, integer=integer)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix("value ")) from None

    parse.__name__ = "integer" if integer else "number"  # argparse names the type in errors
    return parse


def kept(out: str, names: tuple[str, ...]) -> str:
    """What a stopped command left in ``out``: ``kept 412 frames in out: frames.jsonl, ...``."""
    import json
    from pathlib import Path

    there = [n for n in names if "*" not in n and (Path(out) / n).exists()]
    if not there:
        return "nothing was written yet"
    n = None
    if "summary.json" in there:
        try:
            n = json.loads((Path(out) / "summary.json").read_text("utf-8")).get("frames_written")
        except (OSError, ValueError, AttributeError):
            n = None
    frames = f"{n} frames " if n is not None else ""
    return f"kept {frames}in {out}: {', '.join(there)}"


#: the base configuration of the commands whose decisions fly the vehicle (``sim``,
#: ``experiments``, ``fly``) when no ``--config`` is given: the controller that finds gaps and
#: measures free space per column (docs/simulator.md). It needs the camera to move as the
#: commands say, which recorded footage never did, so ``run``, ``eval``, ``bench`` and the ROS
#: nodes (which may be fed a bag) start from the schema's defaults.
FLIGHT_PRESET = "gaps"


def add_config_options(p: argparse.ArgumentParser, mode: bool = True, flight: bool = False
                       ) -> None:
    if mode:
        p.add_argument("--mode", default="proposed",
                       help="proposed | no-foreground | flow-only | template-only (thesis ablations)")
    base = (f"default {FLIGHT_PRESET}: the vehicle flies the commands" if flight
            else "default: the schema's defaults, as course")
    p.add_argument("--config", metavar="FILE.toml", default=FLIGHT_PRESET if flight else None,
                   help="load parameters from a TOML file, or a preset by name: thesis (the method as "
                   "written), frame (every obstacle a threat, frame by frame: no collision course), "
                   "course (the defaults), gaps (free space per column, gaps, hover and turn, "
                   f"the return to the course; for flights only) ({base})")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="STAGE.KEY=VALUE",
                   help="override one parameter (repeatable), e.g. --set features.max_corners=400")


def config_from_args(args: argparse.Namespace) -> tuple[Config, Mode]:
    cfg = build(args.config, args.overrides)
    return cfg, Mode.parse(getattr(args, "mode", "proposed"))
