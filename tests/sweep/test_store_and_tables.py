"""Durable records, task keys, Wilson intervals and the summary table."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from looming.errors import LoomingError
from looming.sweep import tasks as tasks_mod
from looming.sweep.spec import parse
from looming.sweep.store import ResultStore
from looming.sweep.tables import summary_frame, task_frame, wilson

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize(("k", "n", "lo", "hi"), [
    # Newcombe (1998), Stat. Med. 17:857, Table II, method 3 (Wilson score, no correction)
    (81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718),
])
def test_wilson_interval_matches_the_published_values(k: int, n: int, lo: float, hi: float) -> None:
    a, b = wilson(k, n)
    assert (round(a, 4), round(b, 4)) == (lo, hi)


def test_wilson_of_no_trials_is_nan() -> None:
    a, b = wilson(0, 0)
    assert a != a and b != b


def test_a_torn_last_line_is_dropped_and_cut_before_the_next_append(tmp_path: Path) -> None:
    with ResultStore(tmp_path) as st:
        st.append({"key": "a", "status": "ok"})
        st.append({"key": "b", "status": "failed", "error": "x"})
    with (tmp_path / "results.jsonl").open("ab") as f:
        f.write(b'{"key": "c", "sta')  # a crash in the middle of a write
    st = ResultStore(tmp_path)
    assert set(st.read()) == {"a", "b"}
    with st:
        st.append({"key": "c", "status": "ok"})
    lines = (tmp_path / "results.jsonl").read_text().splitlines()
    assert [json.loads(x)["key"] for x in lines] == ["a", "b", "c"]


def test_the_last_record_of_a_key_wins(tmp_path: Path) -> None:
    with ResultStore(tmp_path) as st:
        st.append({"key": "a", "status": "failed", "error": "boom"})
        st.append({"key": "a", "status": "ok"})
    assert ResultStore(tmp_path).read()["a"]["status"] == "ok"


def test_one_writer_per_folder(tmp_path: Path) -> None:
    with ResultStore(tmp_path), pytest.raises(LoomingError, match="another looming sweep"):
        ResultStore(tmp_path).open()


def test_keys_change_with_the_code_the_config_and_the_scenario(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    tiny = (DATA / "tiny.toml").read_text()
    (tmp_path / "a.toml").write_text(tiny)
    text = "[flights]\nscenarios = ['a.toml']\nseeds = [1]\n[grid]\ndecision.on_threshold = [{v}]\n"
    (tmp_path / "s.toml").write_text(text.format(v=0.5))
    from looming.sweep.spec import load

    base = {t["key"] for t in tasks_mod.plan(load(tmp_path / "s.toml"))}
    assert base == {t["key"] for t in tasks_mod.plan(load(tmp_path / "s.toml"))}
    (tmp_path / "s.toml").write_text(text.format(v=0.55))
    tasks_mod.scenario_digest.cache_clear()
    assert base.isdisjoint(t["key"] for t in tasks_mod.plan(load(tmp_path / "s.toml")))
    (tmp_path / "s.toml").write_text(text.format(v=0.5))
    (tmp_path / "a.toml").write_text(tiny.replace("goal_x_m = 3.5", "goal_x_m = 3.6"))
    tasks_mod.scenario_digest.cache_clear()
    assert base.isdisjoint(t["key"] for t in tasks_mod.plan(load(tmp_path / "s.toml")))
    (tmp_path / "a.toml").write_text(tiny)
    tasks_mod.scenario_digest.cache_clear()
    assert base == {t["key"] for t in tasks_mod.plan(load(tmp_path / "s.toml"))}
    monkeypatch.setattr(tasks_mod, "code_version", lambda: "0123456789abcdef")
    assert base.isdisjoint(t["key"] for t in tasks_mod.plan(load(tmp_path / "s.toml")))


def test_the_code_version_covers_the_files_that_make_results(tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    import shutil

    pkg = tmp_path / "looming"
    shutil.copytree(tasks_mod._PACKAGE, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(tasks_mod, "_PACKAGE", pkg)

    def version() -> str:
        tasks_mod.code_version.cache_clear()
        return tasks_mod.code_version()

    v = version()
    assert len(v) == 16
    (pkg / "sweep" / "tables.py").write_text("# how a table looks\n")
    (pkg / "_cli" / "cmd_sweep.py").write_text("# the command line\n")
    assert version() == v
    (pkg / "perception" / "proximity.py").write_text("# the method\n")
    assert version() != v
    tasks_mod.code_version.cache_clear()


def test_a_worker_with_other_code_fails_the_task_with_the_reason() -> None:
    task = tasks_mod.plan(parse("[probe]\ntasks = 1\n"))[0]
    task["code"] = "ffffffffffffffff"
    rec = tasks_mod.run_task(task)
    assert rec["status"] == "failed"
    assert "install the same looming on every node" in rec["error"]


def test_the_summary_counts_failures_apart_from_the_rates() -> None:
    records = {}
    tasks = []
    for i, (status, avoided) in enumerate([("ok", 1), ("ok", 0), ("failed", None), ("ok", 1)]):
        t = {"key": str(i), "kind": "flight", "mode": "proposed", "setting": {}, "target": "x",
             "seed": None, "run": i}
        tasks.append(t)
        rec: dict = {"key": str(i), "status": status, "wall_s": 1.0}
        if status == "ok":
            rec["result"] = {"success": bool(avoided), "end": "goal" if avoided else "collision",
                             "obstacles_avoided": avoided, "obstacles_total": 1, "detour_m": 0.5,
                             "max_offset_m": 1.0, "min_clearance_m": 0.3, "time_s": 4.0,
                             "avoid_fraction": 0.2, "first_avoid_s": 1.0}
        else:
            rec["error"] = "RuntimeError: the renderer crashed"
        records[str(i)] = rec
    df = task_frame(tasks, records, ())
    s = summary_frame(df, ())
    pooled = s[s["target"] == "all"].iloc[0]
    assert (pooled["flights"], pooled["failed"], pooled["successes"]) == (3, 1, 2)
    assert (pooled["obstacles_avoided"], pooled["obstacles_total"]) == (2, 3)
    assert pooled["avoided_rate"] == pytest.approx(2 / 3)
    assert (pooled["avoided_lo"], pooled["avoided_hi"]) == pytest.approx(wilson(2, 3))
    assert pooled["collisions"] == 1


def test_flight_figures_from_a_path() -> None:
    # a dogleg: 3 m ahead, 1 m left, 3 m ahead (rows t, x, y, yaw as RunResult gives them)
    r = {"success": True, "end": "goal", "obstacles_avoided": 1, "obstacles_total": 1,
         "time_s": 7.0, "path": [[0, 0, 0, 0], [3, 3, 0, 0], [4, 3, 1, 0], [7, 6, 1, 0]],
         "commands": [[0, "forward"], [3, "left"], [4, "forward"], [6, "forward"]]}
    m = tasks_mod.flight_metrics(r)
    assert m["path_m"] == 7.0
    assert m["detour_m"] == pytest.approx(7.0 - 37 ** 0.5, abs=1e-4)
    assert m["max_offset_m"] == 1.0
    assert (m["avoid_fraction"], m["first_avoid_s"]) == (0.25, 3.0)
