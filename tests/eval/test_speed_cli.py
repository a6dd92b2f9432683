import json

import pytest

from looming._cli.main import main
from looming.eval.speed import evaluate_speed, synthetic_scene


def test_synthetic_scene_is_textured_and_moving():
    frames = synthetic_scene(3, size=(160, 120))
    assert frames[0].shape == (120, 160, 3)
    assert frames[0].std() > 20
    assert abs(frames[2].astype(int) - frames[0]).mean() > 1


def test_a_larger_corner_budget_detects_more_features(tmp_path):
    rep = evaluate_speed(mode="no-foreground", budgets=(20, 200), n_frames=8, synthetic=True)
    rep.write(tmp_path)
    data = json.loads((tmp_path / "speed.json").read_text())
    sweep = data["sweep"]
    assert sweep["20"]["features"] <= 20
    assert sweep["200"]["features"] > 2 * sweep["20"]["features"]
    assert all(v["fps"] > 0 for v in sweep.values())
    assert data["input"] == "synthetic textured scene"
    assert (tmp_path / "speed.png").is_file()


def test_cli_names_the_missing_file_and_exits_2(tmp_path, capsys):
    (tmp_path / "input").mkdir()
    rc = main(["eval", "foreground", str(tmp_path), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "temporalROI.txt is missing" in err and "Traceback" not in err


def test_cli_collision_prints_the_table_and_writes_the_files(tmp_path, capsys, write_sequence):
    write_sequence(tmp_path / "d" / "s", list(range(1, 11)), [0] * 6 + [1] * 4)
    rc = main(["eval", "collision", str(tmp_path / "d"), "--out", str(tmp_path / "o"),
               "--no-progress", "--set", "decision.on_threshold=0.6"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "| overall" in out and "DroNet" in out
    assert (tmp_path / "o" / "collision.md").read_text().startswith("# Collision")


def test_cli_rejects_a_bad_budget_list(tmp_path, capsys):
    rc = main(["eval", "speed", "--budgets", "10,x", "--out", str(tmp_path)])
    assert rc == 2
    assert "--budgets" in capsys.readouterr().err


@pytest.mark.parametrize("cmd", ["tracking", "collision"])
def test_cli_missing_folder(tmp_path, capsys, cmd):
    rc = main(["eval", cmd, str(tmp_path / "nope"), "--out", str(tmp_path)])
    assert rc == 2
    assert "folder not found" in capsys.readouterr().err
