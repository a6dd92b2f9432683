"""The thesis's flight experiments (slow: pass --run-slow)."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("panda3d.core", reason="the simulator needs panda3d (pip install 'looming[sim]')")

from looming.config import Mode  # noqa: E402
from looming.sim.experiments import THESIS, markdown, run_experiments  # noqa: E402


@pytest.mark.slow
def test_proposed_mode_avoids_every_obstacle(tmp_path) -> None:  # type: ignore[no-untyped-def]
    report = run_experiments(runs=5, out=tmp_path, modes=(Mode.PROPOSED,))
    for row in report["table"]:
        assert row["obstacles_avoided"] == row["obstacles_total"], row
    doc = json.loads((tmp_path / "experiments.json").read_text())
    assert {r["experiment"] for r in doc["table"]} == set(THESIS)
    assert "Table 5.9" in markdown(report)
    assert (tmp_path / "paths_two-cars.png").exists()
