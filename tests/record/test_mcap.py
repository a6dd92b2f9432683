"""``--record FILE.mcap``: read back with the ``mcap`` reader (and its protobuf decoder): the
topics and schemas, one message per frame in order, the overlay matching ``frames.jsonl``."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from looming._cli.main import main

mcap_reader = pytest.importorskip("mcap.reader")
mcap_decoder = pytest.importorskip("mcap_protobuf.decoder")

RUN_TOPICS = {
    "/camera/image": ("foxglove.CompressedImage", "protobuf"),
    "/camera/annotations": ("foxglove.ImageAnnotations", "protobuf"),
    "/looming/frame": ("looming.Frame", "json"),
    "/looming/threat": ("looming.Threat", "json"),
    "/looming/command": ("looming.Command", "json"),
    "/looming/risk": ("looming.Risk", "json"),
    "/looming/timings": ("looming.Timings", "json"),
}


def _decoded(path, topics):
    """``(schema, channel, message, decoded)`` in log-time order: protobuf through
    mcap-protobuf-support, JSON with ``json.loads``."""
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[mcap_decoder.DecoderFactory()])
        out = []
        for schema, channel, message in reader.iter_messages(topics=topics, log_time_order=True):
            if channel.message_encoding == "json":
                out.append((schema, channel, message, json.loads(message.data)))
        if out:
            return out
        return list(reader.iter_decoded_messages(topics=topics, log_time_order=True))


def _summary(path):
    with open(path, "rb") as f:
        return mcap_reader.make_reader(f).get_summary()


def test_the_topics_and_their_schemas(recorded):
    out, _ = recorded
    s = _summary(out / "run.mcap")
    got = {}
    for ch in s.channels.values():
        got[ch.topic] = (s.schemas[ch.schema_id].name, ch.message_encoding)
    assert got == RUN_TOPICS
    for ch in s.channels.values():  # JSON channels carry a JSON Schema Foxglove can plot from
        schema = s.schemas[ch.schema_id]
        if ch.message_encoding == "json":
            assert schema.encoding == "jsonschema"
            assert json.loads(schema.data)["type"] == "object"
        else:
            assert schema.encoding == "protobuf"


def test_one_message_per_frame_and_topic_in_order(recorded):
    out, records = recorded
    s = _summary(out / "run.mcap")
    counts = {s.channels[cid].topic: n for cid, n in s.statistics.channel_message_counts.items()}
    assert counts == {t: len(records) for t in RUN_TOPICS}
    frames = [json.loads(m.data) for _, _, m, _ in _decoded(out / "run.mcap", ["/looming/frame"])]
    want = [{k: v for k, v in r.items()} for r in records]
    assert frames == want  # the frames.jsonl record, risk included, frame by frame
    threat = _decoded(out / "run.mcap", ["/looming/threat"])
    times = [m.log_time for _, _, m, _ in threat]
    assert times == sorted(times) and len(set(times)) == len(times)
    # the timeline is the frames' own: log times step like the frame times
    dt = np.diff(times) / 1e9
    assert np.allclose(dt, np.diff([r["t_s"] for r in records]), atol=1e-6)
    for (_, _, _, msg), rec in zip(threat, records, strict=True):
        assert msg["frame"] == rec["frame"]
        assert [msg["left"], msg["centre"], msg["right"]] == pytest.approx(
            [rec["threat"]["left"], rec["threat"]["centre"], rec["threat"]["right"]], abs=1e-4)


def test_the_camera_frames_decode_at_their_size(recorded, clip):
    out, records = recorded
    images = _decoded(out / "run.mcap", ["/camera/image"])
    assert len(images) == len(records)
    cap = cv2.VideoCapture(str(clip))
    ok, first = cap.read()
    cap.release()
    msg = images[0][3]
    assert msg.format == "jpeg" and msg.frame_id == "camera"
    img = cv2.imdecode(np.frombuffer(msg.data, np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == first.shape
    assert float(np.abs(img.astype(int) - first.astype(int)).mean()) < 3.0  # JPEG, quality 90


def _meta(annotation):
    return {kv.key: kv.value for kv in annotation.metadata}


def test_the_annotations_match_frames_jsonl_frame_by_frame(recorded):
    out, records = recorded
    anns = _decoded(out / "run.mcap", ["/camera/annotations"])
    assert len(anns) == len(records)
    n_boxes = 0
    for (_, _, _, ann), rec in zip(anns, records, strict=True):
        assert {_meta(p)["frame"] for p in ann.points} == {str(rec["frame"])}
        flow, points = ann.points[0], ann.points[1]
        assert len(points.points) == rec["n_tracked"]
        assert len(flow.points) == 2 * rec["n_tracked"]
        boxes = [p for p in ann.points if "obstacle" in _meta(p)]
        assert len(boxes) == len(rec["obstacles"]) == len(ann.texts)
        for box, text, ob in zip(boxes, ann.texts, rec["obstacles"], strict=True):
            x, y, w, h = ob["bbox"]
            corners = [(p.x, p.y) for p in box.points]
            assert corners == [(x, y), (x + w, y), (x + w, y + h), (x, y + h)]
            meta = _meta(box)
            assert json.loads(meta["ttc_s"]) == ob["ttc_s"]
            assert json.loads(meta["scale"]) == ob["scale"]
            if ob["approaching"] and ob["ttc_s"] is not None:
                assert text.text == f"ttc {ob['ttc_s']:.1f}s x{ob['scale']:.2f}"
            n_boxes += 1
        outlines = [p for p in ann.points if _meta(p).get("outline") == "foreground"]
        assert all(len(o.points) >= 3 for o in outlines)
    assert n_boxes > 10  # the clip's obstacle was boxed on many frames
    assert any(r["obstacles"] and r["obstacles"][0]["ttc_s"] for r in records)


def test_risk_and_command_channels_plot_the_frames_values(recorded):
    out, records = recorded
    risk = [m for _, _, _, m in _decoded(out / "run.mcap", ["/looming/risk"])]
    assert [m["risk"] for m in risk] == [r["risk"] for r in records]
    cmds = [m for _, _, _, m in _decoded(out / "run.mcap", ["/looming/command"])]
    assert [m["command"] for m in cmds] == [r["command"] for r in records]
    assert [[m["vx_mps"], m["vy_mps"], m["vz_mps"], m["yaw_rate_radps"]] for m in cmds] == [
        pytest.approx(r["velocity"], abs=1e-4) for r in records]
    assert {m["command"]: m["code"] for m in cmds}.get("forward") == 0
    timings = [m for _, _, _, m in _decoded(out / "run.mcap", ["/looming/timings"])]
    assert all(math.isfinite(m["total"]) and m["total"] > 0 for m in timings)


def test_summary_counts_the_recorded_frames(recorded):
    out, records = recorded
    summary = json.loads((out / "summary.json").read_text())
    rec = summary["record"]
    assert rec["submitted"] == rec["written"] == len(records) and rec["dropped"] == 0
    assert rec["errors"] == {}


def test_our_recording_is_read_back_as_a_source(recorded, tmp_path):
    out, records = recorded
    again = tmp_path / "again"
    assert main(["run", str(out / "run.mcap"), "--out", str(again), "--no-progress",
                 "--no-video"]) == 0
    rerun = [json.loads(line) for line in (again / "frames.jsonl").read_text().splitlines()]
    assert [r["frame"] for r in rerun] == [r["frame"] for r in records]
    assert [r["t_s"] for r in rerun] == pytest.approx([r["t_s"] for r in records], abs=1e-6)
    # JPEG frames: close to the original run, not identical
    first = {"orig": next(r["frame"] for r in records if r["command"] != "forward"),
             "again": next(r["frame"] for r in rerun if r["command"] != "forward")}
    assert abs(first["orig"] - first["again"]) <= 6


def test_a_recording_topic_that_is_not_images_is_refused(recorded, tmp_path, capsys):
    out, _ = recorded
    code = main(["run", str(out / "run.mcap"), "--topic", "/looming/threat", "--out",
                 str(tmp_path / "x"), "--no-progress"])
    assert code == 2
    err = capsys.readouterr().err
    assert "/looming/threat" in err and "not images" in err and "/camera/image" in err


def test_a_record_file_must_be_mcap(clip, tmp_path, capsys):
    pytest.importorskip("foxglove")
    code = main(["run", str(clip), "--out", str(tmp_path / "o"), "--no-progress",
                 "--record", str(tmp_path / "run.txt")])
    assert code == 2
    assert "must end in .mcap" in capsys.readouterr().err


def test_the_file_keeps_what_made_it(recorded):
    out, _ = recorded
    with open(out / "run.mcap", "rb") as f:
        meta = {m.name: m.metadata for m in mcap_reader.make_reader(f).iter_metadata()}
    m = meta["looming"]
    assert m["mode"] == "proposed" and m["source"] == "approach.mp4"
    assert "[foreground]" in m["config"] and m["looming_version"]
