"""A full disk and missing permissions: one sentence naming the cause, and the outputs already
written stay valid. The disk is a small tmpfs (needs root to mount, as CI is); permissions are
tested as the user nobody in a forked child (root reads everything)."""

from __future__ import annotations

import io
import json
import os
import shutil
import stat
import subprocess
import sys
import tempfile
from contextlib import redirect_stderr
from pathlib import Path

import cv2
import pytest

from looming._cli.main import main
from looming.errors import OutputError
from looming.outputs import JsonlWriter, ReservedJson
from looming.sources.synthetic import texture

root_only = pytest.mark.skipif(not sys.platform.startswith("linux") or os.geteuid() != 0,
                               reason="mounting a tmpfs and dropping to nobody need root on Linux")


@pytest.fixture
def small_disk():
    """A 3 MB tmpfs, unmounted afterwards."""
    where = Path(tempfile.mkdtemp(prefix="looming-tmpfs-"))
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(where)],
                          capture_output=True, text=True)
    if done.returncode:
        where.rmdir()
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", str(where)], check=False)
        where.rmdir()


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    folder = tmp_path_factory.mktemp("frames")
    base = texture((480, 640), seed=2)
    for i in range(150):
        m = cv2.getRotationMatrix2D((320, 240), 0.0, 1.0 + 0.003 * i)
        cv2.imwrite(str(folder / f"f_{i:03d}.png"), cv2.warpAffine(base, m, (640, 480)))
    return folder


def run_cli(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with redirect_stderr(err):
        code = main(argv)
    return code, err.getvalue()


def decoded(path: Path) -> int:
    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


@root_only
def test_run_on_a_full_disk_stops_with_valid_outputs(small_disk, frames):
    out = small_disk / "out"
    code, err = run_cli(["run", str(frames), "--out", str(out), "--no-progress"])
    assert code == 2 and "Traceback" not in err
    line = err.strip().splitlines()[-1]
    assert line.startswith("looming: error: the disk holding") and "is full" in line
    text = (out / "frames.jsonl").read_text()
    records = [json.loads(r) for r in text.splitlines()]
    assert text.endswith("\n") and 0 < len(records) < 150
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ended"] == "error" and "is full" in summary["error"]
    assert summary["frames_written"] == len(records)
    assert decoded(out / "annotated.mp4") == summary["video_frames"] == len(records)


def fill_to(disk: Path, free_bytes: int) -> None:
    """Fill ``disk`` with a file until about ``free_bytes`` remain."""
    st = os.statvfs(disk)
    with open(disk / "filler", "wb") as f:
        f.write(b"\0" * max(0, st.f_bavail * st.f_frsize - free_bytes))


@root_only
def test_sim_video_on_a_full_disk_stops_with_valid_results(small_disk, tmp_path):
    """``looming sim --video`` on a disk that fills up during a run: one sentence, exit 2, the
    video finished where it stopped (it plays), results.json valid and holding the runs."""
    pytest.importorskip("panda3d.core", reason="the simulator needs panda3d (looming[sim])")
    from tests.cli.test_signals import SCENARIO

    scenario = tmp_path / "s.toml"
    # noisy frames (large video frames) and a longer flight: the disk fills during a run
    scenario.write_text(SCENARIO.replace("noise_std = 2.0", "noise_std = 12.0")
                        .replace("goal_x_m = 2.5", "goal_x_m = 4.5")
                        .replace("max_time_s = 5.0", "max_time_s = 8.0"))
    out = small_disk / "sim"
    fill_to(small_disk, (1 << 20) + 150_000)  # the guard's margin and a little more
    code, err = run_cli(["sim", str(scenario), "--runs", "3", "--video", "--out", str(out),
                         "--no-progress"])
    assert code == 2 and "Traceback" not in err, err
    line = err.strip().splitlines()[-1]
    assert line.startswith("looming: error: the disk holding") and "is full" in line, line
    doc = json.loads((out / "results.json").read_text())
    assert doc["ended"] == "error" and "is full" in doc["error"]
    assert 1 <= len(doc["runs"]) < 3
    for k, run in enumerate(doc["runs"]):
        assert decoded(out / f"run_{k}.mp4") == run["video_frames"] >= 1
    assert doc["runs"][-1]["video_frames"] < doc["runs"][-1]["frames"]  # cut where it filled


@root_only
def test_jsonl_and_reserved_json_on_a_disk_that_is_full_to_the_byte(small_disk):
    """Past the guard: writes that fail half-way are cut back to whole lines, and the summary
    still fits in the space it reserved."""
    summary = ReservedJson(small_disk / "summary.json", {"ended": "running"})
    lines = JsonlWriter(small_disk / "frames.jsonl")
    with open(small_disk / "filler", "wb") as f:  # fill the disk
        try:
            while True:
                f.write(b"\0" * 65536)
                f.flush()
        except OSError:
            pass
    record = {"frame": 0, "data": "x" * 3000}
    with pytest.raises(OutputError, match=r"cannot write .*frames.jsonl: the disk is full; the "
                                          r"\d+ lines before are kept"):
        for i in range(10000):
            lines.write({**record, "frame": i})
    lines.close()
    text = (small_disk / "frames.jsonl").read_text()
    assert text == "" or text.endswith("\n")
    n = len([json.loads(r) for r in text.splitlines()])
    assert n == lines.lines
    summary.write({"ended": "error", "frames_written": n, "error": "the disk is full"})
    summary.close()
    assert json.loads((small_disk / "summary.json").read_text())["frames_written"] == n


# ---------------------------------------------------------------------------------------------
# permissions, as nobody


def closed_to_others(path: Path) -> Path | None:
    """The first folder on ``path``'s way from ``/`` that other users may not enter, or None."""
    for folder in reversed([path, *path.parents]):
        if folder.is_dir() and not folder.stat().st_mode & stat.S_IXOTH:
            return folder
    return None


def as_nobody(argv: list[str]) -> tuple[int, str]:
    """``main(argv)`` in a forked child running as nobody (uid 65534): (exit code, stderr)."""
    import looming

    for where in (Path.cwd(), Path(looming.__file__).parent, Path(cv2.__file__).parent):
        closed = closed_to_others(where.resolve())
        if closed is not None:
            pytest.skip(f"the user nobody cannot enter {closed} (it holds {where}), so a "
                        "permission test as nobody would fail for that reason instead")
    run_cli(["config", "show"])  # everything the child needs is imported before the fork
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        os.close(read)
        try:
            os.setgroups([])
            os.setgid(65534)
            os.setuid(65534)
            result = run_cli(argv)
        except BaseException as exc:  # noqa: BLE001 - report anything to the parent
            result = (-1, f"Traceback: {type(exc).__name__}: {exc}")
        os.write(write, json.dumps(result).encode())
        os._exit(0)
    os.close(write)
    with os.fdopen(read) as f:
        data = f.read()
    os.waitpid(pid, 0)
    code, err = json.loads(data)
    return code, err


@pytest.fixture
def open_dir():
    """A folder everyone may enter (pytest's tmp_path is root's only)."""
    d = Path(tempfile.mkdtemp(prefix="looming-perm-"))
    d.chmod(0o755)
    yield d
    shutil.rmtree(d)


@root_only
@pytest.mark.parametrize("case", ["folder", "video", "config", "out"])
def test_permission_denied_is_named(open_dir, case):
    img = texture((48, 64), seed=4)
    folder = open_dir / "frames"
    folder.mkdir()
    for i in range(3):
        cv2.imwrite(str(folder / f"f{i}.png"), img)
    folder.chmod(0o755)
    out = open_dir / "out"
    argv = ["run", str(folder), "--out", str(out), "--no-progress"]
    if case == "folder":
        folder.chmod(0o700)
        expect = f"cannot read the image folder {folder}: permission denied"
    elif case == "video":
        video = open_dir / "v.mp4"
        w = cv2.VideoWriter(str(video), cv2.VideoWriter.fourcc(*"mp4v"), 10.0, (64, 48))
        for _ in range(5):
            w.write(cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
        w.release()
        video.chmod(0o600)
        argv[1] = str(video)
        expect = f"cannot read the video file {video}: permission denied"
    elif case == "config":
        cfg = open_dir / "c.toml"
        cfg.write_text("[features]\nmax_corners = 100\n")
        cfg.chmod(0o600)
        argv += ["--config", str(cfg)]
        expect = f"cannot read the configuration file {cfg}: permission denied"
    else:
        argv[3] = str(open_dir / "locked" / "out")
        (open_dir / "locked").mkdir(mode=0o755)
        expect = "cannot create the output folder"
    code, err = as_nobody(argv)
    assert "Traceback" not in err, err
    assert code == 2, err
    assert expect in err.strip().splitlines()[-1]
    if case == "out":
        assert "permission denied" in err
