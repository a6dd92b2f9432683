"""Video files, image folders and cameras through OpenCV."""

from __future__ import annotations

import logging
import math
import os
import re
import threading
import time
from collections.abc import Iterator
from pathlib import Path

# An image header may claim any size, and OpenCV allocates what it says: cap it well above the
# largest frame looming takes (read when the first image is decoded; a user's setting wins).
os.environ.setdefault("OPENCV_IO_MAX_IMAGE_PIXELS", str(8192 * 8192))

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from looming.errors import SourceError, cause
from looming.sources.base import Frame, Source
from looming.sources.mailbox import LatestFrame

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".pgm", ".ppm", ".pnm", ".tif", ".tiff",
                  ".webp")


def natural_key(path: Path) -> tuple[object, ...]:
    """Sort key that orders numbers by value: frame_2 before frame_10."""
    parts = re.split(r"(\d+)", path.name)
    return tuple(int(p) if p.isdigit() else p.lower() for p in parts)


def frame_number(path: Path) -> int | None:
    """The last number in a file name (``frame_12.pgm`` -> 12), or ``None``."""
    numbers = re.findall(r"\d+", path.stem)
    return int(numbers[-1]) if numbers else None


class VideoFileSource(Source):
    """A video file read with OpenCV/FFmpeg; frame ``i`` is at ``i / fps`` seconds (float fps, so
    29.97 stays 29.97; 30 fps is assumed when the container gives none)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.name = self.path.name
        if not self.path.exists():
            raise SourceError(f"video file not found: {self.path}")
        if not self.path.is_file():
            raise SourceError(f"not a video file: {self.path}")
        check_readable(self.path, "video file")
        cap = cv2.VideoCapture(str(self.path))
        try:
            if not cap.isOpened():
                raise SourceError(
                    f"cannot open {self.path} as a video (not a format OpenCV/FFmpeg reads, or "
                    "damaged)"
                )
            fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
            self.fps = fps if fps > 0 else None
            n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
            self.length = n if n > 0 else None
            ok, _ = cap.read()
            if not ok:
                raise SourceError(f"{self.path} holds no readable video frame")
        finally:
            cap.release()

    def frames(self) -> Iterator[Frame]:
        cap = cv2.VideoCapture(str(self.path))
        try:
            period = 1.0 / self.fps if self.fps else 1.0 / 30.0
            index = 0
            failures = 0
            while True:
                ok = cap.grab()
                if not ok:
                    # A failed grab is the end, unless frames remain (a corrupt packet).
                    if self.length is not None and index < self.length - 1 and failures < 5:
                        failures += 1
                        yield Frame(None, index * period, index)
                        index += 1
                        continue
                    break
                ok, image = cap.retrieve()
                yield Frame(image if ok else None, index * period, index)
                index += 1
                failures = 0
        finally:
            cap.release()


class ImageFolderSource(Source):
    """A folder of images in natural order (frame_2 before frame_10), ``fps`` frames a second.

    When every file name carries a number and the numbers rise strictly (``frame_1.pgm``,
    ``frame_2.pgm``, ...), the image numbered ``N`` is at ``(N - N_first) / fps`` s, so frames
    a dataset left out show as a jump in time; otherwise the ``i``-th image is at ``i / fps``.
    """

    def __init__(self, path: str | Path, fps: float = 30.0) -> None:
        self.path = Path(path)
        self.name = self.path.name
        if not (fps > 0 and math.isfinite(fps)):
            raise SourceError(f"the frame rate of an image folder must be a positive number, "
                              f"got {fps}")
        if not self.path.is_dir():
            raise SourceError(f"image folder not found: {self.path}")
        try:
            self.files = sorted(
                (p for p in self.path.iterdir()
                 if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()),
                key=natural_key,
            )
        except OSError as exc:
            raise SourceError(f"cannot read the image folder {self.path}: {cause(exc)}") from None
        if not self.files:
            raise SourceError(
                f"{self.path} holds no images ({', '.join(s[1:] for s in IMAGE_SUFFIXES[:6])}, ...)"
            )
        self.fps: float = fps
        self.length = len(self.files)
        numbers = [frame_number(p) for p in self.files]
        steps = [b - a for a, b in zip(numbers, numbers[1:], strict=False)
                 if a is not None and b is not None]
        #: the images' frame numbers, when they rise strictly (else ``None``: times by position)
        self.numbers: list[int] | None = (
            [n for n in numbers if n is not None]
            if None not in numbers and all(d > 0 for d in steps) else None)

    def frames(self) -> Iterator[Frame]:
        for index, path in enumerate(self.files):
            try:
                image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            except cv2.error:  # a header claiming a size OpenCV refuses to allocate
                image = None
            if image is not None:
                image = to_uint8_bgr_or_grey(image)
            if image is None:
                self.why_unreadable = _why_unreadable(path)
                log.warning("%s cannot be read: %s", path, self.why_unreadable)
            k = index if self.numbers is None else self.numbers[index] - self.numbers[0]
            yield Frame(image, k / self.fps, index)


def _why_unreadable(path: Path) -> str:
    try:
        with path.open("rb") as f:
            empty = not f.read(1)
    except OSError as exc:
        return f"{path.name}: {cause(exc)}"
    return f"{path.name}: {'empty' if empty else 'not an image OpenCV reads, or damaged'}"


def check_readable(path: Path, what: str) -> None:
    """Raise :class:`SourceError` naming the cause when ``path`` cannot be read (permission)
    or is empty."""
    try:
        with path.open("rb") as f:
            empty = not f.read(1)
    except OSError as exc:
        raise SourceError(f"cannot read the {what} {path}: {cause(exc)}") from None
    if empty:
        raise SourceError(f"the {what} {path} is empty (0 bytes)")


def to_uint8_bgr_or_grey(image: np.ndarray) -> np.ndarray | None:
    """An image as read with ``IMREAD_UNCHANGED`` as BGR or grey ``uint8``: 16 bits keep their
    high byte (the same scene at 8 and 16 bits gives the same frame; no stretch by the frame's
    own maximum), floats are taken as 0..1; alpha is dropped. ``None`` for a shape that is no
    image (no pixels, 2 channels)."""
    if image.size == 0:
        return None
    if image.dtype == np.uint16:
        image = (image >> 8).astype(np.uint8)
    elif image.dtype == np.int16:
        image = (np.clip(image, 0, None) >> 7).astype(np.uint8)
    elif image.dtype in (np.float32, np.float64):
        image = np.clip(np.nan_to_num(image, nan=0.0) * 255.0, 0, 255).astype(np.uint8)
    elif image.dtype != np.uint8:
        image = cv2.convertScaleAbs(image)
    if image.ndim == 3:
        channels = image.shape[2]
        if channels == 1:
            image = image[:, :, 0]
        elif channels == 4:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
        elif channels != 3:
            return None
    return np.ascontiguousarray(image)


class CameraSource(Source):
    """A live camera (``cam:N``) with latest-frame semantics: a capture thread keeps only the
    newest frame, so a slow consumer never builds a backlog."""

    live = True

    def __init__(self, device: int | str, open_timeout_s: float = 5.0) -> None:
        self.device = device
        self.name = f"cam:{device}"
        self._cap = cv2.VideoCapture(device)
        if not self._cap.isOpened():
            self._cap.release()
            if isinstance(device, str) and "://" in device:
                raise SourceError(f"cannot open the stream {device}: nothing answers there, or "
                                  "not in a format FFmpeg reads")
            raise SourceError(f"cannot open camera {device}"
                              + (": give cam:N with N the camera's number (0 is the first)"
                                 if not str(device).isdigit() else ""))
        fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps if fps > 0 else None
        self.latest = LatestFrame()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"capture-{device}", daemon=True)
        self._thread.start()
        self.open_timeout_s = open_timeout_s

    def _run(self) -> None:
        index = 0
        try:
            while not self._stop.is_set():
                ok, image = self._cap.read()
                if not ok:
                    break
                self.latest.put(Frame(image, time.monotonic(), index))
                index += 1
        finally:
            self.latest.close()

    def frames(self) -> Iterator[Frame]:
        while True:
            frame = self.latest.get(timeout_s=self.open_timeout_s)
            if frame is None:
                return
            yield frame

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._cap.release()


def open_source(spec: str, **kwargs: object) -> Source:
    """Open a source from a command-line string: a video file, an image folder, ``cam:N``, a
    stream URL (``rtsp://``, ``udp://``, ``http://``, ...), a ROS
    bag / MCAP file or a Foxglove MCAP recording such as ``looming run --record`` writes
    (``topic=`` keyword; a bag's ``imu_topic=`` gives its frames their attitude), or ``synthetic`` (a textured object coming at the camera, made in
    code). ``fps=`` sets an image folder's frame rate (default 30); it is refused for the others,
    which carry their own times."""
    try:
        return _open(spec, **kwargs)
    except OSError as exc:  # a stat on the way (a folder on the path that cannot be entered)
        raise SourceError(f"cannot open {spec}: {cause(exc)}") from None


def _open(spec: str, **kwargs: object) -> Source:
    if not spec.strip():  # Path("") is the current folder
        raise SourceError("the source is empty (''): give a video file, an image folder, cam:N "
                          "or a bag")
    path = Path(spec)
    fps = kwargs.get("fps")
    imu_topic = kwargs.get("imu_topic")
    is_bag = path.suffix.lower() in (".bag", ".mcap", ".db3") or (path.is_dir()
                                                                  and _is_ros2_bag_dir(path))
    if imu_topic is not None and not is_bag:
        raise SourceError(f"--imu-topic names a topic of a ROS bag; {spec} is not one")
    if fps is not None and not (path.is_dir() and not _is_ros2_bag_dir(path)):
        raise SourceError(f"--fps sets the frame rate of an image folder; {spec} is not one "
                          "(a video, camera or bag carries its own times)")
    if spec == "synthetic" or spec.startswith("synthetic:"):
        from looming.sources.synthetic import ApproachScene, SyntheticSource

        return SyntheticSource(ApproachScene(width=640, height=360, focal_px=320.0, z0_m=5.0,
                                             n_frames=60))
    if spec.startswith("cam:"):
        dev = spec[4:]
        return CameraSource(int(dev) if dev.isdigit() else dev)
    if re.match(r"^(rtsp|rtsps|rtmp|http|https|udp|tcp|srt)://", spec):
        return CameraSource(spec)  # a network stream (a drone's video), read by FFmpeg, live
    if path.is_dir() and not _is_ros2_bag_dir(path):
        return ImageFolderSource(path, fps=float(fps) if fps is not None else 30.0)  # type: ignore[arg-type]
    if path.suffix.lower() == ".mcap" and path.is_file():
        from looming.sources.mcap import ROS_PROFILES, McapImageSource, mcap_profile

        profile = mcap_profile(path)  # None: no mcap reader; the bag source says what it reads
        if profile is not None and profile not in ROS_PROFILES:
            if imu_topic is not None:
                raise SourceError(f"--imu-topic reads a ROS bag's sensor_msgs/Imu; {spec} is a "
                                  f"{profile} MCAP recording")
            return McapImageSource(path, topic=kwargs.get("topic"))  # type: ignore[arg-type]
    if is_bag:
        from looming.sources.bag import BagSource  # optional: rosbags

        return BagSource(path, topic=kwargs.get("topic"),  # type: ignore[arg-type]
                         imu_topic=imu_topic)  # type: ignore[arg-type]
    if not path.exists():
        raise SourceError(f"source not found: {spec} (give a video file, an image folder or cam:N)")
    return VideoFileSource(path)


def _is_ros2_bag_dir(path: Path) -> bool:
    try:
        return (path / "metadata.yaml").exists()
    except OSError:  # a folder that cannot be read: ImageFolderSource names the cause
        return False
