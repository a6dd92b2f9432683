"""``looming fly --record``: a flight against the Tello peer on loopback, recorded: what was sent
to the vehicle after every frame, the fail-safe's state and the vehicle's reported state, with
the camera channels (docs/record.md)."""

from __future__ import annotations

import json

import pytest
from peerkit import encode_h264, read_clip

mcap_reader = pytest.importorskip("mcap.reader")
pytest.importorskip("foxglove", reason="needs foxglove-sdk (pip install 'looming[foxglove]')")


def _json(path, topic):
    with open(path, "rb") as f:
        return [json.loads(m.data)
                for _, _, m in mcap_reader.make_reader(f).iter_messages(topics=[topic],
                                                                         log_time_order=True)]


def test_a_recorded_tello_flight(tello_peer, tello_config, clip, tmp_path):
    from looming._cli.main import main

    frames, fps = read_clip(clip, max_frames=60)
    peer = tello_peer(encode_h264(frames, fps), fps)
    cfg = tello_config()
    out = tmp_path / "flight"
    rec = tmp_path / "flight.mcap"
    code = main(["fly", "--vehicle", "tello", "--connect", peer.address, "--out", str(out),
                 "--no-progress", "--set", f"tello.state_port={cfg.tello.state_port}",
                 "--set", f"tello.video_port={cfg.tello.video_port}",
                 "--set", "safety.land_after_s=0.5", "--record", str(rec)])
    assert code == 0
    records = [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]
    processed = [r for r in records if "threat" in r]
    sent = _json(rec, "/vehicle/sent")
    state = _json(rec, "/vehicle/state")
    health = _json(rec, "/looming/failsafe")
    frames_ch = _json(rec, "/looming/frame")
    summary = json.loads((out / "summary.json").read_text())
    recorded = summary["record"]["written"]
    assert recorded + summary["record"]["dropped"] == len(processed)
    assert len(sent) == len(state) == len(health) == len(frames_ch) == recorded > 10
    by_frame = {r["frame"]: r for r in processed}
    for msg in sent:  # what frames.jsonl says was sent after that frame
        want = by_frame[msg["frame"]]["sent"]
        assert msg["command"] == want["command"] and msg["health"] == want["health"]
        assert [msg["vx_mps"], msg["vy_mps"], msg["vz_mps"], msg["yaw_rate_radps"]] == want[
            "velocity"]
    assert all(s["link_ok"] for s in state)  # the peer answered throughout
    assert {h["health"] for h in health} <= {"ok", "stale", "perception-error", "link-lost",
                                              "landing"}
    assert any(h["health"] == "ok" and h["code"] == 0 for h in health)
