"""The command line (``looming``): see :mod:`looming._cli.main`."""

from __future__ import annotations


def main() -> int:
    """The ``looming`` console script. A stop signal (SIGINT, SIGTERM, SIGHUP) that arrives while
    the program still loads (OpenCV, NumPy: a second or more on a busy machine) stops it with one
    line instead of a traceback; once loaded, :func:`looming._cli.main.main` handles them."""
    import contextlib
    import signal
    import sys

    from looming.errors import Stopped

    def early(signum: int, _frame: object) -> None:
        raise Stopped(signal.Signals(signum).name)

    stops = [getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n)]
    for s in stops:
        if signal.getsignal(s) in (signal.SIG_DFL, signal.default_int_handler):
            signal.signal(s, early)
    try:
        from looming._cli.main import main as run

        return run()
    except Stopped as exc:  # before run() took over
        for s in stops:
            signal.signal(s, signal.SIG_IGN)
        with contextlib.suppress(OSError, ValueError):
            print(f"looming: stopped by {exc.signame}", file=sys.stderr, flush=True)
        return exc.exit_code
