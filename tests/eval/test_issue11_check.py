"""scripts/issue11_check.py: the before -> after table and its refusals (the full run needs the
shared data and a minute or two: it is run by hand, docs/eval.md)."""

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def check(monkeypatch, tmp_path):  # type: ignore[no-untyped-def]
    monkeypatch.setenv("LOOMING_DATA", str(tmp_path / "nodata"))
    spec = importlib.util.spec_from_file_location("issue11_check", ROOT / "scripts" / "issue11_check.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_baseline_is_the_pooled_run_at_the_default_settings(check):
    base = json.loads((ROOT / "scripts" / "issue11_baseline.json").read_text())
    assert (base["fps"], base["clear_s"], base["gap"]) == (10.0, 3.0, "carry")
    assert base["overall"]["events"] == 5 and len(base["sequences"]) == 6
    assert sum(d["clear_frames"] for d in base["sequences"].values()) == \
        base["overall"]["clear_frames"]


def test_before_after_rows_per_sequence_and_pooled(check):
    seq = {"events": 1, "warned": 0, "late": 0, "missed": 1, "contact_frame": 9, "lead_s": None,
           "false_alarm_rate": 0.5, "false_onsets": 3, "f1": 0.2, "auc": None}
    better = dict(seq, warned=1, missed=0, lead_s=0.6, false_alarm_rate=0.02, false_onsets=1,
                  f1=0.93, auc=0.97)
    pooled = {"events": 1, "warned": 0, "lead_s_median": None, "false_alarm_rate": 0.5,
              "false_onsets": 3, "f1": 0.2, "auc": 0.4}
    text = check.compare({"sequences": {"ds/a": seq}, "overall": pooled},
                         {"sequences": {"ds/a": better, "ds/new": better},
                          "overall": dict(pooled, warned=1, lead_s_median=0.6)})
    rows = text.splitlines()[2:]
    assert len(rows) == 2  # a sequence the baseline lacks is left out
    assert "missed -> yes" in rows[0] and "0.500 -> 0.020" in rows[0] and "0.200 -> 0.930" in rows[0]
    assert rows[1].startswith("| overall") and "0 of 1 -> 1 of 1" in rows[1]
    assert "missed -> 0.600" in rows[1]


def test_missing_data_is_one_sentence_and_exit_2(check, capsys):
    assert check.main(["--out", "unused"]) == 2
    err = capsys.readouterr().err
    assert "not found: set LOOMING_DATA" in err and "Traceback" not in err


def _tiny_data(root: Path) -> Path:
    """Both datasets with one short sequence each: a texture drifting, the last frames label 1."""
    import cv2
    import numpy as np

    rng = np.random.default_rng(3)
    tex = cv2.GaussianBlur(rng.integers(0, 256, (200, 260)).astype(np.uint8), (0, 0), 2.0)
    for ds in ("dronet-zurich-bicycle", "pulp-himax-collision"):
        seq = root / ds / "seq"
        seq.mkdir(parents=True)
        for n in range(1, 13):
            cv2.imwrite(str(seq / f"frame_{n}.pgm"), tex[n : n + 120, n : n + 160])
        (seq / "labels.txt").write_text("0\n" * 9 + "1\n" * 3)  # no frame 3 s clear
    return root


def test_stress_scores_each_copy_in_one_table_and_writes_it(monkeypatch, tmp_path, capsys):
    data = _tiny_data(tmp_path / "data")
    _tiny_data(tmp_path / "copies" / "mirror")
    (tmp_path / "copies" / "not-a-copy").mkdir()  # without both datasets: left out
    monkeypatch.setenv("LOOMING_DATA", str(data))
    spec = importlib.util.spec_from_file_location("issue11_check", ROOT / "scripts" / "issue11_check.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    import argparse

    from looming.config import Config, Mode

    args = argparse.Namespace(stress=str(tmp_path / "copies"), out=str(tmp_path / "out"), fps=10.0,
                              clear_s=3.0, gap="carry")
    mod.check_stress(args, Config(), Mode.PROPOSED)
    got = json.loads((tmp_path / "out" / "stress.json").read_text())
    assert list(got) == ["as recorded", "mirror"]
    assert got["mirror"]["events"] == 2 and got["mirror"]["false_alarm_rate"] is None
    # a false alarm still on at contact counts as warned: the table says how many were
    assert got["mirror"]["warned_onset_clear"] <= got["mirror"]["warned"]
    seqs = got["mirror"]["sequences"]  # and which sequence broke
    assert len(seqs) == 2 and all(
        set(d) >= {"warned", "warning_onset_clear", "lead_s", "f1"} for d in seqs.values())
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| ")]
    assert [r.split("|")[1].strip() for r in rows[1:]] == ["as recorded", "mirror"]  # after the header


def test_a_stress_folder_that_is_not_there_is_one_sentence_and_exit_2(monkeypatch, tmp_path,
                                                                      capsys):
    data = _tiny_data(tmp_path / "data")
    monkeypatch.setenv("LOOMING_DATA", str(data))
    spec = importlib.util.spec_from_file_location("issue11_check", ROOT / "scripts" / "issue11_check.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--out", str(tmp_path / "o"), "--stress", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert "--stress:" in err and "scripts/stress_data.py" in err and "Traceback" not in err
