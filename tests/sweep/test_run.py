"""Whole sweeps: results stored as they finish, reruns that skip what is done, failures kept,
the same table from every engine, and Ctrl-C that loses nothing stored."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("panda3d.core", reason="the simulator needs panda3d (pip install 'looming[sim]')")

from looming.sweep import ProcessEngine, RayEngine, SerialEngine, load, run_sweep  # noqa: E402
from tests.eval.conftest import _write_sequence  # noqa: E402

DATA = Path(__file__).parent / "data"
#: The columns that depend on the machine, not on the results.
TIMES = ("wall_s", "cpu_s", "host", "wall_s_mean")


def small_sweep(tmp_path: Path) -> Path:
    """Two short flights under two settings, one real evaluation, one that fails, two probes."""
    good = tmp_path / "approach"
    _write_sequence(good / "seq", list(range(1, 13)), [0] * 8 + [1] * 4)
    (tmp_path / "empty").mkdir()
    (tmp_path / "tiny.toml").write_text((DATA / "tiny.toml").read_text())
    p = tmp_path / "sweep.toml"
    p.write_text("""
[sweep]
name = "small"

[grid]
decision.on_threshold = [0.45, 0.6]

[flights]
scenarios = ["tiny.toml"]
seeds = ["scenario"]
runs = 1

[[eval]]
kind = "collision"
datasets = ["approach", "empty"]
fps = 10

[probe]
tasks = 2
""")
    return p


def comparable(df):  # type: ignore[no-untyped-def]
    cols = [c for c in df.columns if c not in TIMES]
    return df[cols].sort_values(list(df.columns[:4])).reset_index(drop=True)


def test_a_sweep_stores_everything_and_a_rerun_does_only_the_failures(tmp_path: Path) -> None:
    spec = load(small_sweep(tmp_path))
    out = tmp_path / "out"
    res = run_sweep(spec, out, ProcessEngine(2))
    assert (res.planned, res.skipped, res.ran) == (8, 0, 8)
    lines = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert len(lines) == 8 and {x["status"] for x in lines} == {"ok", "failed"}
    failed = [x for x in lines if x["status"] == "failed"]
    assert len(failed) == 2 and all("empty" in x["task"]["target"] for x in failed)
    assert all("DatasetError" in x["error"] for x in failed)
    s = res.summary
    flights = s[(s["kind"] == "flight") & (s["target"] == "all")]
    assert list(flights["flights"]) == [1, 1] and list(flights["failed"]) == [0, 0]
    ev = s[s["kind"] == "collision"]
    assert sorted(ev["failed"]) == [0, 0, 1, 1]
    assert ev[ev["target"] == "empty"]["evaluations"].tolist() == [0, 0]  # never a success
    assert ev[ev["target"] == "approach"]["f1"].notna().all()
    md = (out / "summary.md").read_text()
    assert "## Failed tasks" in md and "DatasetError" in md and "obstacles avoided" in md
    assert (out / "axis_decision.on_threshold.png").stat().st_size > 1000
    import pandas as pd

    assert len(pd.read_parquet(out / "tasks.parquet")) == 8
    assert len(pd.read_csv(out / "summary.csv")) == len(s)

    again = run_sweep(spec, out, SerialEngine())
    assert (again.skipped, again.ran, again.failed) == (6, 2, 2)
    kept = run_sweep(spec, out, SerialEngine(), retry_failed=False)
    assert (kept.skipped, kept.ran, kept.failed) == (8, 0, 2)
    # the process pool and this process give the same figures
    serial = run_sweep(spec, tmp_path / "serial", SerialEngine())
    assert comparable(serial.summary).equals(comparable(res.summary))


@pytest.mark.ray
def test_a_local_ray_instance_gives_the_same_table_as_the_processes(tmp_path: Path) -> None:
    pytest.importorskip("ray", reason="needs the cluster extra: pip install 'looming[cluster]'")
    spec = load(small_sweep(tmp_path))
    procs = run_sweep(spec, tmp_path / "procs", ProcessEngine(2))
    ray = run_sweep(spec, tmp_path / "ray", RayEngine(workers=2))
    assert ray.meta["engine"] == "ray" and ray.meta["workers"] == 2
    assert (ray.ran, ray.failed) == (8, 2)
    assert comparable(ray.summary).equals(comparable(procs.summary))
    assert comparable(ray.tasks).equals(comparable(procs.tasks))


def test_ctrl_c_keeps_what_is_stored_and_the_rerun_finishes(tmp_path: Path) -> None:
    p = tmp_path / "probe.toml"
    p.write_text("[probe]\ntasks = 40\nsleep_s = 0.1\n")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "looming", "sweep", str(p), "--out", str(out), "--no-progress"]
    results = out / "results.jsonl"

    def count() -> int:
        return len(results.read_bytes().splitlines()) if results.exists() else 0

    for workers in ("1", "2"):  # this process, then the pool
        before = count()
        proc = subprocess.Popen([*cmd, "--workers", workers], stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and count() < before + 3:
            time.sleep(0.02)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, err
        assert "stopped by SIGINT: the finished tasks are stored" in err and "Traceback" not in err
        assert before + 3 <= count() < 40
    done = subprocess.run([*cmd, "--workers", "2"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "40 tasks" in done.stderr and "stored before" in done.stderr
    lines = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert {x["key"] for x in lines} == {x["key"] for x in lines if x["status"] == "ok"}
    assert len({x["key"] for x in lines}) == 40
    assert os.path.exists(out / "summary.md")



def test_a_stop_between_a_records_fsync_and_its_count_keeps_it_in_the_tables(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A stop signal raises where the driver happens to be: just after the third record's fsync
    (a slow disk on a loaded machine) the record is stored, so the tables and ``ran`` hold it."""
    import looming.sweep.store as store_mod

    p = tmp_path / "probe.toml"
    p.write_text("[probe]\ntasks = 6\nsleep_s = 0\n")
    real_fsync, calls = os.fsync, []

    def fsync(fd: int) -> None:
        real_fsync(fd)
        calls.append(fd)
        if len(calls) == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(store_mod.os, "fsync", fsync)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(load(p), out, SerialEngine())
    stored = (out / "results.jsonl").read_text().splitlines()
    meta = json.loads((out / "sweep.json").read_text())
    assert len(stored) == 3 and meta["ran"] == 3 and meta["interrupted"] is True
    tasks = (out / "tasks.csv").read_text().splitlines()
    assert sum(",ok," in row for row in tasks) == 3
