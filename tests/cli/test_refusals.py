"""What a careless user typed, from the stress test of issue 13 (docs/robustness.md): each is
refused before any work, with one sentence that names the real cause, exit status 2; and no
output of an earlier command is touched."""

from __future__ import annotations

import io
from contextlib import redirect_stderr
from pathlib import Path

import pytest

from looming._cli.main import main
from tests.eval.conftest import _write_sequence


def run_cli(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = int(exc.code or 0)
    return code, err.getvalue()


@pytest.fixture
def place(tmp_path: Path) -> Path:
    _write_sequence(tmp_path / "coll" / "s0", list(range(5)), [0, 0, 0, 1, 1])
    (tmp_path / "a-file").write_text("not a folder\n")
    (tmp_path / "frames").mkdir()
    (tmp_path / "probe.toml").write_text("[probe]\ntasks = 1\n")
    (tmp_path / "sim-out").mkdir()
    (tmp_path / "sim-out" / "results.json").write_text('{"runs": "many"}')
    return tmp_path


CASES = [
    (["run", "", "--no-progress"], "the source is empty ('')"),
    (["run", "cam:abc", "--no-progress"], "cannot open camera abc: give cam:N with N the "
     "camera's number"),
    (["run", "http://127.0.0.1:9/x.mp4", "--no-progress"], "cannot open the stream "
     "http://127.0.0.1:9/x.mp4: nothing answers there"),
    (["eval", "speed", "--video", "{p}/frames", "--out", "{p}/o"], "--video {p}/frames is a "
     "folder: give a video file"),
    (["eval", "collision", "{p}/coll", "--out", "", "--no-progress"], "the output folder is "
     "empty ('')"),
    (["eval", "collision", "{p}/coll", "--out", "{p}/a-file", "--no-progress"],
     "the output folder {p}/a-file is a file: give a folder"),
    (["experiments", "--modes", "proposed,proposed", "--runs", "1"], "--modes "
     "proposed,proposed: a mode is named twice"),
    (["experiments", "--seeds", "3,d,3", "--runs", "1"], "--seeds 3,d,3: a seed is named twice"),
    (["experiments", "--out", "{p}/a-file", "--runs", "1", "--modes", "proposed"],
     "the output folder {p}/a-file is a file: give a folder"),
    (["report", "{p}", "--max-video-mb", "nan"], "argument --max-video-mb: must be a number in "
     "[0, 100000] MB, got nan"),
    (["run", "synthetic", "--foxglove", "--foxglove-port", "nan"], "argument --foxglove-port: "
     "must be an integer in [0, 65535], got nan"),
    (["sweep", "{p}/a-file", "--workers", "0"], "argument --workers: must be an integer in "
     "[1, 256], got 0"),
    (["sweep", "{p}/probe.toml", "--out", "", "--no-progress"], "the output folder is empty"),
    (["sweep", "{p}/probe.toml", "--out", "{p}/a-file", "--no-progress"], "the output folder "
     "{p}/a-file is a file: give a folder"),
    (["report", "{p}/sim-out"], "looming report: {p}/sim-out/results.json is damaged or not "
     "looming's output (AttributeError"),
]


@pytest.mark.parametrize("argv,message", CASES, ids=[" ".join(a[:2]) + f" {i}"
                                                     for i, (a, _) in enumerate(CASES)])
def test_refused_in_one_sentence(place, monkeypatch, argv, message):
    monkeypatch.chdir(place)
    argv = [a.replace("{p}", str(place)) for a in argv]
    code, err = run_cli(argv)
    assert code == 2, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert message.replace("{p}", str(place)) in last, last
    assert last.startswith("looming")
    assert not (place / "collision.json").exists()  # --out '' wrote into the current folder
