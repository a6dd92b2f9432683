"""``looming bench --live --recording``: runs without and with recording, alternated, and their
comparison (the figures themselves are measured in docs/performance.md, not asserted)."""

from __future__ import annotations

import json

import pytest

from looming._cli.main import main

pytest.importorskip("foxglove", reason="needs foxglove-sdk")


def test_live_runs_alternate_off_and_on_and_are_compared(capsys):
    assert main(["bench", "--live", "--recording", "--rounds", "2", "--input", "synthetic",
                 "--size", "320x180", "--frames", "20", "--rate", "60", "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    runs, (comparison,) = lines[:-1], [lines[-1]["comparison"]]
    assert [r["recording"] for r in runs] == ["off", "on", "on", "off"]
    for r in runs:
        assert r["released"] == 20 and r["processed"] + r["dropped"] == 20
        if r["recording"] == "on":
            s = r["recorder"]
            assert s["submitted"] == r["processed"] == s["written"] + s["dropped"]
            assert s["errors"] == {}
        else:
            assert "recorder" not in r
    assert set(comparison["median_latency_ms"]) == {"off", "on"}
    assert comparison["added_ms"] == pytest.approx(
        comparison["median_latency_ms"]["on"] - comparison["median_latency_ms"]["off"], abs=1e-3)


def test_recording_needs_live(capsys):
    assert main(["bench", "--recording", "--input", "synthetic"]) == 2
    assert "give --live too" in capsys.readouterr().err
