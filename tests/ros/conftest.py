"""Fixtures for the ROS and bag tests: the bottle clip and its frames, the library's decisions."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# ../shared/data from the project root (CI); LOOMING_DATA overrides it (a worktree elsewhere).
DATA = Path(os.environ.get("LOOMING_DATA")
            or Path(__file__).resolve().parents[2].parent / "shared" / "data")
BOTTLE = DATA / "looming-bottle" / "approach_bottle_1.mp4"

#: The pipeline mode the live tests run. The moving-camera bottle clip gives the proposed mode's
#: MOG foreground no pixels (the whole frame moves), so the tests use the thesis's no-foreground
#: ablation, which does steer away on it; the decisions compared are the library's own.
MODE = "no-foreground"

#: ROS 2 domain and ROS 1 master port of these tests (other suites run beside them).
ROS_DOMAIN_ID = "77"
ROS1_MASTER_PORT = 17311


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


def decisions(frames: list, mode: str = MODE) -> list:
    """The library's decisions (``FrameResult.to_json()``) frame by frame."""
    from looming.perception.pipeline import Pipeline

    pipe = Pipeline(mode=mode)
    return [pipe.process(f.image, f.t_s, f.index).to_json() for f in frames]


@pytest.fixture(scope="session")
def bottle_decisions(bottle_frames: list) -> list:
    return decisions(bottle_frames)


def ros2_env() -> dict[str, str]:
    """Environment for ROS 2 processes of these tests: own domain, discovery on localhost."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=ROS_DOMAIN_ID, ROS_LOCALHOST_ONLY="1",
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return env


@pytest.fixture(scope="session")
def grey_frames(bottle_frames: list) -> list:
    """The clip as grey frames (what a mono8 camera sends)."""
    import cv2

    from looming.sources.base import Frame

    return [Frame(cv2.cvtColor(f.image, cv2.COLOR_BGR2GRAY), f.t_s, f.index) for f in bottle_frames]


@pytest.fixture(scope="session")
def grey_decisions(grey_frames: list) -> list:
    return decisions(grey_frames)
