"""``--rerun-save FILE.rrd``: read back with Rerun's own reader: the entity paths, one row per
frame on the ``frame`` timeline, the threat values of ``frames.jsonl``."""

from __future__ import annotations

import collections

import pytest

from looming.record.rerun import ENTITIES

chunk = pytest.importorskip("rerun.chunk", reason="needs rerun-sdk (pip install 'looming[rerun]')")


def _chunks(path):
    return [c for c in chunk.RrdReader(path).stream() if not c.is_static]


def test_the_entity_paths_and_one_row_per_frame(recorded):
    out, records = recorded
    rows = collections.Counter()
    for c in _chunks(out / "run.rrd"):
        rows[c.entity_path.lstrip("/")] += c.num_rows
    for entity in ENTITIES:
        assert rows[entity] == len(records), entity
    assert rows["risk"] == len(records)
    assert rows["camera/image/outline"] == len(records)


def test_the_threat_scalars_are_the_frames_values(recorded):
    out, records = recorded
    values = {}
    for c in _chunks(out / "run.rrd"):
        if c.entity_path.lstrip("/") != "threat/centre":
            continue
        batch = c.to_record_batch()
        frames = batch.column("frame").to_pylist()
        scalars = batch.column("Scalars:scalars").to_pylist()
        values.update({f: s[0] for f, s in zip(frames, scalars, strict=True)})
    assert sorted(values) == [r["frame"] for r in records]
    assert [values[r["frame"]] for r in records] == pytest.approx(
        [r["threat"]["centre"] for r in records], abs=1e-4)
    assert chunk.RrdReader(out / "run.rrd").recordings()[0].application_id == "looming"
