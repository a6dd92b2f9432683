"""Synthetic test scenes made in code: a textured object coming at a static camera (and a
camera turning as it flies at a wall, :func:`turning_approach`).

Used by the tests, the benchmarks and as a self-contained demo input. The object is a textured
square at distance ``z0_m`` moving at ``speed_mps`` toward the camera; its image grows as
``1 / Z(t)`` (pinhole), so its true time to contact at time t is ``Z(t) / speed``.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np

from looming.sources.base import Frame, Source
from looming.types import Attitude, focal_px


def texture(shape: tuple[int, int], seed: int, blob_px: float = 6.0, contrast: float = 1.0
            ) -> np.ndarray:
    """A ``uint8`` grey texture of random blobs with corners (smoothed noise, quantised)."""
    rng = np.random.default_rng(seed)
    h, w = shape
    small = rng.random((max(2, int(h / blob_px)), max(2, int(w / blob_px))))
    img = cv2.resize(small, (w, h), interpolation=cv2.INTER_NEAREST)
    img = cv2.GaussianBlur(img, (0, 0), 0.8)
    img = 128 + contrast * 110 * (img - 0.5) * 2
    return np.clip(img, 0, 255).astype(np.uint8)


@dataclass
class ApproachScene:
    """Parameters of the scene.

    Attributes:
        width, height: frame size, px.
        fps: frame rate, Hz.
        n_frames: frames in the clip.
        centre_x: horizontal position of the object as a fraction of the width (0.5 = centre).
        centre_y: vertical position as a fraction of the height.
        z0_m: initial distance, m.
        speed_mps: closing speed, m/s.
        size_m: object side, m.
        focal_px: focal length, px.
        static: the object does not move (a static scene).
        seed: texture seed.
    """

    width: int = 320
    height: int = 240
    fps: float = 15.0
    n_frames: int = 45
    centre_x: float = 0.5
    centre_y: float = 0.5
    z0_m: float = 6.0
    speed_mps: float = 1.0
    size_m: float = 0.6
    focal_px: float = 200.0
    static: bool = False
    seed: int = 1

    def distance_m(self, t_s: float) -> float:
        return self.z0_m if self.static else self.z0_m - self.speed_mps * t_s

    def frame(self, background: np.ndarray, patch: np.ndarray, t_s: float) -> np.ndarray:
        z = max(0.2, self.distance_m(t_s))
        side = max(2, int(round(self.focal_px * self.size_m / z)))
        obj = cv2.resize(patch, (side, side), interpolation=cv2.INTER_LINEAR)
        img = background.copy()
        cx, cy = int(self.centre_x * self.width), int(self.centre_y * self.height)
        x0, y0 = cx - side // 2, cy - side // 2
        xa, ya = max(0, x0), max(0, y0)
        xb, yb = min(self.width, x0 + side), min(self.height, y0 + side)
        if xb > xa and yb > ya:
            img[ya:yb, xa:xb] = obj[ya - y0 : yb - y0, xa - x0 : xb - x0]
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)

    def frames(self) -> Iterator[tuple[np.ndarray, float]]:
        """``(bgr_frame, t_s)`` for each frame."""
        background = texture((self.height, self.width), self.seed, blob_px=10.0, contrast=0.5)
        patch = texture((256, 256), self.seed + 1, blob_px=24.0, contrast=1.0)
        for i in range(self.n_frames):
            t = i / self.fps
            yield self.frame(background, patch, t), t


class SyntheticSource(Source):
    """An :class:`ApproachScene` as a frame source."""

    def __init__(self, scene: ApproachScene | None = None) -> None:
        self.scene = scene or ApproachScene()
        self.fps = self.scene.fps
        self.length = self.scene.n_frames
        self.name = "synthetic"

    def frames(self) -> Iterator[Frame]:
        for i, (img, t) in enumerate(self.scene.frames()):
            yield Frame(img, t, i)


def write_video(path: str, scene: ApproachScene) -> None:
    """Write the scene as an MP4 file."""
    writer = cv2.VideoWriter(path, cv2.VideoWriter.fourcc(*"mp4v"), scene.fps,
                             (scene.width, scene.height))
    try:
        for img, _ in scene.frames():
            writer.write(img)
    finally:
        writer.release()


def turning_approach(width: int = 320, height: int = 240, fps: float = 15.0, n_frames: int = 40,
                     z0_m: float = 8.0, speed_mps: float = 1.0, yaw_rate_radps: float = 0.1,
                     hfov_deg: float = 90.0, seed: int = 3
                     ) -> Iterator[tuple[np.ndarray, float, float, Attitude]]:
    """A camera flying at a textured wall ``z0_m`` away while it turns left: the image zooms
    about the centre by ``z0 / z(t)`` and the scene moves right by ``f yaw(t)`` (so over a
    short span by about ``f tan(dyaw)``, as a rotation moves the image's centre).

    Yields ``(grey image, t_s, distance to the wall m, the body's attitude)``.
    """
    wall = texture((height * 2, width * 2), seed=seed, blob_px=8.0)
    f = focal_px(width, hfov_deg)
    for i in range(n_frames):
        t = i / fps
        z = z0_m - speed_mps * t
        s, yaw = z0_m / z, yaw_rate_radps * t
        m = np.array([[s, 0, width / 2 - s * width + f * yaw],
                      [0, s, height / 2 - s * height]], np.float32)
        img = cv2.warpAffine(wall, m, (width, height), flags=cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_REFLECT)
        yield img, t, z, Attitude(yaw)
