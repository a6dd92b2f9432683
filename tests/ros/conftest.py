"""Fixtures for the ROS and bag tests: the bottle clip and its frames, the library's decisions."""

from __future__ import annotations

from pathlib import Path

import pytest

from .rosutil import BOTTLE, decisions


@pytest.fixture(scope="session")
def bottle_clip() -> Path:
    if not BOTTLE.exists():
        pytest.skip(f"the bottle clip is absent: {BOTTLE}")
    return BOTTLE


@pytest.fixture(scope="session")
def bottle_frames(bottle_clip: Path) -> list:
    from looming.sources.files import open_source

    with open_source(str(bottle_clip)) as src:
        frames = [f for f in src.frames() if f.image is not None]
    assert len(frames) == 142
    return frames


@pytest.fixture(scope="session")
def bottle_decisions(bottle_frames: list) -> list:
    return decisions(bottle_frames)


@pytest.fixture(scope="session")
def grey_frames(bottle_frames: list) -> list:
    """The clip as grey frames (what a mono8 camera sends)."""
    import cv2

    from looming.sources.base import Frame

    return [Frame(cv2.cvtColor(f.image, cv2.COLOR_BGR2GRAY), f.t_s, f.index) for f in bottle_frames]


@pytest.fixture(scope="session")
def grey_decisions(grey_frames: list) -> list:
    return decisions(grey_frames)
