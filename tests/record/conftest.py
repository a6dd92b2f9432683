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


#: a short flight (a few seconds of small frames) so that the test stays quick
SHORT_SCENARIO = """
name = "short-tree"
description = "a tree 3.5 m ahead, the goal before it: a short flight for the report test"
[drone]
start = [0.0, 0.0, 1.0]
speed_mps = 1.0
radius_m = 0.3
goal_x_m = 2.5
max_time_s = 4.0
[camera]
width = 320
height = 180
hfov_deg = 90.0
fps = 10.0
latency_s = 0.0
noise_std = 2.0
[[obstacles]]
kind = "tree"
position = [3.5, 0.0]
radius_m = 0.3
height_m = 4.5
texture = "bark"
[scene]
ground = "grass"
backdrop_trees = 4
[randomize]
seed = 1
"""


@pytest.fixture
def short_scenario(tmp_path):
    """A scenario file of a few seconds of small frames (needs Panda3D)."""
    pytest.importorskip("panda3d", reason="needs the simulator (pip install 'looming[sim]')")
    path = tmp_path / "short.toml"
    path.write_text(SHORT_SCENARIO)
    return path
