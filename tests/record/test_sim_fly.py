"""``looming sim --record``: the 3-D scene (the world's obstacles, the drone's pose and path) with
the camera channels, one file per run."""

from __future__ import annotations

import json

import pytest

from looming._cli.main import main

mcap_reader = pytest.importorskip("mcap.reader")
mcap_decoder = pytest.importorskip("mcap_protobuf.decoder")
pytest.importorskip("foxglove")


def _messages(path, topic):
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[mcap_decoder.DecoderFactory()])
        if topic.startswith(("/looming", "/vehicle")):
            return [json.loads(m.data) for _, _, m in reader.iter_messages(topics=[topic])]
        return [d for _, _, _, d in reader.iter_decoded_messages(topics=[topic],
                                                                  log_time_order=True)]


def test_a_sim_recording_holds_the_world_the_pose_and_the_path(tmp_path, short_scenario):
    out = tmp_path / "sim"
    assert main(["sim", str(short_scenario), "--out", str(out), "--no-progress",
                 "--record", str(tmp_path / "flight.mcap")]) == 0
    results = json.loads((out / "results.json").read_text())
    run = results["runs"][0]
    rec = tmp_path / "flight.mcap"
    (world,) = _messages(rec, "/sim/world")
    tree = next(e for e in world.entities if e.id.startswith("obstacle"))
    (cyl,) = tree.cylinders
    assert (cyl.pose.position.x, cyl.pose.position.y) == pytest.approx(
        tuple(run["obstacles"][0]["position"]), abs=1e-6)
    assert cyl.size.z == pytest.approx(4.5)
    goal = next(e for e in world.entities if e.id == "goal")
    assert goal.lines[0].points[0].x == pytest.approx(2.5)
    frames = _messages(rec, "/looming/frame")
    tfs = _messages(rec, "/tf")
    drones = _messages(rec, "/sim/drone")
    health = _messages(rec, "/looming/failsafe")
    sent = _messages(rec, "/looming/frame")
    assert len(frames) == len(tfs) == len(drones) == len(health) == len(sent) > 10
    assert len(frames) <= run["frames"]  # delivered frames; the repeated ones are not processed
    assert health[0]["health"] == "ok" and all("sent" in f for f in frames)
    xs = [tf.transforms[0].translation.x for tf in tfs]
    assert tfs[0].transforms[0].parent_frame_id == "world"
    assert tfs[0].transforms[0].child_frame_id == "drone"
    assert tfs[0].transforms[1].child_frame_id == "camera"
    assert xs == sorted(xs) and xs[-1] > xs[0] + 1.0  # it flew forward
    # the path grows by one point a frame and ends where the drone is
    paths = [next(e for e in d.entities if e.id == "path").lines[0].points for d in drones]
    assert [len(p) for p in paths] == list(range(1, len(paths) + 1))
    assert paths[-1][-1].x == pytest.approx(xs[-1])
    assert abs(xs[-1] - run["path"][-1][1]) < 0.2  # the recorded pose is the simulator's


def test_several_runs_get_a_file_each(tmp_path, short_scenario):
    out = tmp_path / "sim"
    assert main(["sim", str(short_scenario), "--out", str(out), "--no-progress", "--runs", "2",
                 "--record", str(tmp_path / "f.mcap")]) == 0
    assert (tmp_path / "f_run0.mcap").exists() and (tmp_path / "f_run1.mcap").exists()
    assert not (tmp_path / "f.mcap").exists()
