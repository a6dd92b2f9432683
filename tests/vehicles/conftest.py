"""Fixtures for the vehicle tests: loopback peers started and stopped by the tests."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from peerkit import CLIP, free_port  # noqa: E402


@pytest.fixture
def clip() -> Path:
    if not CLIP.exists():
        pytest.skip(f"the recorded clip {CLIP} is absent (../shared/data/looming-bottle)")
    return CLIP


@pytest.fixture
def tello_peer():
    pytest.importorskip("av", reason="the Tello adapter decodes H.264 with PyAV (looming[tello])")
    from tello_peer import TelloPeer

    peers: list[TelloPeer] = []

    def make(*args, **kwargs):  # type: ignore[no-untyped-def]
        peer = TelloPeer(*args, **kwargs)
        peers.append(peer)
        return peer

    yield make
    for peer in peers:
        peer.close()


@pytest.fixture
def tello_config():
    """A config whose Tello sockets bind 127.0.0.1 on free ports of our range."""
    from looming.config import Config

    def make(**safety):  # type: ignore[no-untyped-def]
        cfg = Config()
        cfg.tello.state_port = free_port()
        cfg.tello.video_port = free_port()
        cfg.tello.response_timeout_s = 1.0
        for key, value in safety.items():
            setattr(cfg.safety, key, value)
        return cfg.validate()

    return make


@pytest.fixture
def mavlink_peer():
    pytest.importorskip("pymavlink", reason="the MAVLink adapter needs pymavlink (looming[mavlink])")
    from mavlink_peer import MavlinkPeer

    peers: list[MavlinkPeer] = []

    def make(autopilot: str = "px4") -> MavlinkPeer:
        peer = MavlinkPeer(autopilot)
        peers.append(peer)
        return peer

    yield make
    for peer in peers:
        peer.close()


@pytest.fixture
def ardrone_peer():
    pytest.importorskip("av", reason="the AR.Drone adapter decodes H.264 with PyAV (looming[ardrone])")
    from ardrone_peer import ArdronePeer

    peers: list[ArdronePeer] = []

    def make(*args, **kwargs):  # type: ignore[no-untyped-def]
        peer = ArdronePeer(*args, **kwargs)
        peers.append(peer)
        return peer

    yield make
    for peer in peers:
        peer.close()
