"""``looming fly`` on frames of a size looming does not take: refused with one sentence, as
``looming run`` refuses them, and the vehicle never gets a forward command from them (a dry run
on a source: the commands that would have been sent are in sent.jsonl)."""

from __future__ import annotations

import json

import cv2
import numpy as np

from looming._cli.main import main


def test_fly_refuses_huge_frames_and_sends_no_forward_command(tmp_path, capsys):
    frames = tmp_path / "huge"
    frames.mkdir()
    rng = np.random.default_rng(0)
    for i in range(6):
        cv2.imwrite(str(frames / f"f_{i}.png"), rng.integers(0, 255, (40, 4200, 3), np.uint8))
    out = tmp_path / "flight"
    code = main(["fly", "--vehicle", "tello", "--connect", "127.0.0.1", "--source", str(frames),
                 "--dry-run", "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("looming: error: ") and "4200x40 px, larger than looming takes" in last
    assert "the vehicle hovered, then landed" in last and "Traceback" not in err
    sent = [json.loads(line) for line in (out / "sent.jsonl").read_text().splitlines()]
    assert sent and {s["command"] for s in sent} <= {"hover", "land"}
    assert all(s["velocity"][0] == 0.0 for s in sent)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["flight"]["refused_frames"] == 6 and summary["processed"] == 0
