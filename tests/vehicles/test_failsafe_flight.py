"""Each fail-safe rule, flown: the flight loop drives the Tello adapter against a Tello SDK peer
on 127.0.0.1, and the peer records what actually arrived."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from peerkit import texture_frames, write_frames

from looming.flight.loop import FlightLoop
from looming.perception.pipeline import Pipeline
from looming.sources.base import Frame, Source


class ScriptedSource(Source):
    """Frames from a list; ``None`` entries are pauses of ``pause_s`` (a stalled camera), and
    frames of a bad shape make the pipeline raise."""

    live = True
    name = "scripted"

    def __init__(self, items: list[np.ndarray | None], fps: float = 30.0, pause_s: float = 0.0):
        self.items, self.fps, self.pause_s = items, fps, pause_s

    def frames(self) -> Iterator[Frame]:
        t0 = time.monotonic()
        for i, item in enumerate(self.items):
            if item is None:
                time.sleep(self.pause_s)
                continue
            time.sleep(1.0 / self.fps)
            yield Frame(item, time.monotonic() - t0, i)


def read_jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def fly(source: Source, cfg, peer, out: Path, **kwargs):  # type: ignore[no-untyped-def]
    from looming.vehicles.tello import TelloVehicle

    vehicle = TelloVehicle(peer.address, cfg.tello)
    vehicle.connect()
    try:
        loop = FlightLoop(Pipeline(cfg), source, vehicle, cfg, out, handle_signals=False, **kwargs)
        summary = loop.run()
    finally:
        vehicle.close()
    return summary, read_jsonl(out / "frames.jsonl"), read_jsonl(out / "sent.jsonl")


def test_stale_frames_hover_at_once_then_land(tello_peer, tello_config, tmp_path):
    cfg = tello_config(stale_after_s=0.3, land_after_s=0.8)
    peer = tello_peer()
    source = ScriptedSource([*texture_frames(20), None], pause_s=1.8)
    summary, frames, sent = fly(source, cfg, peer, tmp_path)

    assert summary["flight"]["land_reason"].startswith("newest frame is")
    assert peer.names()[-1] == "land"
    # forward while frames were fresh, then only zero velocity once they went stale
    assert any(r["health"] == "ok" and r["command"] == "forward" for r in sent)
    first_stale = next(i for i, r in enumerate(sent) if r["health"] == "stale"
                       and r["frame"] >= 0 and i > 0 and sent[i - 1]["health"] == "ok")
    after = sent[first_stale:]
    assert all(r["velocity"] == [0.0, 0.0, 0.0, 0.0] for r in after)
    assert {r["health"] for r in after} == {"stale", "landing"}
    assert after[-1]["command"] == "land"
    # the peer saw forward rc before the stall and only rc 0 0 0 0 in the last part before land
    rc = [v for _, v in peer.rc()]
    assert any(b > 0 for _, b, _, _ in rc)
    assert rc[-8:] == [(0, 0, 0, 0)] * 8


def test_pipeline_exception_hovers_and_never_sends_forward(tello_peer, tello_config, tmp_path):
    cfg = tello_config(stale_after_s=0.5, land_after_s=3.0)
    peer = tello_peer()
    # a shape the pipeline refuses: it raises (with content: an all-zero frame is blank, which
    # the loop does not even hand to the pipeline)
    bad = np.random.default_rng(1).integers(0, 255, (240, 320, 2), dtype=np.uint8)
    good = texture_frames(40)
    source = ScriptedSource([*good[:20], bad, bad, bad, bad, bad, *good[20:]])
    summary, frames, sent = fly(source, cfg, peer, tmp_path)

    errors = [r for r in frames if "error" in r]
    assert len(errors) == 5 and summary["flight"]["perception_errors"] == 5
    for r in errors:
        assert r["sent"]["health"] == "perception-error"
        assert r["sent"]["command"] == "hover" and r["sent"]["velocity"] == [0.0, 0.0, 0.0, 0.0]
    # every command sent while perception was broken is zero velocity
    broken = [r for r in sent if r["health"] == "perception-error"]
    assert broken and all(r["velocity"] == [0.0, 0.0, 0.0, 0.0] for r in broken)
    # it recovers on good frames, and lands at the end of the source
    assert frames[-1]["sent"]["health"] == "ok"
    assert summary["flight"]["land_reason"] == "end of the source"
    assert peer.names()[-1] == "land"


def test_lost_link_hovers_then_lands(tello_peer, tello_config, tmp_path):
    cfg = tello_config(stale_after_s=0.5, land_after_s=0.6)
    cfg.tello.link_timeout_s = 0.3
    peer = tello_peer()

    class SilencingSource(ScriptedSource):
        def frames(self) -> Iterator[Frame]:
            for frame in super().frames():
                if frame.index == 20:
                    peer.silence()
                yield frame

    source = SilencingSource(texture_frames(150))
    summary, frames, sent = fly(source, cfg, peer, tmp_path)

    lost = [r for r in sent if r["health"] == "link-lost"]
    assert lost and all(r["velocity"] == [0.0, 0.0, 0.0, 0.0] for r in lost)
    assert summary["flight"]["land_reason"].startswith("vehicle link lost")
    # the land command went out (the silent drone did not answer: reported, not hidden)
    assert peer.names()[-1] == "land"
    assert "land" in summary["flight"]["land_error"]
    rc = [v for _, v in peer.rc()]
    assert rc[-5:] == [(0, 0, 0, 0)] * 5


def test_end_of_source_lands(tello_peer, tello_config, tmp_path):
    cfg = tello_config()
    peer = tello_peer()
    summary, frames, sent = fly(ScriptedSource(texture_frames(15)), cfg, peer, tmp_path)
    assert len(frames) == 15
    assert summary["flight"]["land_reason"] == "end of the source"
    assert peer.names()[:4] == ["command", "port", "streamon", "takeoff"]
    assert peer.names()[-1] == "land" and not peer.flying
    assert sent[-1]["command"] == "land"


def test_dry_run_sends_nothing(tello_peer, tello_config, tmp_path):
    cfg = tello_config()
    peer = tello_peer()
    summary, frames, sent = fly(ScriptedSource(texture_frames(15)), cfg, peer, tmp_path,
                                dry_run=True)
    assert peer.names() == ["command", "port", "streamon"]  # connected, never flew
    assert summary["flight"]["dry_run"] and sent and all(r["dry_run"] for r in sent)
    assert any(r["command"] == "forward" for r in sent)


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGINT", "SIGHUP"])
def test_signal_lands(tello_peer, tello_config, tmp_path, signame):
    """SIGTERM, Ctrl-C (SIGINT) and a closed terminal (SIGHUP) to ``looming fly`` land the drone
    and exit cleanly, with whole outputs that say how the flight ended."""
    import signal
    import subprocess
    import sys

    from peerkit import wait_until

    cfg = tello_config()
    peer = tello_peer()
    folder = write_frames(tmp_path / "frames", 450)  # 15 s at 30 fps: longer than the test
    cmd = [sys.executable, "-m", "looming", "fly", "--vehicle", "tello", "--connect",
           peer.address, "--source", str(folder), "--out", str(tmp_path / "out"),
           "--no-progress",
           "--set", f"tello.state_port={cfg.tello.state_port}",
           "--set", f"tello.video_port={cfg.tello.video_port}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert wait_until(lambda: len(peer.rc()) >= 10, 20.0), proc.stderr
        proc.send_signal(getattr(signal, signame))
        out, err = proc.communicate(timeout=15)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert peer.names()[-1] == "land" and not peer.flying
    reason = "Ctrl-C" if signame == "SIGINT" else signame
    assert f"landed: {reason}" in out
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["flight"]["land_reason"] == reason
    assert summary["ended"] == signame
    for name in ("frames.jsonl", "sent.jsonl"):
        text = (tmp_path / "out" / name).read_text()
        assert text.endswith("\n") and all(json.loads(line) for line in text.splitlines())


def test_cli_dry_run_with_a_source_needs_no_drone(tmp_path):
    """``looming fly --dry-run --source ...`` connects to nothing and logs what it would send."""
    from looming._cli.main import main

    folder = write_frames(tmp_path / "frames", 20)
    out = tmp_path / "out"
    assert main(["fly", "--vehicle", "tello", "--connect", "127.0.0.1:16998", "--dry-run",
                 "--source", str(folder), "--out", str(out), "--no-progress"]) == 0
    sent = read_jsonl(out / "sent.jsonl")
    frames = read_jsonl(out / "frames.jsonl")
    summary = json.loads((out / "summary.json").read_text())
    # played at 30 fps as a camera would deliver them: on a busy machine the latest-frame
    # mailbox drops some, by design, and counts them
    assert len(frames) + summary["flight"]["dropped_frames"] == 20 and len(frames) >= 10
    assert all("sent" in r for r in frames)
    assert all(r["dry_run"] for r in sent) and sent[-1]["command"] == "land"
    assert summary["flight"]["vehicle"] is None and summary["flight"]["dry_run"]
