"""The command line (``looming``): see :mod:`looming._cli.main`."""

from __future__ import annotations


def main() -> int:
    """The command line with its stop handlers installed first (see :mod:`_looming_main`, the
    console script's entry, which does the same before this package is even imported)."""
    from _looming_main import main as run

    return run()
