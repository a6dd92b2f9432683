"""The durable record of a sweep: ``DIR/results.jsonl``, one JSON object a line, appended as each
task finishes (one ``write`` of the whole line, then ``fsync``). A line cut short by a crash is
dropped when the file is next opened, so the file always holds whole records. The last record of
a key wins (a failed task that is rerun and succeeds)."""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from looming.errors import LoomingError
from looming.outputs import prepare_dir

log = logging.getLogger(__name__)

RESULTS = "results.jsonl"


class ResultStore:
    """Append-only records of one output folder; one writer at a time (a lock file)."""

    def __init__(self, out: str | Path) -> None:
        self.out = prepare_dir(out)  # created and writable, or one sentence why not
        self.path = self.out / RESULTS
        self._fd: int | None = None
        self._lock: int | None = None

    def read(self) -> dict[str, dict[str, Any]]:
        """The last record of each key."""
        records: dict[str, dict[str, Any]] = {}
        for rec in self._lines():
            records[rec["key"]] = rec
        return records

    def _lines(self) -> Iterator[dict[str, Any]]:
        if not self.path.exists():
            return
        with self.path.open("rb") as f:
            for n, raw in enumerate(f, 1):
                if not raw.endswith(b"\n"):
                    log.warning("%s: line %d was cut short (interrupted write): ignored",
                                self.path, n)
                    break
                try:
                    rec = json.loads(raw)
                except json.JSONDecodeError:
                    log.warning("%s: line %d is not JSON: ignored", self.path, n)
                    continue
                if isinstance(rec, dict) and "key" in rec:
                    yield rec

    def count(self) -> int:
        """The whole lines the file holds now (a rerun's records included)."""
        if not self.path.exists():
            return 0
        return self.path.read_bytes().count(b"\n")

    def open(self) -> ResultStore:
        """Take the folder's lock and open the file for appending (cutting a torn last line)."""
        self._lock = os.open(self.out / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self._lock)
            self._lock = None
            raise LoomingError(f"another looming sweep is writing to {self.out}: wait for it "
                               "or choose another --out") from None
        if self.path.exists():
            data = self.path.read_bytes()
            if data and not data.endswith(b"\n"):
                with self.path.open("r+b") as f:
                    f.truncate(data.rfind(b"\n") + 1)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        return self

    def append(self, record: dict[str, Any]) -> None:
        """Store one record durably: one whole line, flushed to disk."""
        assert self._fd is not None, "open() the store first"
        line = (json.dumps(record, separators=(",", ":"), default=str) + "\n").encode()
        view = memoryview(line)
        while view:  # a regular file takes the whole line in one write; loop for the rule
            view = view[os.write(self._fd, view):]
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if self._lock is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self._lock, fcntl.LOCK_UN)
            os.close(self._lock)
            self._lock = None

    def __enter__(self) -> ResultStore:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_atomic(path: Path, data: bytes) -> None:
    """Write a whole file or nothing: a temporary file beside it, then a rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
