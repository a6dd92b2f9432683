"""The camera model between the renderer and the pipeline: latency (frames delivered late),
sensor noise, exposure changes and motion blur.

Defaults (``[camera]``) are like the AR.Drone 2.0 front camera as streamed to the thesis's laptop:
640x360, about 15 fps, about 90 degrees.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from looming.sim.scenario import CameraSpec


def latency_frames(spec: CameraSpec) -> int:
    """Frames by which delivery lags the capture: ``round(latency_s * fps)``."""
    return int(round(spec.latency_s * spec.fps))


class CameraModel:
    """Turns clean renders into the frames the pipeline receives.

    ``capture(images, t_s)`` takes one render (or several across the exposure, averaged: motion
    blur) and returns the frame delivered now, ``(image, t_capture_s)``, or ``None`` while the
    latency queue fills. Noise and exposure draw from ``rng`` (deterministic per run).
    """

    def __init__(self, spec: CameraSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        self.rng = rng
        self._queue: deque[tuple[np.ndarray, float]] = deque()
        self._delay = latency_frames(spec)
        self._log_gain = 0.0

    @property
    def blur_samples(self) -> int:
        """Renders averaged per frame (1 = no motion blur)."""
        return 1 if self.spec.motion_blur <= 0 else 3

    def exposure_offsets_s(self) -> list[float]:
        """Times before the frame time at which the blur renders are taken, s."""
        n = self.blur_samples
        if n == 1:
            return [0.0]
        span = self.spec.motion_blur / self.spec.fps
        return [span * i / (n - 1) for i in range(n)]

    def capture(self, images: list[np.ndarray], t_s: float) -> tuple[np.ndarray, float] | None:
        s = self.spec
        img = images[0].astype(np.float32) if len(images) == 1 else np.mean(
            np.stack(images).astype(np.float32), axis=0)
        if s.exposure_std > 0:  # mean-reverting random walk of the log gain
            self._log_gain = 0.9 * self._log_gain + s.exposure_std * float(self.rng.standard_normal())
            img *= math.exp(self._log_gain)
        if s.noise_std > 0:
            img += s.noise_std * self.rng.standard_normal(img.shape, dtype=np.float32)
        out = np.clip(img + 0.5, 0, 255).astype(np.uint8)
        self._queue.append((out, t_s))
        if len(self._queue) <= self._delay:
            return None
        return self._queue.popleft()
