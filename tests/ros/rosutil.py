"""Constants and helpers shared by the ROS and bag tests."""

from __future__ import annotations

import os
from pathlib import Path

# ../shared/data from the project root (CI); LOOMING_DATA overrides it (a worktree elsewhere).
DATA = Path(os.environ.get("LOOMING_DATA")
            or Path(__file__).resolve().parents[2].parent / "shared" / "data")
BOTTLE = DATA / "looming-bottle" / "approach_bottle_1.mp4"

#: The pipeline mode the live tests run (the default). Decisions are compared with the library's
#: own on the same frames; "steers away" relies on the pipeline doing so on the bottle clip.
MODE = "proposed"

#: ROS 2 domain and ROS 1 master port of these tests (other suites run beside them).
ROS_DOMAIN_ID = "77"
ROS1_MASTER_PORT = 17311


def decisions(frames: list, mode: str = MODE) -> list:
    """The library's decisions (``FrameResult.to_json()``) frame by frame."""
    from looming.perception.pipeline import Pipeline

    pipe = Pipeline(mode=mode)
    return [pipe.process(f.image, f.t_s, f.index).to_json() for f in frames]


def ros2_env() -> dict[str, str]:
    """Environment for ROS 2 processes of these tests: own domain, discovery on localhost."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=ROS_DOMAIN_ID, ROS_LOCALHOST_ONLY="1",
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return env
