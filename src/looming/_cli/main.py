"""The ``looming`` command line. Thin: it parses, calls the library and prints.

Each subcommand lives in its own module ``looming._cli.cmd_<name>`` with ``ORDER`` (an int for the
listing order), ``HELP`` (one line) and ``register(parser)`` / ``run(args)``; they are found
automatically.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import sys
from collections.abc import Sequence

from looming import __version__
from looming.errors import LoomingError


def _commands() -> list[tuple[str, object]]:
    import looming._cli as pkg

    found: list[tuple[str, object]] = []
    for info in pkgutil.iter_modules(pkg.__path__):
        if info.name.startswith("cmd_"):
            module = importlib.import_module(f"looming._cli.{info.name}")
            found.append((info.name[4:].replace("_", "-"), module))
    found.sort(key=lambda item: (getattr(item[1], "ORDER", 100), item[0]))
    return found


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="looming",
        description="Obstacle avoidance for drones with one forward camera (Sagar's method and beyond).",
    )
    parser.add_argument("--version", action="version", version=f"looming {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="more log output (-v info, -vv debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in _commands():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)  # type: ignore[attr-defined]
        module.register(p)  # type: ignore[attr-defined]
        p.set_defaults(_run=module.run)  # type: ignore[attr-defined]
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status: 0, 2 for a user error, 128 + the signal's
    number when SIGINT, SIGTERM or SIGHUP stopped the work (its outputs are finished)."""
    from looming._cli.signals import stop_on_signals
    from looming.errors import Stopped

    with stop_on_signals():
        try:
            early = _swallowed_early()
            if early is not None:  # raised while loading where a library caught it
                raise Stopped(early)
            return _main(argv)
        except Stopped as exc:
            _say(f"looming: stopped by {exc.signame}")
            return exc.exit_code
        except KeyboardInterrupt:
            _say("looming: stopped by SIGINT")
            return 130
        except BrokenPipeError:  # e.g. looming config show | head -1
            _quiet_stdout()
            return 0
        except LoomingError as exc:
            _say(f"looming: error: {exc}")
            return 2
        except MemoryError:
            _say("looming: error: out of memory: give smaller frames (resize the input) or "
                 "fewer of them")
            return 2


def _swallowed_early() -> str | None:
    """The name of a stop signal received while the program loaded whose exception something
    caught (``_looming_main.RECEIVED``; the program went on loading), or ``None``."""
    import signal

    mod = sys.modules.get("_looming_main")
    got = getattr(mod, "RECEIVED", None)
    return signal.Signals(got[0]).name if got else None


def _say(text: str) -> None:
    import contextlib

    with contextlib.suppress(OSError, ValueError):
        print(text, file=sys.stderr, flush=True)


def _quiet_stdout() -> None:
    import contextlib
    import os

    with contextlib.suppress(OSError, ValueError):
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, sys.stdout.fileno())
        os.close(null)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    # the process is the command line's: keep frame-sized buffers in the heap (looming.allocator)
    from looming import allocator

    allocator.tune()
    return int(args._run(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
