import json

import cv2
import numpy as np
import pytest

from looming.eval.bgs import evaluate_foreground, open_cdnet, score_mask
from looming.eval.common import DatasetError
from looming.eval.metrics import binary_scores


def test_a_mask_equal_to_its_ground_truth_scores_f_one(cdnet_dir):
    video = open_cdnet(cdnet_dir)
    gt = cv2.imread(str(video.gt_path(20)), cv2.IMREAD_GRAYSCALE)
    s = binary_scores(score_mask(np.where(gt == 255, 255, 0).astype(np.uint8), gt, video.roi))
    assert s["f1"] == 1.0 and s["pwc"] == 0.0


def test_shadow_counts_as_background_and_85_170_are_ignored(cdnet_dir):
    video = open_cdnet(cdnet_dir)
    gt = cv2.imread(str(video.gt_path(20)), cv2.IMREAD_GRAYSCALE)
    gt[0:5, 40:50] = 170
    # moving where the truth is shadow: false positives; anywhere ignored: not counted
    mask = np.where((gt == 255) | (gt == 50) | (gt == 85) | (gt == 170), 255, 0).astype(np.uint8)
    c = score_mask(mask, gt, video.roi)
    shadow_in_roi = int(((gt == 50) & video.roi).sum())
    assert c.fp == shadow_in_roi and c.fn == 0
    assert c.total == int((video.roi & (gt != 85) & (gt != 170)).sum())


def test_pixels_outside_roi_bmp_are_not_scored(cdnet_dir):
    video = open_cdnet(cdnet_dir)
    gt = np.zeros(video.roi.shape, np.uint8)
    mask = np.zeros_like(gt)
    mask[~video.roi] = 255
    assert score_mask(mask, gt, video.roi).fp == 0


def test_evaluation_writes_the_report_and_scores_the_temporal_roi(cdnet_dir, tmp_path):
    rep = evaluate_foreground(cdnet_dir)
    files = rep.write(tmp_path / "out")
    data = json.loads((tmp_path / "out" / "foreground.json").read_text())
    assert {p.name for p in files} >= {"foreground.json", "foreground.md", "foreground_error.png"}
    assert set(data["variants"]) == {"mog+filter", "mog", "mog2+filter", "mog2"}
    assert all(v["frames"] == 20 for v in data["variants"].values())
    for key in ("pixel_error_pct", "f_measure", "recall", "precision", "pwc"):
        assert data["overall"][key] is not None
    # a bright square on a still background is found
    assert data["variants"]["mog2"]["f_measure"] > 0.5
    assert "| mog+filter" in rep.text()


@pytest.mark.parametrize("missing", ["temporalROI.txt", "ROI.bmp", "input/in000011.jpg",
                                     "groundtruth/gt000030.png"])
def test_a_missing_file_is_named(cdnet_dir, missing):
    (cdnet_dir / missing).unlink()
    with pytest.raises(DatasetError, match=missing.split("/")[-1]):
        open_cdnet(cdnet_dir)


def test_real_highway_first_frames(shared_data, tmp_path):
    d = shared_data("cdnet2014-baseline-highway", "highway")
    rep = evaluate_foreground(d)
    v = rep.data["variants"]
    assert v["mog"]["frames"] == 1231  # frames 470-1700, CDnet's temporal ROI
    # MOG2 with the contour filter finds the cars on the still camera (measured F = 0.83)
    assert v["mog2+filter"]["f_measure"] > 0.7
    assert v["mog2+filter"]["f_measure"] > v["mog2"]["f_measure"]
    assert 0.0 < v["mog+filter"]["pixel_error_pct"] < 20.0
