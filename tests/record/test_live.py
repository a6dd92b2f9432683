"""``--foxglove``: a real WebSocket client (``websockets``, Foxglove's subprotocol) on loopback
receives the server's channel advertisement and the frames' messages."""

from __future__ import annotations

import asyncio
import json
import struct

import numpy as np
import pytest

from looming.perception.pipeline import Pipeline
from looming.record import Background, FrameRecord
from looming.sources.synthetic import ApproachScene

pytest.importorskip("foxglove", reason="needs foxglove-sdk (pip install 'looming[foxglove]')")
ws_client = pytest.importorskip("websockets.asyncio.client")

SUBPROTOCOL = "foxglove.sdk.v1"
#: a binary server message: opcode 1 (message data), subscription id, log time (ns), payload
MESSAGE_DATA = 1


def _results(n):
    pipe = Pipeline()
    scene = ApproachScene(centre_x=0.5, z0_m=5.0, n_frames=n)
    return [(img, pipe.process(img, t, i)) for i, (img, t) in enumerate(scene.frames())]


async def _watch(port, topics, submit, n_messages):
    async with ws_client.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL],
                                 open_timeout=5) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        info = json.loads(await asyncio.wait_for(ws.recv(), 5))
        assert info["op"] == "serverInfo" and info["name"] == "looming"
        channels = {}
        submit(0)  # the first frame creates the channels, which the server advertises
        while not set(topics) <= set(channels):
            msg = json.loads(await asyncio.wait_for(ws.recv(), 5))
            if msg["op"] == "advertise":
                channels.update({c["topic"]: c for c in msg["channels"]})
        await asyncio.sleep(0.2)  # the server registers a channel just after advertising it
        subs = [{"id": k, "channelId": channels[t]["id"]} for k, t in enumerate(topics, start=1)]
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        await asyncio.sleep(0.3)
        got = []
        for i in range(1, n_messages + 1):
            submit(i)
        while len(got) < n_messages * len(topics):
            data = await asyncio.wait_for(ws.recv(), 5)
            if isinstance(data, bytes) and data[0] == MESSAGE_DATA:
                _, sub, t_ns = struct.unpack_from("<BIQ", data)
                got.append((topics[sub - 1], t_ns, data[13:]))
        return channels, got


def test_a_websocket_client_receives_the_advertisement_and_the_frames():
    from looming.record.foxglove import FoxgloveRecorder

    frames = _results(8)
    rec = FoxgloveRecorder(serve=True, port=0)
    assert rec.host == "127.0.0.1"
    bg = Background([rec], lossless=True)  # every frame: this test is about the protocol
    try:
        def submit(i):
            img, res = frames[i]
            bg.submit(FrameRecord(img, res, risk=0.1 * i))

        topics = ["/looming/threat", "/camera/annotations", "/camera/image"]
        channels, got = asyncio.run(_watch(rec.port, topics, submit, 5))
    finally:
        bg.close()
    assert channels["/looming/threat"]["encoding"] == "json"
    assert channels["/looming/threat"]["schemaName"] == "looming.Threat"
    assert channels["/camera/image"]["schemaName"] == "foxglove.CompressedImage"
    assert channels["/camera/image"]["encoding"] == "protobuf"
    threat = [json.loads(p) for t, _, p in got if t == "/looming/threat"]
    assert [m["frame"] for m in threat] == [1, 2, 3, 4, 5]
    assert [m["centre"] for m in threat] == [frames[i][1].threat.centre for i in range(1, 6)]
    jpegs = [p for t, _, p in got if t == "/camera/image"]
    assert len(jpegs) == 5 and all(b"\xff\xd8" in p for p in jpegs)  # JPEG start of image
    times = [t_ns for t, t_ns, _ in got if t == "/looming/threat"]
    assert times == sorted(times)


def test_the_server_binds_loopback_unless_told_otherwise():
    from looming._cli.main import build_parser
    from looming._cli.record_options import record_options

    args = build_parser().parse_args(["run", "x.mp4", "--foxglove"])
    opts = record_options(args)
    assert opts.foxglove and opts.foxglove_host == "127.0.0.1" and opts.foxglove_port == 8765
    args = build_parser().parse_args(["run", "x.mp4", "--foxglove", "--foxglove-host", "0.0.0.0"])
    assert record_options(args).foxglove_host == "0.0.0.0"


def test_a_busy_port_is_one_clear_sentence():
    from looming.errors import LoomingError
    from looming.record.foxglove import FoxgloveRecorder

    first = FoxgloveRecorder(serve=True, port=0)
    try:
        with pytest.raises(LoomingError, match=f"cannot start the Foxglove server on 127.0.0.1:{first.port}"):
            FoxgloveRecorder(serve=True, port=first.port)
    finally:
        first.close()
    assert np.isfinite(first.port)
