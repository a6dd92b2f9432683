"""An evaluation stopped by a signal part of the way writes its report over what finished,
marked with how it ended (a real signal to this process at a chosen frame, through the command
line's handler); the library call lets the stop go on, carrying that report.
(tests/cli/test_stop_pools_and_eval.py sends the signals from another process.)"""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest

from looming.errors import Stopped

N_SEQ, N_FRAMES = 4, 20


@pytest.fixture
def collision_data(tmp_path: Path, write_sequence) -> Path:  # type: ignore[no-untyped-def]
    root = tmp_path / "collision"
    for k in range(N_SEQ):
        write_sequence(root / f"seq{k}", list(range(N_FRAMES)), [0] * 15 + [1] * 5, seed=k)
    return root


def _signal_after(monkeypatch, module, name: str, calls: int, signum: int = signal.SIGTERM):
    """Make ``module.name`` send this process ``signum`` (a real signal, through the command
    line's handler) on its ``calls``-th call."""
    real = getattr(module, name)
    n = {"calls": 0}

    def patched(*a, **k):  # type: ignore[no-untyped-def]
        n["calls"] += 1
        if n["calls"] == calls:
            os.kill(os.getpid(), signum)
        return real(*a, **k)

    monkeypatch.setattr(module, name, patched)


def _run_cli(argv: list[str], capsys) -> tuple[int, str]:  # type: ignore[no-untyped-def]
    from looming._cli.main import main

    code = main(argv)
    return code, capsys.readouterr().err


def test_eval_foreground_stopped_writes_the_frames_scored(cdnet_dir, tmp_path, monkeypatch,
                                                          capsys):
    import looming.eval.bgs as bgs

    _signal_after(monkeypatch, bgs, "_frame", 15)  # frame 15: the 5th scored one (11-30)
    code, err = _run_cli(["eval", "foreground", str(cdnet_dir), "--out", str(tmp_path),
                          "--no-progress"], capsys)
    assert code == 143, err
    assert err.strip().splitlines()[-1].startswith("looming: stopped by SIGTERM; kept the 5 of "
                                                   "20 frames")
    doc = json.loads((tmp_path / "foreground.json").read_text())
    assert doc["ended"] == "SIGTERM" and doc["done"] == {"frames": 5, "planned": 20}
    # the frame under way when the signal came was scored whole, by all four variants
    assert {v["frames"] for v in doc["variants"].values()} == {5}
    assert (tmp_path / "foreground_error.png").exists()


def test_eval_tracking_stopped_before_its_headline_still_writes(middlebury_dir, tmp_path,
                                                                monkeypatch, capsys):
    import looming.eval.tracking as tracking

    _signal_after(monkeypatch, tracking, "track_points", 1, signal.SIGINT)
    code, err = _run_cli(["eval", "tracking", str(middlebury_dir), "--out", str(tmp_path),
                          "--no-progress"], capsys)
    assert code == 130, err
    doc = json.loads((tmp_path / "tracking.json").read_text())
    assert doc["ended"] == "SIGINT" and doc["done"]["runs"] == 0
    assert "Stopped by SIGINT after 0 of" in (tmp_path / "tracking.md").read_text()


def test_a_complete_evaluation_says_so(middlebury_dir, tmp_path, capsys):
    code, err = _run_cli(["eval", "tracking", str(middlebury_dir), "--out", str(tmp_path),
                          "--no-progress"], capsys)
    assert code == 0, err
    assert json.loads((tmp_path / "tracking.json").read_text())["ended"] == "complete"


def test_the_library_gets_the_partial_report_with_the_stop(tmp_path, collision_data,
                                                           monkeypatch):
    """``evaluate()`` lets the stop go on (a library call is not the command line), carrying
    the report of what finished."""
    import looming.eval.collision as collision
    from looming.eval.registry import evaluate

    real = collision.run_sequence
    calls = {"n": 0}

    def stop_on_third(*a, **k):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        if calls["n"] == 3:
            raise Stopped("SIGTERM")
        return real(*a, **k)

    monkeypatch.setattr(collision, "run_sequence", stop_on_third)
    with pytest.raises(Stopped) as info:
        evaluate("collision", collision_data, onsets=False)
    rep = info.value.report  # type: ignore[attr-defined]
    assert rep.ended == "SIGTERM" and rep.data["done"] == {"sequences": 2, "planned": N_SEQ}
