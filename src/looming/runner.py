"""Run the pipeline over a source and write ``frames.jsonl``, ``annotated.mp4`` and
``summary.json`` (what ``looming run`` does, as a library call)."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from looming.errors import LoomingError, OutputError, SourceError, ended_by
from looming.outputs import DiskGuard, JsonlWriter, ReservedJson, prepare_dir, whole_step
from looming.perception.pipeline import Pipeline
from looming.sources.base import MAX_SIDE_PX, Frame, Source, size_problem
from looming.stats import RunStats
from looming.types import FrameResult

log = logging.getLogger(__name__)


class VideoWriter:
    """An MP4 writer that opens on the first frame and reopens nothing: frames of another size
    are resized to the first one's."""

    def __init__(self, path: Path, fps: float) -> None:
        self.path = path
        self.fps = fps if fps and fps > 0 else 15.0
        self._writer: cv2.VideoWriter | None = None
        self._size: tuple[int, int] | None = None
        self.frames = 0

    def write(self, image: np.ndarray) -> None:
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        if self._writer is None:
            h, w = image.shape[:2]
            self._size = (w - w % 2, h - h % 2)
            self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter.fourcc(*"mp4v"),
                                           self.fps, self._size)
            if not self._writer.isOpened():
                raise LoomingError(f"cannot write video {self.path}")
        if (image.shape[1], image.shape[0]) != self._size:
            image = cv2.resize(image, self._size)
        self._writer.write(image)
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None


def iterate(pipeline: Pipeline, source: Source, max_frames: int | None = None,
            stats: RunStats | None = None) -> Iterator[tuple[Frame, FrameResult]]:
    """Yield ``(frame, result)`` for every readable frame; corrupt frames are skipped and
    counted in ``stats.skipped``."""
    stats = stats if stats is not None else RunStats()
    for frame in source.frames():
        if max_frames is not None and stats.frames >= max_frames:
            break
        result = _process(pipeline, frame, stats, source.name)
        if result is not None:
            yield frame, result


def _process(pipeline: Pipeline, frame: Frame, stats: RunStats, name: str = "source"
             ) -> FrameResult | None:
    """The pipeline's result for ``frame``, counted in ``stats``; ``None`` for a frame that
    could not be decoded (skipped and counted)."""
    stats.frames += 1
    if frame.image is None or frame.image.size == 0:
        log.warning("frame %d could not be decoded: skipped", frame.index)
        stats.skipped += 1
        return None
    problem = size_problem(frame.image)
    if problem:
        if frame.image.shape[0] > MAX_SIDE_PX or frame.image.shape[1] > MAX_SIDE_PX:
            raise SourceError(f"{name}: frame {frame.index} is {problem}")
        log.warning("frame %d is %s: skipped", frame.index, problem)
        stats.skipped += 1
        stats.skip_reason = f"frames of {problem}"
        return None
    result = pipeline.process(frame.image, frame.t_s, frame.index, frame.attitude)
    stats.add(result)
    return result


#: the files ``looming run`` writes; an earlier run's are removed first, so a rerun into the
#: same folder never leaves an old video beside new results.
RUN_OUTPUTS = ("frames.jsonl", "summary.json", "annotated.mp4")


def run(pipeline: Pipeline, source: Source, out_dir: str | Path, video: bool = True,
        max_frames: int | None = None,
        on_frame: Callable[[Frame, FrameResult], None] | None = None,
        observer: Callable[[Frame, FrameResult, dict[str, Any]], None] | None = None,
        ) -> dict[str, Any]:
    """Run ``pipeline`` on ``source`` and write the outputs into ``out_dir``.

    ``on_frame`` is called with each frame and its result (progress bars); ``observer`` also gets
    the frame's ``frames.jsonl`` record (``risk`` included), once it is written (recorders).

    Durable on every way out: ``frames.jsonl`` holds whole lines at every moment, and on the
    end of the source, ``max_frames``, a stop signal (:class:`~looming.errors.Stopped`), a full
    disk or any error the video is finished and ``summary.json`` is written with ``ended``
    (``complete``, ``SIGINT``, ``SIGTERM``, ``SIGHUP`` or ``error``) and what was done; then the
    exception, if any, propagates.

    Returns the summary (also written as ``summary.json``).
    """
    from looming.control.clock import ContactClock
    from looming.viz.overlay import draw

    out = prepare_dir(out_dir, RUN_OUTPUTS, keep=[getattr(source, "path", None)])
    stats = RunStats(source=source.name, mode=pipeline.mode.value)
    summary_file = ReservedJson(out / "summary.json", {"ended": "running", **stats.to_json()})
    guard = DiskGuard(out)
    t0 = time.perf_counter()
    failure: BaseException | None = None
    jsonl: JsonlWriter | None = None
    writer: VideoWriter | None = None
    try:
        with ExitStack() as stack:
            stack.callback(source.close)
            jsonl = stack.enter_context(JsonlWriter(out / "frames.jsonl"))
            writer = VideoWriter(out / "annotated.mp4", source.fps or 15.0) if video else None
            if writer is not None:
                stack.callback(writer.close)
            clock = ContactClock(pipeline.config)
            for frame in source.frames():
                if max_frames is not None and stats.frames >= max_frames:
                    break
                guard.check(f"{jsonl.lines} frames")
                with whole_step():  # a stop signal waits for the frame to be written
                    result = _process(pipeline, frame, stats, source.name)
                    if result is None:
                        continue
                    if result.reset:
                        clock.reset()
                    record = result.to_json()
                    width = frame.image.shape[1] if frame.image is not None else 0
                    record["risk"] = round(clock.update(result, width), 4) if width else 0.0
                    jsonl.write(record)
                    if writer is not None and frame.image is not None:
                        writer.write(draw(frame.image, result,
                                          pipeline.config.decision.centre_width))
                    if on_frame is not None:
                        on_frame(frame, result)
                    if observer is not None:
                        observer(frame, result, record)
        if stats.processed == 0:
            why = source.why_unreadable or stats.skip_reason
            raise LoomingError(f"{source.name}: no frame could be read"
                               + (f" ({why})" if why else ""))
    except BaseException as exc:
        failure = exc
        raise
    finally:
        stats.wall_s = time.perf_counter() - t0
        summary = stats.to_json()
        summary["ended"] = ended_by(failure)
        if isinstance(failure, LoomingError):
            summary["error"] = str(failure)
        summary["frames_written"] = jsonl.lines if jsonl is not None else 0
        summary["video_frames"] = writer.frames if writer is not None else None
        try:
            summary_file.write(summary)
            summary_file.close()
        except OutputError:
            if failure is None:
                raise
            log.error("%s could not be written", out / "summary.json")
    return summary
