"""SIGINT, SIGTERM and SIGHUP sent to ``looming run`` and ``looming sim`` mid-way, from another
process as a user's Ctrl-C, ``kill`` or closed terminal would: every output is valid (the videos
decode, the JSON parses, every frames.jsonl line is whole), keeps what was done and says how the
work ended. (Background jobs of a non-interactive shell ignore SIGINT: hence Python's
subprocess.)"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import pytest

from looming.sources.synthetic import texture

SIGNALS = ["SIGINT", "SIGTERM", "SIGHUP"]
EXIT = {"SIGINT": 130, "SIGTERM": 143, "SIGHUP": 129}


def decoded_frames(path: Path) -> int:
    """Frames OpenCV (FFmpeg) decodes from the video: 0 when it does not play."""
    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


def whole_lines(path: Path) -> list[dict]:
    """Every line of a JSON Lines file, each parsed; fails on a partial or broken line."""
    text = path.read_text(encoding="utf-8")
    assert text == "" or text.endswith("\n"), f"{path}: the last line is partial"
    return [json.loads(line) for line in text.splitlines()]


@pytest.fixture(scope="module")
def long_folder(tmp_path_factory):
    """600 small frames of a texture growing slowly (a run of several seconds)."""
    folder = tmp_path_factory.mktemp("long")
    base = texture((240, 320), seed=3)
    for i in range(600):
        s = 1.0 + 0.002 * i
        m = cv2.getRotationMatrix2D((160, 120), 0.0, s)
        cv2.imwrite(str(folder / f"f_{i:04d}.png"), cv2.warpAffine(base, m, (320, 240)))
    return folder


def start(args: list[str]) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "looming", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def wait_for(proc: subprocess.Popen, ready, timeout_s: float = 120.0) -> None:
    t0 = time.monotonic()
    while not ready():
        assert proc.poll() is None, f"ended before the signal: {proc.communicate()[1][-2000:]}"
        assert time.monotonic() - t0 < timeout_s, "never got mid-way"
        time.sleep(0.05)


def lines_in(path: Path) -> int:
    try:
        return path.read_bytes().count(b"\n")
    except OSError:
        return 0


@pytest.mark.parametrize("signame", SIGNALS)
def test_run_stopped_mid_way_keeps_valid_outputs(long_folder, tmp_path, signame):
    out = tmp_path / "out"
    proc = start(["run", str(long_folder), "--out", str(out), "--no-progress"])
    try:
        wait_for(proc, lambda: lines_in(out / "frames.jsonl") >= 8)
        proc.send_signal(getattr(signal, signame))
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == EXIT[signame], err
    assert "Traceback" not in err
    assert f"stopped by {signame}" in err
    records = whole_lines(out / "frames.jsonl")
    assert 8 <= len(records) < 600
    assert [r["frame"] for r in records] == list(range(len(records)))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ended"] == signame
    assert summary["frames_written"] == len(records)
    assert summary["processed"] == len(records)  # a frame is done whole or not started
    assert decoded_frames(out / "annotated.mp4") == summary["video_frames"] == len(records)


def test_an_ignored_signal_stays_ignored_as_under_nohup(long_folder, tmp_path):
    """``nohup looming run ...`` ignores SIGHUP so that the run outlives its terminal: a hang-up
    mid-way leaves it running to the end (exit 0), while SIGTERM still stops it."""
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "looming", "run", str(long_folder), "--out",
                             str(out), "--no-progress"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGHUP, signal.SIG_IGN))
    try:
        wait_for(proc, lambda: lines_in(out / "frames.jsonl") >= 8)
        proc.send_signal(signal.SIGHUP)
        wait_for(proc, lambda: lines_in(out / "frames.jsonl") >= 40)  # it goes on
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == EXIT["SIGTERM"], err
    assert json.loads((out / "summary.json").read_text())["ended"] == "SIGTERM"
    assert "SIGHUP" not in err


def test_stop_while_loading_is_one_line(tmp_path):
    """Ctrl-C while the program loads (here: as soon as OpenCV is mapped, before the source
    opens) is one line and status 130, no traceback. (A signal within the interpreter's own
    start-up, before any looming code runs, is Python's to report.)"""
    maps = Path("/proc/self/maps")
    if not maps.exists():
        pytest.skip("needs /proc to see the program load")
    proc = start(["run", "synthetic", "--out", str(tmp_path / "o"), "--no-progress"])
    try:
        wait_for(proc, lambda: "cv2" in Path(f"/proc/{proc.pid}/maps").read_text(), 60.0)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert "Traceback" not in err, err
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1].startswith("looming: stopped by SIGINT")


def caught(pid: int) -> int:
    """The signals ``pid`` catches (its SigCgt mask), 0 when it cannot be read."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("SigCgt:"):
                return int(line.split()[1], 16)
    except (OSError, ValueError):
        pass
    return 0


@pytest.mark.parametrize("how", ["console-script", "python -m"])
def test_a_signal_the_moment_the_handlers_are_in_is_one_line(tmp_path, how):
    """The handlers go in before anything of ours is imported (Python itself catches only
    SIGINT, so a caught SIGTERM means ours are in): a Ctrl-C from that moment is one line."""
    if not Path("/proc/self/status").exists():
        pytest.skip("needs /proc to see the handlers go in")
    script = Path(sys.executable).parent / "looming"
    if how == "console-script" and not script.exists():
        pytest.skip(f"no console script {script} (the package is not installed in this venv)")
    argv = [str(script)] if how == "console-script" else [sys.executable, "-m", "looming"]
    proc = subprocess.Popen([*argv, "run", "synthetic", "--out", str(tmp_path / "o"),
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        t0 = time.monotonic()
        while not caught(proc.pid) & (1 << (signal.SIGTERM - 1)):
            assert proc.poll() is None and time.monotonic() - t0 < 60, "never installed"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert "Traceback" not in err, err
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["looming: stopped by SIGINT"] or \
        err.strip().splitlines()[-1].startswith("looming: stopped by SIGINT"), err


def test_a_second_signal_does_not_break_the_outputs(long_folder, tmp_path):
    out = tmp_path / "out"
    proc = start(["run", str(long_folder), "--out", str(out), "--no-progress"])
    try:
        wait_for(proc, lambda: lines_in(out / "frames.jsonl") >= 8)
        proc.send_signal(signal.SIGTERM)
        proc.send_signal(signal.SIGINT)
        proc.send_signal(signal.SIGHUP)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    summary = json.loads((out / "summary.json").read_text())
    # pending signals are handled in the order of their numbers: the first one counts
    assert summary["ended"] in SIGNALS and proc.returncode == EXIT[summary["ended"]], err
    assert "Traceback" not in err
    assert len(whole_lines(out / "frames.jsonl")) == summary["frames_written"]
    assert decoded_frames(out / "annotated.mp4") == summary["video_frames"]


def test_a_rerun_replaces_the_earlier_outputs(tmp_path):
    from looming._cli.main import main

    out = tmp_path / "out"
    assert main(["run", "synthetic", "--out", str(out), "--no-progress",
                 "--max-frames", "5"]) == 0
    assert (out / "annotated.mp4").exists()
    assert main(["run", "synthetic", "--out", str(out), "--no-progress", "--no-video",
                 "--max-frames", "3"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["frames.jsonl", "summary.json"]
    assert len(whole_lines(out / "frames.jsonl")) == 3


SCENARIO = """
name = "signals"
description = "short runs to stop mid-way"
[drone]
start = [0.0, 0.0, 1.0]
speed_mps = 1.0
radius_m = 0.3
goal_x_m = 2.5
max_time_s = 5.0
[camera]
width = 160
height = 120
hfov_deg = 90.0
fps = 15.0
latency_s = 0.0
noise_std = 2.0
[scene]
backdrop_trees = 2
[[obstacles]]
kind = "tree"
position = [6.0, 0.0]
radius_m = 0.3
height_m = 4.5
"""


@pytest.mark.parametrize("signame", SIGNALS)
def test_sim_stopped_mid_way_keeps_the_finished_runs(tmp_path, signame):
    pytest.importorskip("panda3d.core", reason="the simulator needs panda3d (looming[sim])")
    scenario = tmp_path / "s.toml"
    scenario.write_text(SCENARIO)
    out = tmp_path / "sim"

    def finished_runs() -> int:
        try:
            return len(json.loads((out / "results.json").read_text())["runs"])
        except (OSError, ValueError, KeyError):
            return 0

    proc = start(["sim", str(scenario), "--runs", "4", "--video", "--out", str(out),
                  "--no-progress"])
    try:
        wait_for(proc, lambda: finished_runs() >= 1 and (out / "run_1.mp4").exists())
        time.sleep(0.3)  # into run 1's flight
        proc.send_signal(getattr(signal, signame))
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == EXIT[signame], err
    assert "Traceback" not in err
    doc = json.loads((out / "results.json").read_text())
    assert doc["ended"] == signame and doc["runs_requested"] == 4
    n = len(doc["runs"])
    assert 1 <= n < 4 and doc["summary"]["runs"] == n
    assert all(r["end"] in ("goal", "collision", "timeout") for r in doc["runs"])
    for k in range(n):
        assert decoded_frames(out / f"run_{k}.mp4") == doc["runs"][k]["frames"]
    interrupted = out / f"run_{n}.mp4"
    if interrupted.exists():  # the run under way: its video is finished too
        assert decoded_frames(interrupted) >= 1
    assert (out / "paths.png").exists() and cv2.imread(str(out / "paths.png")) is not None
    assert not list(out.glob(".*tmp"))


def test_a_signal_swallowed_while_loading_still_stops_with_one_line(monkeypatch, capsys):
    """A library whose import catches every exception would swallow the exception a Ctrl-C
    raises while the program loads, and the work would go on (one possible cause of a run that
    ended with exit 0 after the signal, seen once under load): the signal is noted, and the
    command line stops before any work."""
    import _looming_main
    from looming._cli.main import main

    monkeypatch.setattr(_looming_main, "RECEIVED", [int(signal.SIGTERM)])
    assert main(["config", "show"]) == 128 + int(signal.SIGTERM)
    out = capsys.readouterr()
    assert out.err.strip() == "looming: stopped by SIGTERM" and out.out == ""
    monkeypatch.setattr(_looming_main, "RECEIVED", [])
    assert main(["config", "show"]) == 0
