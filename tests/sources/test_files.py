import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from looming.errors import SourceError
from looming.sources.base import Frame
from looming.sources.files import (
    CameraSource,
    ImageFolderSource,
    LatestFrame,
    VideoFileSource,
    natural_key,
    open_source,
)
from looming.sources.synthetic import ApproachScene, write_video


def test_natural_order_puts_frame_2_before_frame_10():
    names = ["frame_10.pgm", "frame_2.pgm", "frame_1.pgm", "frame_100.pgm"]
    assert [p.name for p in sorted(map(Path, names), key=natural_key)] == [
        "frame_1.pgm", "frame_2.pgm", "frame_10.pgm", "frame_100.pgm"]


def test_video_file_frames_and_float_timestamps(tmp_path):
    path = tmp_path / "a.mp4"
    write_video(str(path), ApproachScene(n_frames=10, fps=12.5))
    src = VideoFileSource(path)
    frames = list(src.frames())
    assert src.fps == pytest.approx(12.5) and len(frames) == 10
    assert frames[3].t_s == pytest.approx(3 / 12.5)
    assert frames[0].image.shape == (240, 320, 3)


def test_folder_of_grey_16_bit_images_becomes_uint8(tmp_path):
    img = (np.arange(64 * 64, dtype=np.uint16).reshape(64, 64) * 15)
    cv2.imwrite(str(tmp_path / "0.png"), img)
    (frame,) = list(ImageFolderSource(tmp_path).frames())
    assert frame.image.dtype == np.uint8 and frame.image.shape == (64, 64)


def test_open_source_errors_name_the_problem(tmp_path):
    with pytest.raises(SourceError, match="not found"):
        open_source(str(tmp_path / "missing.mp4"))
    with pytest.raises(SourceError, match="holds no images"):
        open_source(str(tmp_path))
    with pytest.raises(SourceError, match="cannot open camera"):
        open_source("cam:97")


def test_latest_frame_keeps_only_the_newest_and_counts_drops():
    box = LatestFrame()
    for i in range(5):
        box.put(Frame(None, float(i), i))
    got = box.get(timeout_s=0.1)
    assert got.index == 4 and box.dropped == 4
    assert box.get(timeout_s=0.05) is None  # nothing newer yet
    box.close()
    assert box.get(timeout_s=1.0) is None


def test_camera_source_delivers_latest_frames_without_backlog(tmp_path):
    # OpenCV opens a file path as a capture device too; the capture thread reads it as fast as it
    # can while the consumer is slow, so frames are dropped, never queued.
    path = tmp_path / "cam.mp4"
    write_video(str(path), ApproachScene(n_frames=60))
    src = CameraSource(str(path))
    try:
        seen = []
        for frame in src.frames():
            seen.append(frame.index)
            time.sleep(0.02)
    finally:
        src.close()
    assert seen == sorted(seen) and len(set(seen)) == len(seen)
    assert len(seen) < 60 and src.latest.dropped > 0
