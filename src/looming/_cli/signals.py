"""Stop signals for the command line: SIGINT (Ctrl-C), SIGTERM (``kill``) and SIGHUP (a closed
terminal) all stop the work the same way, so its outputs are finished.

:func:`stop_on_signals` installs one handler for the three. The first signal raises
:class:`~looming.errors.Stopped` (a ``KeyboardInterrupt``) in the main thread: the work unwinds
through its ``finally`` blocks, which close the video, write the summary marked with the
signal's name, and land a vehicle. Further signals while that happens are noted and ignored, so
a second Ctrl-C cannot leave a half-written file. After SIGHUP the terminal is gone: output to
it is dropped instead of failing. A signal the parent process set to be ignored stays ignored
(``nohup looming ...`` outlives its terminal; a background job of a shell ignores SIGINT), as
Python itself leaves an ignored SIGINT.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Iterator
from types import FrameType

from looming.errors import Stopped
from looming.outputs import defer_stop

#: the signals that stop the work (SIGHUP does not exist on Windows).
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, n))


class _Handler:
    def __init__(self) -> None:
        self.received: list[str] = []

    def __call__(self, signum: int, _frame: FrameType | None) -> None:
        name = signal.Signals(signum).name
        self.received.append(name)
        if signum == getattr(signal, "SIGHUP", None):
            _detach_terminal()
        if len(self.received) == 1:
            if defer_stop(name):  # inside a frame: stop when it is written
                return
            raise Stopped(name)
        with contextlib.suppress(Exception):
            print(f"looming: {name} received: already stopping, finishing the outputs",
                  file=sys.stderr, flush=True)


def _detach_terminal() -> None:
    """Point stdout and stderr that write to a terminal at /dev/null (after a hang-up, writing to
    it fails); pipes and files stay as they are."""
    with contextlib.suppress(OSError):
        null = os.open(os.devnull, os.O_WRONLY)
        for fd in (1, 2):
            with contextlib.suppress(OSError):
                if os.isatty(fd):
                    os.dup2(null, fd)
        os.close(null)


@contextlib.contextmanager
def stop_on_signals() -> Iterator[list[str]]:
    """Within the block, SIGINT, SIGTERM and SIGHUP raise :class:`Stopped` once; yields the list
    of the signals received. Only the main thread can install handlers: elsewhere it does
    nothing."""
    handler = _Handler()
    old: dict[int, object] = {}
    with contextlib.suppress(ValueError):  # not the main thread
        for s in STOP_SIGNALS:
            # a signal the parent set to be ignored stays ignored: ``nohup`` ignores SIGHUP
            # so that the work outlives the terminal, and a shell's background job SIGINT
            if signal.getsignal(s) is not signal.SIG_IGN:
                old[s] = signal.signal(s, handler)
    try:
        yield handler.received
    finally:
        for s, h in old.items():
            signal.signal(s, h)  # type: ignore[arg-type]
