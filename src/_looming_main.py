"""The ``looming`` console script's first module: it installs the stop handlers before anything
else is imported, ``looming``'s own package included (its ``__init__`` may load more as the
project grows), so that a Ctrl-C, ``kill`` or a closed terminal while the program still loads
stops it with one line instead of a traceback. Only the interpreter's own start-up (``site``,
before the first line here) is left to Python. Then :func:`looming._cli.main.main` takes over.

It lives outside the ``looming`` package on purpose: importing ``looming._cli`` runs
``looming/__init__.py`` first.
"""

from __future__ import annotations


class _StoppedEarly(KeyboardInterrupt):
    """A stop signal while the program still loads (before :mod:`looming.errors` is)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


#: the stop signals received while loading, in order: a library's import that catches every
#: exception may swallow the one raised, so :func:`looming._cli.main.main` looks here too.
RECEIVED: list[int] = []


def _early(signum: int, _frame: object) -> None:
    RECEIVED.append(signum)
    raise _StoppedEarly(signum)


def main() -> int:
    """Install the handlers (``_signal`` is built into the interpreter; ``signal`` would load
    ``enum`` first), then run the command line; the exit status of a stop while loading is
    128 + the signal's number, as later."""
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
