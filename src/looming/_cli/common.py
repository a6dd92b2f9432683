"""Options shared by several subcommands."""

from __future__ import annotations

import argparse

from looming.config import Config, Mode, build


def add_config_options(p: argparse.ArgumentParser, mode: bool = True) -> None:
    if mode:
        p.add_argument("--mode", default="proposed",
                       help="proposed | no-foreground | flow-only | template-only (thesis ablations)")
    p.add_argument("--config", metavar="FILE.toml",
                   help="load parameters from a TOML file, or a preset by name: thesis (the method as written)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="STAGE.KEY=VALUE",
                   help="override one parameter (repeatable), e.g. --set features.max_corners=400")


def config_from_args(args: argparse.Namespace) -> tuple[Config, Mode]:
    cfg = build(args.config, args.overrides)
    return cfg, Mode.parse(getattr(args, "mode", "proposed"))
