"""Shared helpers of the loopback protocol peers: free ports in our range, H.264 encoding,
the recorded clip, synthetic frames."""

from __future__ import annotations

import random
import socket
import threading
import time
from fractions import Fraction
from pathlib import Path

import numpy as np

#: ports this test suite may use (127.0.0.1 only); other suites use other ranges.
PORT_RANGE = (16000, 16999)
_taken: set[int] = set()
_lock = threading.Lock()



def _shared_data() -> Path:
    """``../shared/data`` from the project root (from a worktree, the nearest ancestor's)."""
    root = Path(__file__).resolve().parents[2]
    for base in (root.parent, *root.parent.parents):
        if (base / "shared" / "data").is_dir():
            return base / "shared" / "data"
    return root.parent / "shared" / "data"


CLIP = _shared_data() / "looming-bottle" / "approach_bottle_1.mp4"


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port in :data:`PORT_RANGE` that is free on 127.0.0.1 for ``kind`` (UDP/TCP) now."""
    with _lock:
        for _ in range(200):
            port = random.randint(*PORT_RANGE)
            if port in _taken:
                continue
            with socket.socket(socket.AF_INET, kind) as s:
                try:
                    s.bind(("127.0.0.1", port))
                except OSError:
                    continue
            _taken.add(port)
            return port
    raise RuntimeError("no free port in 16000-16999")


def texture_frames(n: int, size: tuple[int, int] = (240, 320), seed: int = 0) -> list[np.ndarray]:
    """``n`` BGR frames of one static random texture with a live sensor's noise (+-2 grey
    levels, so no two frames are equal: a repeated frame is a frozen camera). The pipeline says
    forward on them."""
    rng = np.random.default_rng(seed)
    h, w = size
    small = rng.integers(3, 252, (h // 8, w // 8, 3), dtype=np.uint8)
    img = np.kron(small, np.ones((8, 8, 1), np.uint8))
    return [(img + rng.integers(-2, 3, img.shape)).astype(np.uint8) for _ in range(n)]


def read_clip(path: Path = CLIP, max_frames: int | None = None) -> tuple[list[np.ndarray], float]:
    """The clip's BGR frames and its frame rate."""
    import cv2

    cap = cv2.VideoCapture(str(path))
    fps = float(cap.get(cv2.CAP_PROP_FPS) or 30.0)
    frames = []
    while max_frames is None or len(frames) < max_frames:
        ok, img = cap.read()
        if not ok:
            break
        frames.append(img)
    cap.release()
    return frames, fps


def encode_h264(frames: list[np.ndarray], fps: float, gop: int = 15) -> list[bytes]:
    """Annex-B H.264 access units (SPS/PPS in-band on key frames), one per BGR frame."""
    import av

    h, w = frames[0].shape[:2]
    ctx = av.CodecContext.create("libx264", "w")
    ctx.width, ctx.height = w - w % 2, h - h % 2
    ctx.pix_fmt = "yuv420p"
    ctx.time_base = Fraction(1, round(fps))
    ctx.framerate = Fraction(round(fps), 1)
    ctx.gop_size = gop
    ctx.options = {"preset": "ultrafast", "tune": "zerolatency", "bframes": "0"}
    units: list[bytes] = []
    for i, img in enumerate(frames):
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(img[: ctx.height, : ctx.width]),
                                           format="bgr24")
        frame.pts = i
        units.extend(bytes(p) for p in ctx.encode(frame))
    units.extend(bytes(p) for p in ctx.encode(None))
    return units


def wait_until(predicate, timeout_s: float, step_s: float = 0.01) -> bool:  # type: ignore[no-untyped-def]
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(step_s)
    return bool(predicate())


def write_frames(folder: Path, n: int, seed: int = 0) -> Path:
    """``n`` texture frames as PNG files in ``folder`` (an image-folder source)."""
    import cv2

    folder.mkdir(parents=True, exist_ok=True)
    for i, img in enumerate(texture_frames(n, seed=seed)):
        cv2.imwrite(str(folder / f"f{i:04d}.png"), img)
    return folder
