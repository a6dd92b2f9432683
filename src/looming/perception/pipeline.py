"""The pipeline: one frame in, one :class:`~looming.types.FrameResult` out.

The stages are data: :data:`STAGE_TYPES` lists them in order, each a
:class:`~looming.perception.base.Stage` with its name, its config table and its switch (the
table's ``enabled``):

    foreground (4.1) -> tracking of the previous frame's points (4.2) -> depth (4.4)
    -> features (4.2) inside the mask -> clustering (4.3), handed on to the next frame
    -> proximity: tracked points grouped as in Fig. 4.9, their expansion (4.5)
    -> course: which obstacles lie on the collision course, and the window ahead
    -> space (off by default): the expansion of image strips, added to the obstacles -> decision

Timing, ``reset`` and the list of stages come from that list. The thesis's ablations are
:class:`~looming.config.Mode` values that set the switches (``foreground.enabled``,
``clustering.enabled``, ``depth.enabled``, ``proximity.enabled``); a switched-off stage passes on
its ``off`` result.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass

import cv2
import numpy as np

from looming.config import Config, Mode
from looming.perception.base import FrameState, Stage
from looming.perception.clustering import Clustering, ClusteringResult
from looming.perception.course import Course
from looming.perception.decision import Decision, DecisionResult
from looming.perception.depth import Depth, DepthResult
from looming.perception.features import Features, FeaturesResult
from looming.perception.foreground import Foreground, ForegroundResult
from looming.perception.proximity import Proximity
from looming.perception.space import Space
from looming.perception.tracking import Tracking, TrackingResult
from looming.types import Attitude, Cluster, FrameResult

log = logging.getLogger(__name__)

#: the stages, in the order they run on each frame.
STAGE_TYPES: tuple[type[Stage], ...] = (
    Foreground, Tracking, Depth, Features, Clustering, Proximity, Course, Space, Decision,
)
#: their names: the keys of ``FrameResult.timings_ms`` (with ``total``).
STAGES = tuple(t.name for t in STAGE_TYPES)


def to_grey(image: np.ndarray) -> np.ndarray:
    """``(H, W) uint8`` from BGR, BGRA or grey."""
    if image.ndim == 2:
        return image if image.dtype == np.uint8 else cv2.convertScaleAbs(image)
    if image.ndim == 3 and image.shape[2] == 1:
        return image[:, :, 0]
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    raise ValueError(f"unsupported image shape {image.shape}")


def working(grey: np.ndarray, width_px: int) -> tuple[np.ndarray, tuple[float, float]]:
    """``grey`` resized to ``width_px`` wide, its aspect kept (area-averaged when it shrinks,
    bilinear when it grows; 0 or its own width: as it is), and the factors ``(fx, fy)`` from
    the result's pixels to the input's."""
    h, w = grey.shape[:2]
    if width_px <= 0 or w == width_px:
        return grey, (1.0, 1.0)
    height = max(1, int(round(h * width_px / w)))
    small = cv2.resize(grey, (width_px, height),
                       interpolation=cv2.INTER_AREA if w > width_px else cv2.INTER_LINEAR)
    return small, (w / width_px, h / height)


#: a frame whose 99th percentile grey level lies under this is brightened (``image.gain_max``).
GAIN_TARGET = 200.0
#: the gain applied changes only when the one a frame asks for differs from it by more than
#: this factor (a gain that followed every frame would flicker the foreground model).
GAIN_BAND = 1.25


def exposure_gain(grey: np.ndarray, gain_max: float) -> float:
    """The digital gain ``grey`` asks for: ``GAIN_TARGET / p99`` (its 99th percentile grey
    level, on every 4th pixel of every 4th row), between 1 and ``gain_max``; 1 for a frame
    exposed as usual."""
    if gain_max <= 1.0:
        return 1.0
    p99 = float(np.percentile(grey[::4, ::4], 99))
    return float(min(gain_max, max(1.0, GAIN_TARGET / max(p99, 1.0))))


def brightened(grey: np.ndarray, gain: float) -> np.ndarray:
    """``grey`` times ``gain`` (saturating), or ``grey`` itself at a gain of 1."""
    return grey if gain <= 1.0 else cv2.convertScaleAbs(grey, alpha=gain)


def scaled(result: FrameResult, factors: tuple[float, float], shape: tuple[int, int]) -> FrameResult:
    """``result`` of a frame worked on resized (:func:`working`), in the pixels of the input of
    ``shape`` (H, W): points, boxes and the mask (nearest neighbour)."""
    fx, fy = factors
    if fx == 1.0 and fy == 1.0:
        return result
    f = np.array([fx, fy], np.float32)

    def box(b: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
        return (int(round(b[0] * fx)), int(round(b[1] * fy)), max(1, int(round(b[2] * fx))),
                max(1, int(round(b[3] * fy))))

    mask = result.mask
    if mask is not None:
        mask = cv2.resize(mask, (shape[1], shape[0]), interpolation=cv2.INTER_NEAREST)
    return dataclasses.replace(
        result, mask=mask, points=result.points * f, prev_points=result.prev_points * f,
        features=result.features * f,
        clusters=tuple(Cluster(c.members * f, c.indices) for c in result.clusters),
        obstacles=tuple(dataclasses.replace(ob, bbox_px=box(ob.bbox_px),
                                            centre_px=(ob.centre_px[0] * fx, ob.centre_px[1] * fy))
                        for ob in result.obstacles))


@dataclass(frozen=True)
class StageSlot:
    """One entry of a pipeline: the stage's name, the stage, and its switch."""

    name: str
    stage: Stage
    enabled: bool


def build_stages(config: Config) -> list[StageSlot]:
    """The slots of :data:`STAGE_TYPES`, each stage built from ``config``."""
    return [StageSlot(t.name, t.from_config(config), t.enabled(config)) for t in STAGE_TYPES]


class Pipeline:
    """The thesis's obstacle detection and decision, frame by frame.

    Args:
        config: parameters (defaults from :class:`~looming.config.Config`).
        mode: ``proposed``, ``no-foreground``, ``flow-only`` or ``template-only``.

    Call :meth:`process` once per frame in time order. A change of frame size, or time going
    backwards, resets every stage (logged, and ``FrameResult.reset`` is set). A step forward in
    time of more than :attr:`MAX_STEP_S` (frames dropped, or left out of a dataset) restarts
    perception and keeps the decision: nothing tracks or matches across it, while the obstacle
    the decision was avoiding is still there (``FrameResult.reset`` is not set).
    """

    #: a longer step between two frames restarts every stage but the decision, s: the tracks
    #: and the expansion baselines (0.3-0.5 s) cannot span it.
    MAX_STEP_S = 1.0

    def __init__(self, config: Config | None = None, mode: Mode | str = Mode.PROPOSED) -> None:
        self.mode = Mode.parse(mode)
        self.config = self.mode.apply((config or Config()).validate())
        self.stages = build_stages(self.config)
        self._last: FrameState | None = None
        self._shape: tuple[int, ...] | None = None
        self._count = 0
        self._gain = 1.0  # the digital gain applied (image.gain_max)

    def stage(self, name: str) -> Stage:
        """The stage called ``name``."""
        for slot in self.stages:
            if slot.name == name:
                return slot.stage
        raise KeyError(f"no stage '{name}': the stages are {', '.join(s.name for s in self.stages)}")

    def reset(self) -> None:
        """Forget everything carried between frames: every stage's state (the controller's too)."""
        for slot in self.stages:
            slot.stage.reset()
        self._last = None
        self._shape = None
        self._gain = 1.0

    def _reset_for(self, grey: np.ndarray, t_s: float) -> bool:
        shape = grey.shape[:2]
        if self._shape is None:
            self._shape = shape
            return True
        reason = None
        if shape != self._shape:
            reason = f"frame size changed from {self._shape[1]}x{self._shape[0]} to {shape[1]}x{shape[0]}"
        elif self._last is not None and t_s <= self._last.t_s:
            reason = f"time went from {self._last.t_s:.3f} s to {t_s:.3f} s"
        if reason is None:
            if self._last is not None and t_s - self._last.t_s > self.MAX_STEP_S:
                log.info("restarting perception: %.3f s without frames", t_s - self._last.t_s)
                for slot in self.stages:
                    if slot.name != "decision":
                        slot.stage.reset()
                self._last = None
            return False
        log.info("resetting the pipeline: %s", reason)
        self.reset()
        self._shape = shape
        return True

    def process(self, image: np.ndarray, t_s: float, frame: int | None = None,
                attitude: Attitude | None = None) -> FrameResult:
        """Run every stage on one frame (BGR or grey, ``uint8``) taken at ``t_s`` seconds, with
        the vehicle's ``attitude`` then when it is known (the window ahead and the space stage
        take the camera's rotation from it)."""
        timings: dict[str, float] = {}
        t_start = time.perf_counter()
        full = to_grey(image)
        grey, factors = working(full, self.config.image.width_px)
        index = self._count if frame is None else frame
        self._count += 1
        reset = self._reset_for(full, t_s)
        asked = exposure_gain(grey, self.config.image.gain_max)
        if not 1.0 / GAIN_BAND <= asked / self._gain <= GAIN_BAND:
            self._gain = asked
        grey = brightened(grey, self._gain)
        last = self._last
        state = FrameState(grey, t_s, (t_s - last.t_s) if last is not None else 0.0, last,
                           attitude=attitude)
        t0 = time.perf_counter()
        for slot in self.stages:
            stage = slot.stage
            state.results[slot.name] = stage.process(state) if slot.enabled else stage.off(state)
            t1 = time.perf_counter()
            timings[slot.name] = (t1 - t0) * 1e3
            t0 = t1
        state.previous = None  # keep one frame back, not the whole run
        self._last = state

        tracks = state.get("tracking", TrackingResult)
        decision = state.get("decision", DecisionResult)
        result = scaled(FrameResult(
            frame=index, t_s=t_s, mask=state.get("foreground", ForegroundResult).mask,
            points=tracks.points, prev_points=tracks.prev_points,
            near=state.get("depth", DepthResult).near,
            features=state.get("features", FeaturesResult).points,
            clusters=state.get("clustering", ClusteringResult).clusters,
            obstacles=decision.obstacles, threat=decision.threat, control=decision.control,
            timings_ms=timings, reset=reset,
        ), factors, full.shape[:2])
        timings["total"] = (time.perf_counter() - t_start) * 1e3  # the mapping back included
        return result
