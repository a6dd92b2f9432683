"""Keep the frame-sized buffers of the hot path in the heap (glibc ``mallopt``).

Every stage allocates and frees frame-sized arrays (a 640x360 ``float32`` image is 0.9 MB: the
corner score, the pyramids of Lucas-Kanade, the template matches). glibc serves blocks that large
with ``mmap`` and returns them to the system on ``free`` (its threshold adapts, but only after a
free), so the next frame's buffers fault their pages in again, zero-filled, at about a
millisecond per frame of buffers, and more when another process competes for the memory bus. On
this machine that made ``goodFeaturesToTrack`` on a whole 640x360 frame take 1.1 or 4.4 ms
depending on what the process had allocated before.

:func:`tune` sets a fixed ``mmap`` threshold of 32 MB and keeps up to 128 MB of freed memory
in the process, so the buffers are reused from the heap. The resident memory then stays at the
pipeline's peak instead of shrinking after each frame (tens of MB). It changes ``malloc`` for the
whole process, so the library never calls it on its own: the ``looming`` command line does, before
it runs a command; a program that embeds :class:`looming.Pipeline` calls it if it wants it. Set
``LOOMING_MALLOC_TUNING=0`` to leave the allocator alone. It does nothing outside glibc (macOS,
Windows, musl).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os
import sys

log = logging.getLogger(__name__)

M_TRIM_THRESHOLD = -1
M_TOP_PAD = -2
M_MMAP_THRESHOLD = -3

MMAP_THRESHOLD_BYTES = 32 * 2**20
TRIM_THRESHOLD_BYTES = 128 * 2**20
TOP_PAD_BYTES = 16 * 2**20

_done: bool | None = None


def tune() -> bool:
    """Apply the settings once per process; returns whether they are in effect."""
    global _done
    if _done is not None:
        return _done
    _done = False
    if os.environ.get("LOOMING_MALLOC_TUNING", "1").strip().lower() in ("0", "false", "no", "off"):
        log.debug("LOOMING_MALLOC_TUNING=0: allocator left alone")
        return False
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    ok = all(mallopt(param, value) == 1 for param, value in (
        (M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES),
        (M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES),
        (M_TOP_PAD, TOP_PAD_BYTES),
    ))
    _done = ok
    log.debug("malloc tuning %s", "applied" if ok else "refused by the C library")
    return ok
