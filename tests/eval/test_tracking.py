import json

import numpy as np
import pytest

from looming.config import Config
from looming.eval.common import DatasetError
from looming.eval.tracking import (
    evaluate_tracking,
    open_middlebury,
    read_flo,
    sample_flow,
    track_points,
    write_flo,
)


def test_flo_round_trip(tmp_path):
    flow = np.random.default_rng(0).normal(size=(7, 5, 2)).astype(np.float32)
    write_flo(tmp_path / "f.flo", flow)
    assert np.array_equal(read_flo(tmp_path / "f.flo"), flow)


def test_flo_with_a_wrong_tag_is_refused(tmp_path):
    (tmp_path / "f.flo").write_bytes(np.array([1.0, 2, 2], "<f4").tobytes() + bytes(32))
    with pytest.raises(DatasetError, match="not a .flo file"):
        read_flo(tmp_path / "f.flo")


def test_unknown_flow_is_not_scored():
    flow = np.zeros((10, 10, 2), np.float32)
    flow[5, 5] = 1e10
    _, known = sample_flow(flow, np.array([[5.2, 5.2], [2.0, 2.0], [-1.0, 3.0]], np.float32))
    assert known.tolist() == [False, True, False]


def test_a_pair_with_a_known_shift_tracks_correctly(middlebury_dir):
    pair = open_middlebury(middlebury_dir)
    shift = pair.flow[0, 0]  # the fixture's constant shift, (3, -2) px
    score, pts, nxt, _ = track_points(pair, Config(), False, False, 1.0)
    assert score.detected > 50
    assert score.correct >= 0.95 * score.detected
    assert score.median_epe_px < 0.2
    assert np.median(nxt - pts, axis=0) == pytest.approx(shift, abs=0.1)


def test_a_wrong_flow_makes_points_incorrect(middlebury_dir):
    flow = read_flo(middlebury_dir / "flow10.flo")
    write_flo(middlebury_dir / "flow10.flo", flow + 2.0)
    score = track_points(open_middlebury(middlebury_dir), Config(), False, False, 1.0)[0]
    assert score.correct == 0 and score.incorrect == score.tracked > 0


def test_evaluation_report_has_the_ablations_and_the_pyramid_sweep(middlebury_dir, tmp_path):
    rep = evaluate_tracking(middlebury_dir)
    rep.write(tmp_path)
    data = json.loads((tmp_path / "tracking.json").read_text())
    assert set(data["settings"]) == {"fg+clust", "clust", "fg", "none"}
    assert set(data["pyramid_sweep"]) == {"0", "1", "2", "3", "4"}
    assert data["warmup_frames"] == 3
    assert data["settings"]["none"]["correct"] >= 0.95 * data["settings"]["none"]["detected"]
    for key in ("points", "correct", "incorrect", "median_epe_px"):
        assert key in data["overall"]
    assert (tmp_path / "tracking_levels.png").stat().st_size > 0


def test_without_earlier_frames_the_foreground_rows_are_left_out(middlebury_dir):
    for n in (7, 8, 9):
        (middlebury_dir / f"frame{n:02d}.png").unlink()
    rep = evaluate_tracking(middlebury_dir, levels=(3,))
    assert set(rep.data["settings"]) == {"clust", "none"}


def test_a_missing_flow_file_is_named(middlebury_dir):
    (middlebury_dir / "flow10.flo").unlink()
    with pytest.raises(DatasetError, match="flow10.flo"):
        open_middlebury(middlebury_dir)


def test_real_rubberwhale(shared_data):
    rep = evaluate_tracking(shared_data("middlebury-flow", "RubberWhale"))
    s = rep.data["settings"]["none"]
    # Shi-Tomasi + pyramidal LK on RubberWhale: measured 146 of 151 scored points within 1 px
    assert s["detected"] > 100
    assert s["correct"] / s["scored"] > 0.9
    assert s["median_epe_px"] < 0.2
