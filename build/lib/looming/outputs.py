"""Durable outputs: files that stay valid whatever happens to the process writing them.

* :class:`JsonlWriter`: JSON Lines written one whole line at a time, straight to the file (no
  buffer a killed process would lose); a write that fails half-way (a full disk) or is
  interrupted is cut back, so the file holds whole lines at every moment.
* :func:`write_json`: a JSON document replaced atomically (a temporary file renamed over it).
* :class:`ReservedJson`: a JSON document that can still be written when the disk is full: its
  space is reserved when the work starts and overwritten in place.
* :class:`DiskGuard`: stops the work, with a clear error, before the disk is so full that the
  outputs could not be finished (a video's index, the summary).
* :func:`whole_step`: a block (one frame: process, write its line and its video frame) that a
  stop signal does not cut in two: the stop is raised when the block ends.
* :func:`prepare_dir`: the output folder, created, checked writable, and cleared of the outputs
  of an earlier run (so a rerun never mixes old files with new ones).

Errors are :class:`~looming.errors.OutputError`: one sentence naming the file and the cause
(permission, full disk, read-only file system).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from looming.errors import OutputError, Stopped, cause


def output_error(path: str | Path, exc: OSError, what: str = "write") -> OutputError:
    return OutputError(f"cannot {what} {path}: {cause(exc)}")


def prepare_dir(path: str | Path, outputs: Iterable[str] = (),
                keep: Iterable[str | Path | None] = ()) -> Path:
    """The output folder ``path``, created if needed and checked writable, with the files
    ``outputs`` (names or glob patterns, e.g. ``run_*.mp4``) of an earlier run removed; an
    output that is one of the files ``keep`` (the input) is refused, never removed."""
    text = str(path)
    if not text.strip():
        raise OutputError("the output folder is empty (''): give a folder name, e.g. --out out")
    out = Path(path)
    try:
        if out.exists() and not out.is_dir():
            raise OutputError(f"the output folder {out} is a file: give a folder")
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise output_error(out, exc, "create the output folder") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write into the output folder {out}: permission denied")
    inputs = [Path(k) for k in keep if k is not None]
    old_outputs = [old for pattern in outputs for old in out.glob(pattern)]
    for old in old_outputs:  # all checked before any is removed
        for k in inputs:
            with contextlib.suppress(OSError):
                if k.exists() and old.samefile(k):
                    raise OutputError(f"{k} is the input and would be replaced by an output in "
                                      f"{out}: give another --out")
    for old in old_outputs:
        try:
            if old.is_dir() and not old.is_symlink():
                shutil.rmtree(old)
            else:
                old.unlink()
        except OSError as exc:
            raise output_error(old, exc, "replace the earlier output") from None
    return out


def dumps(obj: Any, indent: int | None = None) -> str:
    """JSON text that every parser reads: NaN and infinity become ``null``."""
    try:
        return json.dumps(obj, indent=indent, allow_nan=False)
    except ValueError:
        return json.dumps(_no_nan(obj), indent=indent, allow_nan=False)


def _no_nan(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if obj == obj and obj not in (float("inf"), float("-inf")) else None
    if isinstance(obj, dict):
        return {k: _no_nan(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_no_nan(v) for v in obj]
    return obj


def _write_all(fd: int, data: bytes, offset: int | None = None) -> None:
    view = memoryview(data)
    done = 0
    while done < len(data):
        if offset is None:
            done += os.write(fd, view[done:])
        else:
            done += os.pwrite(fd, view[done:], offset + done)


class JsonlWriter:
    """JSON objects, one whole line each, written and on disk as each :meth:`write` returns.

    A line goes to the file in one ``write`` call (no user-space buffer); when a write fails part
    of the way (a full disk) or is interrupted (a signal between two partial writes), the file
    is cut back to its last whole line before the error is raised. ``lines`` counts them.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self._fd: int | None = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC
                                           | getattr(os, "O_CLOEXEC", 0), 0o666)
        except OSError as exc:
            raise output_error(self.path, exc, "create") from None
        self._size = 0
        self.lines = 0

    def write(self, record: dict[str, Any]) -> None:
        if self._fd is None:
            raise OutputError(f"{self.path} is already closed")
        data = (dumps(record) + "\n").encode("utf-8")
        try:
            _write_all(self._fd, data)
        except BaseException as exc:
            with contextlib.suppress(OSError):  # shrinking needs no space
                os.ftruncate(self._fd, self._size)
                os.lseek(self._fd, self._size, os.SEEK_SET)
            if isinstance(exc, OSError):
                raise OutputError(f"cannot write {self.path}: {cause(exc)}; the {self.lines} "
                                  "lines before are kept") from None
            raise
        self._size += len(data)
        self.lines += 1

    def close(self) -> None:
        if self._fd is not None:
            fd, self._fd = self._fd, None
            with contextlib.suppress(OSError):
                os.fsync(fd)
            os.close(fd)

    def __enter__(self) -> JsonlWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_json(path: str | Path, obj: Any, indent: int | None = 1) -> None:
    """Write ``obj`` as JSON to ``path`` atomically: readers see the old or the new document,
    never a part."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    data = (dumps(obj, indent) + "\n").encode("utf-8")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        try:
            _write_all(fd, data)
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise output_error(path, exc) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


class ReservedJson:
    """A JSON document whose disk space is taken when the work starts, so that its last version
    can be written even when the disk has filled up since.

    The file holds the document padded with spaces (valid JSON) to at least ``reserve`` bytes;
    :meth:`write` overwrites it in place when the document fits (no new space needed), or
    replaces it atomically with a larger reserve. :meth:`close` cuts the padding off.
    """

    def __init__(self, path: str | Path, first: Any, reserve: int = 16384,
                 indent: int | None = 2) -> None:
        self.path = Path(path)
        self.indent = indent
        self.reserve = reserve
        self._last = b""
        self._replace(first)

    def _encode(self, obj: Any) -> bytes:
        return (dumps(obj, self.indent) + "\n").encode("utf-8")

    def _replace(self, obj: Any) -> None:
        data = self._encode(obj)
        self.reserve = max(self.reserve, 2 * len(data))
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
            try:
                _write_all(fd, data + b" " * (self.reserve - len(data)))
            finally:
                os.close(fd)
            os.replace(tmp, self.path)
        except OSError as exc:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise output_error(self.path, exc) from None
        self._last = data

    def write(self, obj: Any) -> None:
        data = self._encode(obj)
        if len(data) > self.reserve:
            self._replace(obj)
            return
        try:
            fd = os.open(self.path, os.O_WRONLY)
            try:
                _write_all(fd, data + b" " * (self.reserve - len(data)), offset=0)
            finally:
                os.close(fd)
        except OSError as exc:
            raise output_error(self.path, exc) from None
        self._last = data

    def close(self) -> None:
        """Cut the padding off (shrinking needs no space)."""
        with contextlib.suppress(OSError):
            os.truncate(self.path, len(self._last))


class DiskGuard:
    """Raises :class:`OutputError` when fewer than ``margin_bytes`` remain free where ``path``
    is, so the work stops while the outputs can still be finished (a video's index, a summary).
    Checked every ``every`` calls of :meth:`check` (``statvfs`` is cheap, but not free)."""

    def __init__(self, path: str | Path, margin_bytes: int = 1 << 20, every: int = 1) -> None:
        self.path = Path(path)
        self.margin_bytes = margin_bytes
        self.every = max(1, every)
        self._n = 0

    def free_bytes(self) -> int | None:
        try:
            st = os.statvfs(self.path)
        except (OSError, AttributeError):  # not every platform has it
            return None
        return st.f_bavail * st.f_frsize

    def check(self, done: str = "") -> None:
        self._n += 1
        if self._n % self.every:
            return
        free = self.free_bytes()
        if free is not None and free < self.margin_bytes:
            raise OutputError(f"the disk holding {self.path} is full ({free // 1024} KiB free): "
                              f"stopped{' after ' + done if done else ''} so the outputs can be "
                              "finished; free some space and run again")


class _Steps:
    depth = 0
    pending: Stopped | None = None


@contextlib.contextmanager
def whole_step() -> Any:
    """Run the block whole: a stop signal that arrives inside it (see ``looming._cli.signals``)
    is raised as :class:`Stopped` when it ends, so a frame is either done (processed, its line
    and its video frame written, counted) or not started. Blocks nest; main thread only."""
    _Steps.depth += 1
    try:
        yield
    finally:
        _Steps.depth -= 1
        if _Steps.depth == 0 and _Steps.pending is not None:
            stop, _Steps.pending = _Steps.pending, None
            raise stop


def defer_stop(signame: str) -> bool:
    """Called by a stop-signal handler: inside a :func:`whole_step`, note the stop for its end
    and return True; outside, return False (the handler raises at once)."""
    if _Steps.depth > 0:
        _Steps.pending = _Steps.pending or Stopped(signame)
        return True
    return False
