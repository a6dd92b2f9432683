import json
import math

import cv2
import numpy as np
import pytest

from looming._cli.main import main
from looming.sources.synthetic import ApproachScene, write_video
from tests.conftest import data_path


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    path = tmp_path_factory.mktemp("clip") / "approach.mp4"
    write_video(str(path), ApproachScene(centre_x=0.5, z0_m=5.0))
    return path


def _records(out):
    return [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]


def test_run_writes_frames_video_and_summary(clip, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(clip), "--out", str(out), "--no-progress"]) == 0
    recs = _records(out)
    assert len(recs) == 45
    assert recs[0]["frame"] == 0 and recs[1]["t_s"] == pytest.approx(1 / 15, abs=1e-3)
    assert any(r["command"] in ("left", "right") for r in recs)
    risk = [r["risk"] for r in recs]
    assert all(0.0 <= v <= 1.0 for v in risk)
    # the object ends 2 m away at 1 m/s: contact 2 s ahead is risk 0.5 (tau = ttc_threat_s = 2 s)
    assert risk[0] == 0.0 and risk[-1] > 0.35
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == 45 and summary["skipped_frames"] == 0
    assert set(summary["timings_ms"]["total"]) == {"median", "p99"}
    assert sum(summary["commands"].values()) == 45
    cap = cv2.VideoCapture(str(out / "annotated.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 45
    cap.release()
    assert "first approaching obstacle" in capsys.readouterr().out


@pytest.mark.parametrize("mode", ["proposed", "no-foreground", "flow-only", "template-only"])
def test_each_mode_runs_from_the_cli(clip, tmp_path, mode):
    out = tmp_path / mode
    assert main(["run", str(clip), "--out", str(out), "--mode", mode, "--no-video",
                 "--max-frames", "10", "--no-progress"]) == 0
    assert len(_records(out)) == 10
    assert not (out / "annotated.mp4").exists()


def test_image_folder_in_numeric_order_with_a_corrupt_frame(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    scene = ApproachScene(n_frames=12)
    for i, (img, _) in enumerate(scene.frames()):
        cv2.imwrite(str(folder / f"frame_{i}.png"), img)
    (folder / "frame_5.png").write_bytes(b"not a png")
    out = tmp_path / "out"
    assert main(["run", str(folder), "--out", str(out), "--no-video", "--no-progress"]) == 0
    frames = [r["frame"] for r in _records(out)]
    assert frames == [0, 1, 2, 3, 4, 6, 7, 8, 9, 10, 11]  # frame_10 after frame_9, 5 skipped
    assert json.loads((out / "summary.json").read_text())["skipped_frames"] == 1


@pytest.mark.parametrize("args,message", [
    (["run", "nowhere.mp4"], "not found"),
    (["run", "EMPTY"], "holds no images"),
    (["run", "CLIP", "--set", "proximity.s_tehta=1.2"], "did you mean 'proximity.s_theta'"),
    (["run", "CLIP", "--mode", "fast"], "unknown mode"),
    (["run", "CLIP", "--config", "missing.toml"], "configuration file not found"),
    (["run", "TEXT"], "cannot open"),
], ids=["missing-file", "empty-folder", "bad-key", "bad-mode", "missing-config", "not-a-video"])
def test_bad_input_gets_one_sentence_and_exit_2(args, message, tmp_path, clip, capsys):
    (tmp_path / "empty").mkdir()
    (tmp_path / "notes.txt").write_text("hello")
    subst = {"EMPTY": str(tmp_path / "empty"), "CLIP": str(clip), "TEXT": str(tmp_path / "notes.txt")}
    args = [subst.get(a, a) for a in args] + ["--out", str(tmp_path / "o"), "--no-progress"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("looming: error:") and message in err[0]
    assert "Traceback" not in err[0]


def test_frames_that_change_size_are_processed(tmp_path):
    folder = tmp_path / "mixed"
    folder.mkdir()
    rng = np.random.default_rng(0)
    for i in range(6):
        size = (120, 160) if i < 3 else (240, 320)
        cv2.imwrite(str(folder / f"{i}.png"), rng.integers(0, 255, size, dtype=np.uint8))
    out = tmp_path / "out"
    assert main(["run", str(folder), "--out", str(out), "--no-progress"]) == 0
    recs = _records(out)
    assert [r["reset"] for r in recs] == [True, False, False, True, False, False]


def test_config_show_prints_the_effective_toml(capsys):
    assert main(["config", "show", "--set", "features.max_corners=123", "--mode", "flow-only"]) == 0
    text = capsys.readouterr().out
    assert "max_corners = 123" in text
    assert "[proximity]" in text and "enabled = false" in text.split("[proximity]")[1].split("[")[0]
    assert 'strategy = "sectors"' in text and "start from --config gaps" in text
    assert main(["config", "show", "--config", "gaps"]) == 0  # what a flight starts from
    text = capsys.readouterr().out
    assert 'strategy = "gaps"' in text and "start from" not in text


@pytest.mark.data
def test_bottle_clip_is_reported_approaching_in_the_centre_before_the_last_fifth(tmp_path):
    clip = data_path("looming-bottle", "approach_bottle_1.mp4")
    out = tmp_path / "bottle"
    assert main(["run", str(clip), "--out", str(out), "--no-progress"]) == 0
    recs = _records(out)
    n = len(recs)
    assert n == 142
    hits = [r for r in recs[: int(0.8 * n)]
            if r["command"] != "forward" and r["threat"]["centre"] >= 0.5
            and any(o["scale"] is not None and o["scale"] > 1.0 and o["ttc_s"] is not None
                    and 100 < o["centre"][0] < 220 for o in r["obstacles"])]
    assert hits, "the bottle must be seen approaching in the centre with a non-forward command"
    assert all(math.isfinite(o["ttc_s"]) for o in hits[0]["obstacles"] if o["ttc_s"] is not None)


@pytest.mark.parametrize("config", ["frame", None, "course"])
def test_a_run_that_avoids_on_most_frames_points_to_the_course_stage(tmp_path, capsys, config):
    """Riding behind a car (GOPR0255 at 10 fps, as the collision evaluation reads it): with
    the course stage off (--config frame) the decision avoids on most of the first 200 frames
    and the run says what to use instead; with the defaults (= --config course) it does not."""
    folder = data_path("dronet-zurich-bicycle", "GOPR0255")
    args = ["run", str(folder), "--fps", "10", "--out", str(tmp_path / "out"), "--no-video",
            "--max-frames", "200", "--no-progress"] + (["--config", config] if config else [])
    assert main(args) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    avoid = 1.0 - summary["commands"].get("forward", 0) / sum(summary["commands"].values())
    hinted = "course.enabled=true" in capsys.readouterr().out
    assert hinted == (config == "frame")
    assert (avoid > 0.5) == hinted
