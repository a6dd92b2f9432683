"""Fuzzing the frame sources: corrupt, truncated and odd-sized images and videos through
``looming run``. Every input ends in exit 0 with valid outputs or exit 2 with one sentence,
never a traceback or a crash. The default run tries a few dozen inputs; set
``LOOMING_FUZZ_EXAMPLES=10000`` for the figure in docs/robustness.md."""

from __future__ import annotations

import io
import json
import os
import tempfile
from contextlib import redirect_stderr
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from looming._cli.main import main
from looming.sources.synthetic import texture

EXAMPLES = int(os.environ.get("LOOMING_FUZZ_EXAMPLES", "40"))


def _video(suffix: str, fourcc: str, size: tuple[int, int] = (64, 48), n: int = 8) -> bytes:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"v{suffix}"
        w = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*fourcc), 10.0, size)
        base = texture((size[1] * 2, size[0] * 2), seed=5)
        for i in range(n):
            crop = base[i:i + size[1], i:i + size[0]]
            w.write(cv2.cvtColor(crop, cv2.COLOR_GRAY2BGR))
        w.release()
        return path.read_bytes()


def _image(ext: str, image: np.ndarray) -> bytes:
    ok, data = cv2.imencode(ext, image)
    assert ok
    return data.tobytes()


grey = texture((48, 64), seed=1)
colour = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
SEEDS: dict[str, bytes] = {
    ".png": _image(".png", colour),
    ".jpg": _image(".jpg", colour),
    ".bmp": _image(".bmp", grey),
    ".pgm": _image(".pgm", grey),
    ".tif": _image(".tif", grey.astype(np.uint16) * 257),
    ".webp": _image(".webp", colour),
    ".mp4": _video(".mp4", "mp4v"),
    ".avi": _video(".avi", "MJPG"),
}


@st.composite
def corrupt(draw: st.DrawFn) -> tuple[str, bytes]:
    """A seed file damaged: truncated, bytes changed, garbage inserted, or all random."""
    suffix = draw(st.sampled_from(sorted(SEEDS)))
    data = bytearray(SEEDS[suffix])
    how = draw(st.sampled_from(["truncate", "flip", "insert", "random", "header"]))
    if how == "truncate":
        data = data[:draw(st.integers(0, len(data)))]
    elif how == "flip":
        for _ in range(draw(st.integers(1, 30))):
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
    elif how == "insert":
        at = draw(st.integers(0, len(data)))
        data[at:at] = draw(st.binary(min_size=1, max_size=200))
    elif how == "random":
        data = bytearray(draw(st.binary(max_size=3000)))
    else:  # the first bytes, where sizes and formats are declared
        for i in range(min(len(data), 64)):
            if draw(st.booleans()):
                data[i] = draw(st.integers(0, 255))
    return suffix, bytes(data)


@st.composite
def odd_image(draw: st.DrawFn) -> tuple[str, bytes]:
    """A well-formed image of an odd size, depth or channel count."""
    h = draw(st.sampled_from([1, 2, 3, 15, 16, 17, 31, 47]))
    w = draw(st.sampled_from([1, 2, 5, 16, 33, 64, 2000]))
    channels = draw(st.sampled_from([1, 3, 4]))
    dtype = draw(st.sampled_from([np.uint8, np.uint16]))
    rng = np.random.default_rng(draw(st.integers(0, 1000)))
    top = 255 if dtype == np.uint8 else 65535
    shape = (h, w) if channels == 1 else (h, w, channels)
    image = rng.integers(0, top + 1, shape).astype(dtype)
    ext = draw(st.sampled_from([".png", ".tif"] if dtype == np.uint16 or channels == 4
                               else [".png", ".tif", ".bmp", ".jpg"]))
    return ext, _image(ext, image)


def check_run(tmp: Path, files: list[tuple[str, bytes]], as_folder: bool) -> None:
    """``looming run`` on the files (a folder of images, or one file): exit 0 with valid
    outputs, or exit 2 with one sentence; nothing else."""
    src = tmp / "in"
    src.mkdir()
    for i, (suffix, data) in enumerate(files):
        (src / f"frame_{i}{suffix}").write_bytes(data)
    target = src if as_folder else src / f"frame_0{files[0][0]}"
    out = tmp / "out"
    err = io.StringIO()
    with redirect_stderr(err):
        code = main(["run", str(target), "--out", str(out), "--no-progress", "--max-frames", "6"])
    text = err.getvalue()
    assert "Traceback" not in text
    assert code in (0, 2), text
    if code == 2 and not out.exists():  # refused before any work: nothing written
        assert text.strip().splitlines()[-1].startswith("looming: error:"), text
        return
    summary = json.loads((out / "summary.json").read_text())
    lines = (out / "frames.jsonl").read_text()
    assert lines == "" or lines.endswith("\n")
    records = [json.loads(line) for line in lines.splitlines()]
    assert summary["frames_written"] == len(records)
    if code == 2:
        last = [line for line in text.strip().splitlines() if line.startswith("looming: error:")]
        assert len(last) == 1, text
        assert summary["ended"] == "error" and summary["error"]
    else:
        assert summary["ended"] == "complete" and records
        if (out / "annotated.mp4").exists():
            cap = cv2.VideoCapture(str(out / "annotated.mp4"))
            n = 0
            while cap.read()[0]:
                n += 1
            cap.release()
            assert n == summary["video_frames"]


fuzz = settings(max_examples=EXAMPLES, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@fuzz
@given(st.lists(st.one_of(corrupt(), odd_image()), min_size=1, max_size=4), st.booleans())
def test_damaged_and_odd_inputs_are_a_result_or_one_sentence(files, as_folder):
    with tempfile.TemporaryDirectory() as d:
        check_run(Path(d), files, as_folder or len(files) > 1)


@pytest.mark.parametrize("suffix", sorted(SEEDS))
def test_every_seed_runs(tmp_path, suffix):
    """The undamaged seeds give results (so the fuzzing damages something that works)."""
    check_run(tmp_path, [(suffix, SEEDS[suffix])], as_folder=suffix not in (".mp4", ".avi"))
