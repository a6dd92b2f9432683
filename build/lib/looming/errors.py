"""Exceptions that carry one clear sentence for the user.

The CLI prints the message of a :class:`LoomingError` (no traceback) and exits non-zero; any other
exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import errno
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path

#: ``errno`` -> the cause in words.
_CAUSES = {
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "the disk quota is used up",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.EROFS: "the file system is read-only",
    errno.EISDIR: "it is a folder",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.EEXIST: "a file of that name is in the way",
    errno.ENOENT: "it does not exist",
    errno.ENAMETOOLONG: "the name is too long",
    errno.EFBIG: "the file is too large for the file system",
    errno.ELOOP: "too many symbolic links",
    errno.EIO: "an input/output error (a failing disk or a lost connection)",
}


def cause(exc: OSError) -> str:
    """The reason of an ``OSError`` in words (``permission denied``, ``the disk is full``)."""
    return _CAUSES.get(exc.errno or 0, exc.strerror or str(exc))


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


#: text files a user gives (configurations, scenarios) larger than this are refused.
MAX_TEXT_BYTES = 8 << 20


def read_user_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of a file the user named (``what``: ``configuration file``), a UTF-8
    byte-order mark dropped; one sentence naming the cause when it cannot be read: missing,
    permission, a folder, too large, binary, another encoding."""
    import stat
    from pathlib import Path

    p = Path(path)
    try:
        mode = p.stat().st_mode
        if stat.S_ISDIR(mode):
            raise ConfigError(f"the {what} {p} is a folder, not a file")
        if not stat.S_ISREG(mode):
            raise ConfigError(f"the {what} {p} is not a regular file (a device, a pipe or a "
                              "socket)")
        with p.open("rb") as f:
            data = f.read(MAX_TEXT_BYTES + 1)
        if len(data) > MAX_TEXT_BYTES:
            raise ConfigError(f"the {what} {p} is larger than {MAX_TEXT_BYTES >> 20} MB: not a "
                              f"{what}")
    except FileNotFoundError:
        raise ConfigError(f"{what} not found: {p}") from None
    except OSError as exc:
        raise ConfigError(f"cannot read the {what} {p}: {cause(exc)}") from None
    if b"\x00" in data:
        raise ConfigError(f"the {what} {p} is a binary file, not TOML text")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise ConfigError(f"the {what} {p} is not UTF-8 text (byte 0x{data[exc.start]:02x} on "
                          f"line {line}): save it as UTF-8") from None
