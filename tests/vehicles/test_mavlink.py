"""The MAVLink adapter against a pymavlink peer playing PX4 or ArduPilot on 127.0.0.1, and
``looming fly --vehicle mavlink`` on the recorded clip."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from peerkit import wait_until

from looming.types import Obstacle, Velocity
from looming.vehicles.mavlink import MavlinkConfig
from looming.vehicles.obstacle_distance import obstacle_distances_cm

AUTOPILOTS = ["px4", "ardupilot"]


def connected(peer, **cfg):  # type: ignore[no-untyped-def]
    from looming.vehicles.mavlink import MavlinkVehicle

    vehicle = MavlinkVehicle(peer.address, MavlinkConfig(ack_timeout_s=1.0, **cfg))
    vehicle.connect()
    return vehicle


@pytest.mark.parametrize("autopilot", AUTOPILOTS)
def test_takeoff_sequence_and_body_frame_setpoints(mavlink_peer, autopilot):
    peer = mavlink_peer(autopilot)
    vehicle = connected(peer)
    try:
        assert vehicle.state().link_ok
        vehicle.takeoff()
        assert vehicle.state().armed and vehicle.state().flying
        assert vehicle.state().mode == ("OFFBOARD" if autopilot == "px4" else "GUIDED")
        vehicle.send_velocity(Velocity(1.0, 0.5, 0.2, 0.3))  # FLU: forward, left, up, CCW
        assert wait_until(lambda: peer.setpoints and peer.setpoints[-1].vx == 1.0, 2.0)
        vehicle.land()
    finally:
        vehicle.close()
    sp = next(s for s in peer.setpoints if s.vx == 1.0)
    # FRD on the wire: right, down and clockwise are positive
    assert (sp.vy, sp.vz, sp.yaw_rate) == pytest.approx((-0.5, -0.2, -0.3))
    assert sp.frame == (8 if autopilot == "px4" else 9)  # BODY_NED / BODY_OFFSET_NED
    assert sp.type_mask & 0b111 == 0b111 and not sp.type_mask & 0b111000  # velocity only
    names = [c for _, c, _ in peer.commands]
    if autopilot == "px4":  # arm, take off, stream, then OFFBOARD (refused without stream)
        assert names[:3] == [400, 22, 176]
        assert peer.events[0][1] == "takeoff 1.50"
    else:                   # GUIDED, arm, take off
        assert names[:3] == [176, 400, 22]
        assert [c[2][6] for c in peer.commands if c[1] == 22] == [1.5]
    assert names[-1] == 21 and peer.events[-1][1] == "land"
    assert peer.gcs_heartbeats >= 1


@pytest.mark.parametrize("autopilot", AUTOPILOTS)
def test_setpoints_stream_by_themselves(mavlink_peer, autopilot):
    """Without new commands the held set-point is streamed (>= 10 Hz configured): PX4 stays in
    OFFBOARD and ArduPilot's 3 s guided velocity time-out never fires."""
    peer = mavlink_peer(autopilot)
    vehicle = connected(peer)
    try:
        vehicle.takeoff()
        t0 = time.monotonic()
        time.sleep(1.0)
        window = [s for s in peer.setpoints if s.t >= t0]
    finally:
        vehicle.land()
        vehicle.close()
    gaps = np.diff([s.t for s in window])
    assert len(window) >= 10 and gaps.max() < 3.0
    assert float(np.median(gaps)) <= 0.1
    assert not any(e in ("offboard lost", "velocity timeout") for _, e in peer.events)
    print(f"{autopilot}: {1.0 / float(np.median(gaps)):.1f} Hz median set-point rate")


def test_lost_heartbeat_is_a_lost_link(mavlink_peer):
    peer = mavlink_peer("px4")
    vehicle = connected(peer, heartbeat_timeout_s=0.3)
    try:
        assert vehicle.state().link_ok
        peer.close()
        assert wait_until(lambda: not vehicle.state().link_ok, 3.0)
    finally:
        vehicle.close()


def test_refused_command_is_one_clear_error(mavlink_peer):
    """ArduPilot refuses a take-off outside GUIDED: forcing the PX4 sequence on it fails with
    the refusal named."""
    from looming.vehicles._link import VehicleError

    peer = mavlink_peer("ardupilot")
    vehicle = connected(peer, autopilot="px4")
    try:
        with pytest.raises(VehicleError, match="refused to take off"):
            vehicle.takeoff()
    finally:
        vehicle.close()


def test_attitude_asked_for_and_given_in_flu(mavlink_peer):
    peer = mavlink_peer("px4")
    peer.attitude = (0.1, 0.2, 0.3)  # FRD: right side down, nose up, turned right
    vehicle = connected(peer, attitude=True)
    try:
        assert wait_until(lambda: any(c == 511 for _, c, _ in peer.commands), 2.0)
        asked = [p for _, c, p in peer.commands if c == 511]
        assert asked[0][0] == 30 and asked[0][1] == pytest.approx(20000)  # 50 Hz
        assert wait_until(lambda: vehicle.attitude_at(time.monotonic()) is not None, 3.0)
        att = vehicle.attitude_at(time.monotonic())
        assert att is not None
        assert (att.yaw_rad, att.pitch_rad, att.roll_rad) == pytest.approx((-0.3, 0.2, 0.1),
                                                                           abs=1e-6)
        before = time.monotonic()
        peer.attitude_on = False  # the stream stops: no attitude for the frames after it
        assert wait_until(lambda: vehicle.attitude_at(time.monotonic()) is None, 2.0)
        assert vehicle.attitude_at(before) is not None  # a frame from before it has one
    finally:
        vehicle.close()


def test_attitude_off_by_default_asks_for_nothing(mavlink_peer):
    peer = mavlink_peer("ardupilot")
    peer.attitude_period_s = 0.02  # an autopilot that streams it anyway
    vehicle = connected(peer)
    try:
        assert wait_until(lambda: vehicle.state().link_ok, 3.0)
        time.sleep(0.2)
        assert not [c for _, c, _ in peer.commands if c == 511]
        assert vehicle.attitude_at(time.monotonic()) is None
    finally:
        vehicle.close()


def test_attitude_on_the_autopilots_clock_interpolated_and_delayed():
    """Samples read in batches are placed by their boot time: the attitude at a frame's time
    is interpolated between the two around it, ``camera_latency_s`` earlier."""
    from looming.vehicles.mavlink import MavlinkVehicle

    vehicle = MavlinkVehicle("udpin:127.0.0.1:0", MavlinkConfig(attitude=True,
                                                               camera_latency_s=0.05))
    t0 = 1000.0  # the monotonic time the autopilot's clock read 0
    for k in range(0, 11):  # 50 Hz, yaw (FRD) turning right at 1 rad/s; read 5 at a time
        boot = 0.02 * k
        read = t0 + 0.02 * (k // 5 * 5 + 5) + 0.003  # each batch read after its last sample
        vehicle._add_attitude(boot, boot, 0.01 * k, 0.0, read)
    vehicle._add_attitude(0.05, 9.0, 9.0, 9.0, t0 + 0.5)  # out of order: ignored
    att = vehicle.attitude_at(t0 + 0.05 + 0.15)  # a frame that arrived 0.05 s after 0.15 s
    assert att is not None
    # the least delayed sample (k = 4 read at 0.103) puts boot 0 at t0 + 0.023
    assert -att.yaw_rad == pytest.approx(0.15 - 0.023, abs=1e-6)
    assert att.pitch_rad == pytest.approx(0.5 * (0.15 - 0.023), abs=1e-6)
    assert vehicle.attitude_at(t0 + 0.05 + 0.2 + 0.023 + 0.11) is None  # past the newest
    vehicle._add_attitude(0.5, 0.0, 0.0, 0.0, t0 + 0.6)  # a hole of 0.3 s in the stream
    assert vehicle.attitude_at(t0 + 0.05 + 0.35 + 0.023) is None
    vehicle._add_attitude(3.0, 0.0, 0.0, 0.0, t0 + 3.1)
    vehicle._add_attitude(0.1, 0.0, 0.0, 0.0, t0 + 5.0)  # rebooted: its clock began again
    assert vehicle.attitudes.times() == [0.1]


def test_fly_mavlink_hands_the_attitude_to_the_pipeline(mavlink_peer, clip, tmp_path,
                                                        attitudes_given):
    """With ``mavlink.attitude`` the frames of the live source find the autopilot's attitude
    at their time (the link's clock and the frames' are the same) and the pipeline gets it."""
    from looming._cli.main import main

    peer = mavlink_peer("px4")
    peer.attitude = (0.0, 0.05, 0.2)
    code = main(["fly", "--vehicle", "mavlink", "--connect", peer.address,
                 "--source", str(clip), "--out", str(tmp_path / "flight"), "--no-progress",
                 "--duration", "1.5", "--set", "mavlink.ack_timeout_s=1.0",
                 "--set", "mavlink.attitude=true", "--set", "mavlink.camera_latency_s=0.05"])
    assert code == 0
    with_attitude = [a for a in attitudes_given if a is not None]
    assert len(with_attitude) >= 0.8 * len(attitudes_given) > 5
    assert {(round(a.yaw_rad, 6), round(a.pitch_rad, 6)) for a in with_attitude} == {(-0.2, 0.05)}


def test_obstacle_distance_mapping():
    w = 640
    right = Obstacle((400, 100, 100, 80), (450.0, 140.0), 30, ttc_s=2.0, approaching=True,
                     threat=1.0)
    left_flow = Obstacle((0, 100, 60, 80), (30.0, 140.0), 10, near=True, threat=0.5)
    harmless = Obstacle((300, 100, 40, 40), (320.0, 120.0), 10, threat=0.0)
    d = obstacle_distances_cm([right, left_flow, harmless], w, 80.0, 1.0, 20, 1000)
    assert d.shape == (72,) and d.dtype == np.uint16
    assert set(d[:36]) == {500, 1001} and d[0] == 500      # flow cue: max * (1 - threat)
    assert set(d[36:]) == {200, 1001} and 200 in d[50:60]   # 2 s * 1 m/s = 200 cm, right side
    assert d[33:39].tolist() == [1001] * 6                  # centre free: harmless ignored


@pytest.mark.parametrize("autopilot", AUTOPILOTS)
def test_fly_mavlink_on_the_bottle_clip(mavlink_peer, clip, tmp_path, autopilot):
    from looming._cli.main import main

    peer = mavlink_peer(autopilot)
    out = tmp_path / "flight"
    code = main(["fly", "--vehicle", "mavlink", "--connect", peer.address,
                 "--source", str(clip), "--out", str(out), "--no-progress", "--duration", "2.5",
                 "--set", "mavlink.ack_timeout_s=1.0"])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["flight"]["land_reason"] == "flight time of 2.5 s reached"
    sp = peer.setpoints
    first_forward = next(i for i, s in enumerate(sp) if s.vx > 0.5 and s.vy == 0)
    first_turn = next(i for i, s in enumerate(sp) if s.vy != 0)
    assert first_forward < first_turn                     # forward first, then away
    assert not any(e in ("offboard lost", "velocity timeout") for _, e in peer.events)
    assert peer.events[-1][1] == "land"
    # the obstacles went out as OBSTACLE_DISTANCE: 72 sectors, some occupied near the end
    assert peer.obstacles
    msg = peer.obstacles[-1][1]
    assert len(msg.distances) == 72 and msg.frame == 12
    assert any(min(o.distances) <= o.max_distance for _, o in peer.obstacles)
    t = np.array([s.t for s in sp if s.t >= sp[first_forward].t])
    rate = 1.0 / float(np.median(np.diff(t)))
    occupied = sum(min(o.distances) <= o.max_distance for _, o in peer.obstacles)
    print(f"{autopilot}: {len(sp)} set-points, median {rate:.1f} Hz; "
          f"first avoid at frame {summary['first_avoid']['frame']}; "
          f"{len(peer.obstacles)} OBSTACLE_DISTANCE, {occupied} with an obstacle")


def test_fly_mavlink_needs_a_source(capsys):
    from looming._cli.main import main

    assert main(["fly", "--vehicle", "mavlink", "--connect", "udpin:127.0.0.1:16999"]) == 2
    assert "no camera of its own: give --source" in capsys.readouterr().err


def test_unknown_vehicle_lists_the_valid_ones(capsys):
    from looming._cli.main import main
    from looming.vehicles.registry import UnknownVehicleError, make_vehicle

    with pytest.raises(ValueError, match="choose one of ardrone, mavlink, ros1, ros2, tello"):
        make_vehicle("crazyflie", "x")
    assert issubclass(UnknownVehicleError, ValueError)
    assert main(["fly", "--vehicle", "telo", "--connect", "x", "--dry-run"]) == 2
    assert "did you mean 'tello'" in capsys.readouterr().err


def test_failed_takeoff_lands_and_reports(mavlink_peer, tmp_path):
    """A take-off the autopilot refuses (the PX4 sequence forced on ArduPilot) is reported as
    one clear error, and a land command follows (the vehicle may already be armed)."""
    from peerkit import write_frames

    from looming._cli.main import main

    peer = mavlink_peer("ardupilot")
    frames = write_frames(tmp_path / "frames", 10)
    code = main(["fly", "--vehicle", "mavlink", "--connect", peer.address, "--source",
                 str(frames), "--out", str(tmp_path / "out"), "--no-progress",
                 "--set", "mavlink.autopilot=px4", "--set", "mavlink.ack_timeout_s=1.0"])
    assert code == 2
    assert [c for _, c, _ in peer.commands][-1] == 21  # NAV_LAND after the refused take-off
    assert peer.events[-1][1] == "land"


def test_video_from_a_stream_url(clip, tmp_path):
    """A MAVLink vehicle's video comes from a separate source, such as a stream URL: here the
    clip as an H.264 MPEG-TS stream served over HTTP on 127.0.0.1, read live by FFmpeg."""
    import functools
    import http.server
    import socket
    import threading

    import av
    from peerkit import free_port, read_clip

    from looming.sources.files import open_source

    frames, fps = read_clip(clip, max_frames=30)
    with av.open(str(tmp_path / "clip.ts"), "w", format="mpegts") as ts:
        stream = ts.add_stream("libx264", rate=30)
        stream.width, stream.height, stream.pix_fmt = 320, 568, "yuv420p"
        for img in frames:
            ts.mux(stream.encode(av.VideoFrame.from_ndarray(img, format="bgr24")))
        ts.mux(stream.encode(None))
    port = free_port(socket.SOCK_STREAM)
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(tmp_path))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", port), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        source = open_source(f"http://127.0.0.1:{port}/clip.ts")
        try:
            assert source.live
            frame = next(iter(source.frames()))
            assert frame.image is not None and frame.image.shape[2] == 3
        finally:
            source.close()
    finally:
        server.shutdown()
        server.server_close()


@pytest.mark.parametrize(("vehicle", "module", "extra"),
                         [("tello", "av", "tello"), ("ardrone", "av", "ardrone"),
                          ("mavlink", "pymavlink.mavutil", "mavlink")])
def test_missing_package_is_one_sentence(monkeypatch, capsys, tmp_path, vehicle, module, extra):
    """Without the vehicle's optional package: one sentence naming the extra, exit 2."""
    import sys

    from looming._cli.main import main

    monkeypatch.setitem(sys.modules, module, None)  # import of it now fails
    frames = __import__("peerkit").write_frames(tmp_path / "f", 3)
    assert main(["fly", "--vehicle", vehicle, "--connect", "127.0.0.1:16997", "--source",
                 str(frames), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].endswith(f"run  pip install 'looming[{extra}]'")
