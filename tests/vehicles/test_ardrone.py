"""The AR.Drone 2.0 adapter against an AT-command / navdata / PaVE-video peer on 127.0.0.1,
and ``looming fly --vehicle ardrone`` on the recorded clip served as the drone's camera."""

from __future__ import annotations

import json
import struct
import time

import numpy as np
import pytest
from peerkit import encode_h264, read_clip, texture_frames, wait_until

from looming.types import Velocity
from looming.vehicles.ardrone import (
    REF_BASE,
    ArdroneConfig,
    ArdroneVehicle,
    float_bits,
    parse_navdata,
    pcmd_args,
    split_pave,
)


def test_float_as_int_encoding():
    # the SDK's own example: -0.8 is sent as -1085485875
    assert float_bits(-0.8) == -1085485875
    assert float_bits(0.0) == 0 and float_bits(1.0) == 1065353216


def test_pcmd_mapping_signs_and_clamp():
    cfg = ArdroneConfig(full_tilt_mps=2.0, full_vz_mps=0.7, full_yaw_radps=1.75)
    flag, roll, pitch, gaz, yaw = pcmd_args(Velocity(1.0, 0.5, 0.35, 0.875), cfg)
    assert flag == 1
    assert (roll, pitch, gaz, yaw) == pytest.approx((-0.25, -0.5, 0.5, -0.5))
    assert pcmd_args(Velocity(), cfg) == (0, 0.0, 0.0, 0.0, 0.0)          # hover flag
    # beyond a full tilt the direction is kept (one conversion with ardrone_autonomy's cmd_vel)
    assert pcmd_args(Velocity(9.0, -9.0, 0, 0), cfg)[1:3] == pytest.approx((0.7071, -0.7071), abs=1e-4)


def test_navdata_checksum_is_checked():
    body = struct.pack("<IIII", 0x55667788, 1, 7, 0)
    good = body + struct.pack("<HHI", 0xFFFF, 8, sum(body))
    assert parse_navdata(good).flying
    bad = body + struct.pack("<HHI", 0xFFFF, 8, sum(body) + 1)
    assert parse_navdata(bad) is None


def test_pave_resync():
    from ardrone_peer import pave

    buf = bytearray(b"junk" + pave(b"\x00\x00\x00\x01\x65abc", 0, 64, 48, 30.0)
                    + pave(b"\x00\x00\x00\x01\x41de", 1, 64, 48, 30.0)[:70])
    assert split_pave(buf) == [b"\x00\x00\x00\x01\x65abc"]
    assert bytes(buf[:4]) == b"PaVE"  # the partial second frame waits for its rest


def connected(peer) -> ArdroneVehicle:  # type: ignore[no-untyped-def]
    vehicle = ArdroneVehicle("127.0.0.1", ArdroneConfig(
        at_port=peer.at_port, navdata_port=peer.navdata_port, video_port=peer.video_port,
        takeoff_timeout_s=2.0))
    vehicle.connect()
    return vehicle


def test_at_stream_takeoff_pcmd_land(ardrone_peer):
    peer = ardrone_peer(encode_h264(texture_frames(5, (240, 320)), 30.0))
    vehicle = connected(peer)
    try:
        assert vehicle.state().link_ok and vehicle.state().battery_pct == 76
        vehicle.takeoff()
        assert peer.flying and vehicle.state().flying
        vehicle.send_velocity(Velocity(1.0, 0.5, 0.0, 0.0))
        assert wait_until(lambda: any(f == 1 for _, f, _ in peer.pcmd), 2.0)
        time.sleep(0.8)  # the set-point is not renewed: hover after SETPOINT_TIMEOUT_S
        vehicle.land()
        assert not peer.flying
    finally:
        vehicle.close()
    assert peer.navdata_demo and peer.ignored == 0      # sequence numbers only grow
    seqs = [seq for _, _, seq, _ in peer.commands]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    assert "FTRIM" in peer.names() and "COMWDG" in peer.names()
    assert REF_BASE | (1 << 9) in peer.refs() and peer.refs()[-1] == REF_BASE
    moving = [v for _, f, v in peer.pcmd if f == 1]
    assert moving[0] == pytest.approx((-0.25, -0.5, 0.0, 0.0))
    flown = [f for t, f, _ in peer.pcmd]
    assert 1 in flown and flown[-1] == 0
    gaps = np.diff([t for t, _, _ in peer.pcmd])
    assert gaps.max() < 0.25  # re-sent continuously: never near the drone's watchdog
    print(f"ardrone: PCMD median {1.0 / float(np.median(gaps)):.1f} Hz")


def test_emergency_cuts_the_motors(ardrone_peer):
    peer = ardrone_peer()
    vehicle = connected(peer)
    try:
        vehicle.takeoff()
        vehicle.emergency_stop()
        assert wait_until(lambda: peer.emergency, 2.0) and not peer.flying
    finally:
        vehicle.close()
    assert any(r & (1 << 8) for r in peer.refs())


def test_lost_navdata_is_a_lost_link(ardrone_peer):
    peer = ardrone_peer()
    vehicle = connected(peer)
    try:
        assert vehicle.state().link_ok
        peer.close()
        assert wait_until(lambda: not vehicle.state().link_ok, 3.0)
    finally:
        vehicle.close()


def test_fly_ardrone_on_the_bottle_clip(ardrone_peer, clip, tmp_path):
    from looming._cli.main import main

    frames, fps = read_clip(clip, max_frames=75)  # 2.5 s: the bottle is avoided from ~1.2 s
    h, w = frames[0].shape[:2]
    peer = ardrone_peer(encode_h264(frames, fps), (w, h), fps)
    out = tmp_path / "flight"
    code = main(["fly", "--vehicle", "ardrone", "--connect", "127.0.0.1", "--out", str(out),
                 "--no-progress", *peer.config_args(), "--set", "safety.land_after_s=0.5"])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["flight"]["land_reason"].startswith("newest frame is")  # the video ended
    pcmd = [v for _, f, v in peer.pcmd if f == 1]
    first_forward = next(i for i, (roll, pitch, _, _) in enumerate(pcmd) if pitch < -0.2
                         and roll == 0)
    first_turn = next(i for i, (roll, _, _, _) in enumerate(pcmd) if roll != 0)
    assert first_forward < first_turn
    assert not peer.flying and peer.refs()[-1] == REF_BASE
    t = [t for t, _, _ in peer.pcmd]
    rate = 1.0 / float(np.median(np.diff(t)))
    print(f"ardrone: {len(peer.pcmd)} PCMD, median {rate:.1f} Hz; first avoid at frame "
          f"{summary['first_avoid']['frame']}")
