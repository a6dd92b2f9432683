"""Fixtures for the evaluation tests: tiny datasets in each layout, built in code."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from looming.sources.synthetic import texture

ROOT = Path(__file__).resolve().parents[2]
#: ../shared/data next to the project; LOOMING_DATA overrides it (e.g. from a git worktree).
DATA = Path(os.environ.get("LOOMING_DATA", ROOT.parent / "shared" / "data"))


def _shared_data(*parts: str) -> Path:
    p = DATA.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"needs the shared data set {p} (absent here; set LOOMING_DATA to its folder)")
    return p


@pytest.fixture
def shared_data():  # type: ignore[no-untyped-def]
    """``shared_data(*parts)``: a path under the shared data folder, or skip saying what is
    missing."""
    return _shared_data


@pytest.fixture
def cdnet_dir(tmp_path: Path) -> Path:
    """A 30-frame 200x60 CDnet video: a bright square moving over a static texture; frames 11-30 scored.

    Ground truth marks the square 255, a shadow band 50, an unknown rim 170 and the left
    column 85; ROI.bmp excludes the bottom rows.
    """
    d = tmp_path / "cdnet"
    (d / "input").mkdir(parents=True)
    (d / "groundtruth").mkdir()
    h, w = 60, 200
    bg = texture((h, w), seed=1, contrast=0.3)
    for n in range(1, 31):
        img = bg.copy()
        gt = np.zeros((h, w), np.uint8)
        x = 6 * n  # 6 px a frame: each pixel is under the square for two frames
        img[20:40, x : x + 12] = 255
        gt[20:40, x : x + 12] = 255
        gt[40:44, x : x + 12] = 50
        gt[:, :4] = 85
        cv2.imwrite(str(d / "input" / f"in{n:06d}.jpg"), cv2.cvtColor(img, cv2.COLOR_GRAY2BGR),
                    [cv2.IMWRITE_JPEG_QUALITY, 100])
        cv2.imwrite(str(d / "groundtruth" / f"gt{n:06d}.png"), gt)
    roi = np.full((h, w), 255, np.uint8)
    roi[55:, :] = 0
    cv2.imwrite(str(d / "ROI.bmp"), roi)
    (d / "temporalROI.txt").write_text("11 30\n")
    return d


SHIFT_PX = (3.0, -2.0)


@pytest.fixture
def middlebury_dir(tmp_path: Path) -> Path:
    """A Middlebury folder whose frames 07..11 are a texture shifted by SHIFT_PX each frame,
    with the true constant flow in flow10.flo."""
    from looming.eval.tracking import write_flo

    d = tmp_path / "pair"
    d.mkdir()
    big = texture((200, 240), seed=3, blob_px=5.0)
    for k, n in enumerate(range(7, 12)):
        dx, dy = SHIFT_PX[0] * (k - 3), SHIFT_PX[1] * (k - 3)  # frame10 is the reference
        m = np.float32([[1, 0, dx], [0, 1, dy]])
        img = cv2.warpAffine(big, m, (240, 200), flags=cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_REFLECT)
        cv2.imwrite(str(d / f"frame{n:02d}.png"), img)
    flow = np.empty((200, 240, 2), np.float32)
    flow[..., 0], flow[..., 1] = SHIFT_PX
    write_flo(d / "flow10.flo", flow)
    return d


@pytest.fixture
def write_sequence():  # type: ignore[no-untyped-def]
    """``write_sequence(folder, numbers, labels)``: write a DroNet sequence folder."""
    return _write_sequence


def _write_sequence(folder: Path, numbers: list[int], labels: list[int], seed: int = 0) -> None:
    """A DroNet sequence: a texture object that grows frame by frame, labels as given."""
    folder.mkdir(parents=True)
    h, w = 96, 128
    bg = texture((h, w), seed=seed, contrast=0.4)
    obj = texture((200, 200), seed=seed + 1)
    for k, n in enumerate(numbers):
        side = 20 + 4 * k
        img = bg.copy()
        patch = cv2.resize(obj, (side, side))
        y0, x0 = max(0, h // 2 - side // 2), max(0, w // 2 - side // 2)
        crop = patch[: h - y0, : w - x0]
        img[y0 : y0 + crop.shape[0], x0 : x0 + crop.shape[1]] = crop
        cv2.imwrite(str(folder / f"frame_{n}.pgm"), img)
    (folder / "labels.txt").write_text("\n".join(str(v) for v in labels))


@pytest.fixture(autouse=True)
def _close_figures():  # type: ignore[no-untyped-def]
    """Reports that a test does not write keep their matplotlib figures open: close them."""
    yield
    import matplotlib.pyplot as plt

    plt.close("all")
