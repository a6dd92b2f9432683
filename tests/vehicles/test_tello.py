"""The Tello adapter against a Tello SDK peer on 127.0.0.1 (commands, rc, keep-alive, video),
and ``looming fly --vehicle tello`` on the recorded clip streamed by the peer as H.264."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from peerkit import encode_h264, read_clip, texture_frames, wait_until

from looming.types import Velocity
from looming.vehicles.tello import (
    TelloConfig,
    TelloVehicle,
    parse_address,
    parse_state,
    rc_values,
)


@pytest.mark.parametrize(
    ("velocity", "expected"),
    [
        (Velocity(0.5, 0.0, 0.0, 0.0), (0, 50, 0, 0)),                # forward
        (Velocity(0.0, 0.3, 0.0, 0.0), (-30, 0, 0, 0)),               # left = negative a
        (Velocity(0.0, 0.0, -0.2, 0.0), (0, 0, -20, 0)),              # down
        (Velocity(0.0, 0.0, 0.0, 0.875), (0, 0, 0, -50)),             # CCW = negative d
        (Velocity(5.0, -9.0, 3.0, -20.0), (100, 100, 100, 100)),      # clamped
    ],
    ids=["forward", "left", "down", "yaw-left", "clamped"],
)
def test_rc_mapping(velocity, expected):
    assert rc_values(velocity, TelloConfig(rc_full_scale_mps=1.0, rc_full_scale_radps=1.75)) \
        == expected


def test_parse_state_and_address():
    st = parse_state("mid:-1;mpry:0,0,0;pitch:2;h:80;bat:87;baro:12.30;\r\n")
    assert st["bat"] == 87 and st["h"] == 80 and st["baro"] == pytest.approx(12.3)
    assert "mpry" not in st
    assert parse_address("192.168.10.1", 8889) == ("192.168.10.1", 8889)
    assert parse_address("127.0.0.1:16001", 8889) == ("127.0.0.1", 16001)


def connected(peer, cfg) -> TelloVehicle:  # type: ignore[no-untyped-def]
    vehicle = TelloVehicle(peer.address, cfg.tello)
    vehicle.connect()
    return vehicle


def test_keep_alive_and_setpoint_timeout(tello_peer, tello_config):
    """Flying, the adapter re-sends rc by itself (the Tello lands after 15 s without a command),
    and a set-point that is not renewed turns into hover."""
    peer = tello_peer()
    vehicle = connected(peer, tello_config())
    try:
        vehicle.takeoff()
        vehicle.send_velocity(Velocity(0.6, 0.0, 0.0, 0.0))
        time.sleep(1.5)  # nobody renews the set-point
        assert vehicle.state().link_ok and vehicle.state().battery_pct == 87
    finally:
        vehicle.land()
        vehicle.close()
    rc = peer.rc()
    gaps = np.diff([t for t, _ in rc])
    assert len(rc) >= 15 and gaps.max() < 1.0
    values = [v for _, v in rc]
    last_forward = max(i for i, v in enumerate(values) if v == (0, 60, 0, 0))
    after = values[last_forward + 1:]
    assert len(after) >= 5 and set(after) == {(0, 0, 0, 0)}  # the stale set-point became hover
    assert "auto-land" not in peer.names()


def test_takeoff_land_emergency_reach_the_peer(tello_peer, tello_config):
    peer = tello_peer()
    vehicle = connected(peer, tello_config())
    try:
        vehicle.takeoff()
        assert peer.flying and vehicle.state().flying
        vehicle.emergency_stop()
        assert wait_until(lambda: "emergency" in peer.names(), 2.0)
        assert not peer.flying
    finally:
        vehicle.close()


def test_video_arrives_bgr(tello_peer, tello_config):
    """The peer streams red frames (BGR 0, 0, 255); the adapter hands out BGR."""
    red = np.zeros((240, 320, 3), np.uint8)
    red[:, :, 2] = 230
    peer = tello_peer(encode_h264([red] * 10, 30.0, gop=5), loop_video=True)
    vehicle = connected(peer, tello_config())
    try:
        source = vehicle.video_source()
        assert source is not None and source.live
        frame = next(iter(source.frames()))
    finally:
        vehicle.close()
    b, g, r = (float(frame.image[:, :, i].mean()) for i in range(3))
    assert frame.image.shape == (240, 320, 3)
    assert r > 180 and b < 40 and g < 40


def test_no_tello_is_one_clear_error(tello_config):
    from peerkit import free_port

    from looming.errors import LoomingError

    cfg = tello_config()
    vehicle = TelloVehicle(f"127.0.0.1:{free_port()}", cfg.tello)
    vehicle.CONNECT_TIMEOUT_S = 0.2
    with pytest.raises(LoomingError, match="no Tello answered"):
        vehicle.connect()


def test_fly_tello_on_the_bottle_clip(tello_peer, tello_config, clip, tmp_path):
    """``looming fly --vehicle tello``: the peer streams the clip as the Tello's camera; the rc
    commands turn away (non-zero roll) as the bottle grows, then the stream ends and the
    fail-safe hovers and lands."""
    from looming._cli.main import main

    frames, fps = read_clip(clip)
    peer = tello_peer(encode_h264(frames, fps), fps)
    cfg = tello_config()
    out = tmp_path / "flight"
    code = main(["fly", "--vehicle", "tello", "--connect", peer.address, "--out", str(out),
                 "--no-progress", "--set", f"tello.state_port={cfg.tello.state_port}",
                 "--set", f"tello.video_port={cfg.tello.video_port}",
                 "--set", "safety.land_after_s=0.5"])
    assert code == 0
    records = [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]
    summary = json.loads((out / "summary.json").read_text())
    assert len(records) > 0.5 * len(frames)
    assert summary["flight"]["land_reason"].startswith("newest frame is")  # stream ended
    rc = [v for _, v in peer.rc()]
    first_forward = next(i for i, (a, b, _, _) in enumerate(rc) if b > 50 and a == 0)
    first_turn = next(i for i, (a, _, _, _) in enumerate(rc) if a != 0)
    assert first_forward < first_turn   # flew forward first, then turned away
    assert peer.names()[-1] == "land"
    avoid = summary["first_avoid"]
    assert avoid is not None and avoid["command"] in ("left", "right")
    print(f"tello: {len(peer.rc())} rc, first avoid at clip frame {avoid['frame']}")


def test_texture_frames_fly_forward(tello_peer, tello_config, tmp_path):
    """Sanity of the fail-safe tests' input: a static texture is 'forward' to the pipeline."""
    from looming.perception.pipeline import Pipeline

    p = Pipeline()
    commands = [p.process(img, i / 30.0, i).command.value
                for i, img in enumerate(texture_frames(20))]
    assert commands[-1] == "forward"
