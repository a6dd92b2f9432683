"""The command line (``looming``): see :mod:`looming._cli.main`."""

from __future__ import annotations


class _StoppedEarly(KeyboardInterrupt):
    """A stop signal while the program still loads (before :mod:`looming.errors` is)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _early(signum: int, _frame: object) -> None:
    raise _StoppedEarly(signum)


def main() -> int:
    """The ``looming`` console script. A stop signal (SIGINT, SIGTERM, SIGHUP) that arrives while
    the program still loads (OpenCV, NumPy: a second or more on a busy machine) stops it with one
    line instead of a traceback; once loaded, :func:`looming._cli.main.main` handles them.

    The handler goes in first, before any import of ours: ``_signal`` is built into the
    interpreter (``signal`` would load ``enum`` first)."""
    import _signal

    stops = [getattr(_signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(_signal, n)]
    for s in stops:
        if _signal.getsignal(s) in (_signal.SIG_DFL, _signal.default_int_handler):
            _signal.signal(s, _early)
    try:
        from looming._cli.main import main as run

        return run()
    except KeyboardInterrupt as exc:  # before run() took over
        for s in stops:
            _signal.signal(s, _signal.SIG_IGN)
        names = {_signal.SIGINT: "SIGINT", _signal.SIGTERM: "SIGTERM"}
        signum = int(getattr(exc, "signum", _signal.SIGINT))
        name = getattr(exc, "signame", None) or names.get(signum, "SIGHUP")
        import contextlib
        import sys

        with contextlib.suppress(OSError, ValueError):
            print(f"looming: stopped by {name}", file=sys.stderr, flush=True)
        return int(getattr(exc, "exit_code", 128 + signum))
