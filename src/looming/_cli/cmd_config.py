"""``looming config show``: the effective configuration as TOML."""

from __future__ import annotations

import argparse

from looming._cli.common import FLIGHT_PRESET, add_config_options, config_from_args
from looming.config import to_toml

ORDER = 90
HELP = "show the effective configuration as TOML (defaults, --config file, --set overrides)"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("action", choices=["show"], help="show: print the configuration")
    add_config_options(p)
    p.add_argument("--bare", action="store_true", help="no comments")


def run(args: argparse.Namespace) -> int:
    cfg, mode = config_from_args(args)
    cfg = mode.apply(cfg)
    print(f"# looming configuration (mode: {mode.value})")
    if args.config is None:
        print(f"# the schema's defaults, as run and eval use them; sim, experiments and fly start "
              f"from --config {FLIGHT_PRESET}")
    print(to_toml(cfg, comments=not args.bare), end="")
    return 0
