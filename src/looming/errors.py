"""Exceptions that carry one clear sentence for the user.

The CLI prints the message of a :class:`LoomingError` (no traceback) and exits non-zero; any other
exception is a bug and keeps its traceback.
"""

from __future__ import annotations


class LoomingError(Exception):
    """A user-facing error: a bad file, a bad option, a missing optional dependency."""


class ConfigError(LoomingError, ValueError):
    """A configuration value or key is invalid."""


class SourceError(LoomingError):
    """A frame source cannot be opened or read."""


class MissingDependencyError(LoomingError, ImportError):
    """An optional dependency (an extra) is not installed."""

    def __init__(self, package: str, extra: str, purpose: str) -> None:
        super().__init__(
            f"{purpose} needs the Python package '{package}', which is not installed: "
            f"run  pip install 'looming[{extra}]'"
        )
        self.package = package
        self.extra = extra


def require(module: str, package: str, extra: str, purpose: str):  # type: ignore[no-untyped-def]
    """Import ``module`` or raise :class:`MissingDependencyError` naming the extra to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependencyError(package, extra, purpose) from exc


class OutputError(LoomingError):
    """An output file or folder cannot be written: no permission, a full disk, a read-only file
    system, a path that is a file."""


class Stopped(KeyboardInterrupt):
    """The work was stopped by a signal (SIGINT, SIGTERM or SIGHUP; see ``looming._cli.signals``).

    A :class:`KeyboardInterrupt`, so code that lands a vehicle or finalises its outputs on Ctrl-C
    does the same on every stop signal. ``signame`` says which one; ``exit_code`` is 128 + its
    number, the shell's convention.
    """

    def __init__(self, signame: str = "SIGINT") -> None:
        super().__init__(signame)
        self.signame = signame

    @property
    def exit_code(self) -> int:
        import signal

        return 128 + int(getattr(signal, self.signame, signal.SIGINT))


def ended_by(exc: BaseException | None) -> str:
    """How a piece of work ended, for the ``ended`` key of its outputs: ``complete``, the signal
    (``SIGINT``, ``SIGTERM``, ``SIGHUP``) or ``error``."""
    if exc is None:
        return "complete"
    if isinstance(exc, Stopped):
        return exc.signame
    if isinstance(exc, KeyboardInterrupt):
        return "SIGINT"
    return "error"
