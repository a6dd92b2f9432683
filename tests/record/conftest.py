"""A recorded run shared by the recording tests: ``looming run`` on a generated approach clip with
``--record`` and ``--rerun-save``."""

from __future__ import annotations

import json

import pytest

from looming._cli.main import main
from looming.sources.synthetic import ApproachScene, write_video


@pytest.fixture(scope="session")
def clip(tmp_path_factory):
    path = tmp_path_factory.mktemp("clip") / "approach.mp4"
    write_video(str(path), ApproachScene(centre_x=0.5, z0_m=5.0))
    return path


@pytest.fixture(scope="session")
def recorded(clip, tmp_path_factory):
    """``(out_dir, frames.jsonl records)`` of a run recorded to out/run.mcap and out/run.rrd."""
    pytest.importorskip("foxglove", reason="needs foxglove-sdk (pip install 'looming[foxglove]')")
    pytest.importorskip("rerun", reason="needs rerun-sdk (pip install 'looming[rerun]')")
    out = tmp_path_factory.mktemp("recorded")
    assert main(["run", str(clip), "--out", str(out), "--no-progress", "--record",
                 str(out / "run.mcap"), "--rerun-save", str(out / "run.rrd")]) == 0
    records = [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]
    return out, records
