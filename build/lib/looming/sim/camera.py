"""The camera model between the renderer and the pipeline: latency (frames delivered late),
sensor noise, exposure changes (a random walk, or an auto-exposure that steps), motion blur and
the vibration of its mount; and :class:`SimCamera`, the simulator's camera as a frame source in
simulated time.

Defaults (``[camera]``) are like the AR.Drone 2.0 front camera as streamed to the thesis's laptop:
640x360, about 15 fps, about 90 degrees.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterator

import numpy as np

from looming.errors import LoomingError
from looming.sim.faults import Faults
from looming.sim.scenario import CameraSpec
from looming.sources.base import Frame, Source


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
        self._noise: np.ndarray | None = None  # (K, H + M, W, 3) int16 bank, drawn from rng
        self._ae_target: float | None = None  # mean grey the auto-exposure holds
        self._ae_ev = 0.0  # its current correction, EV (stops)
        self._frames = 0
        # vibration: per axis (yaw, pitch, roll) a frequency near vibration_hz and a phase
        # (drawn only when on: the other streams stay as they were)
        on = spec.vibration_deg > 0
        self._vib_hz = spec.vibration_hz * (rng.uniform(0.85, 1.15, 3) if on else np.ones(3))
        self._vib_phase = rng.uniform(0, 2 * math.pi, 3) if on else np.zeros(3)

    #: auto-exposure: correct when the metered mean is this many EV off the target ...
    AE_DEADBAND_EV = 0.25
    #: ... then step by ``auto_exposure_ev`` once every this many frames
    AE_EVERY_FRAMES = 3

    def shaken(self, pose: tuple[float, ...], t_s: float) -> tuple[float, ...]:
        """``(x, y, z, yaw, pitch, roll)`` with the mount's vibration at ``t_s`` added: a
        sinusoid of ``vibration_deg`` on pitch and roll (half of it on yaw), each axis at its
        own frequency within 15 % of ``vibration_hz``."""
        a = math.radians(self.spec.vibration_deg)
        if a <= 0:
            return pose
        d = [a * w * math.sin(2 * math.pi * f * t_s + p)
             for w, f, p in zip((0.5, 1.0, 1.0), self._vib_hz, self._vib_phase, strict=True)]
        x, y, z, yaw, pitch, roll = pose
        return (x, y, z, yaw + d[0], pitch + d[1], roll + d[2])

    NOISE_BANK = 6  # noise fields drawn per run; each frame takes one at a random row offset
    NOISE_MARGIN = 64  # rows

    def _noise_for(self, shape: tuple[int, ...]) -> np.ndarray:
        h = shape[0]
        if self._noise is None or self._noise.shape[2:] != tuple(shape[1:]) or \
                self._noise.shape[1] < h + self.NOISE_MARGIN:
            bank = self.rng.standard_normal(
                (self.NOISE_BANK, h + self.NOISE_MARGIN, *shape[1:]), dtype=np.float32)
            self._noise = np.round(bank * self.spec.noise_std).astype(np.int16)
        k = int(self.rng.integers(0, self.NOISE_BANK))
        off = int(self.rng.integers(0, self.NOISE_MARGIN))
        return self._noise[k, off : off + h]

    @property
    def blur_samples(self) -> int:
        """Renders averaged per frame (1 = no motion blur)."""
        return 1 if self.spec.motion_blur <= 0 else self.spec.blur_samples

    def exposure_offsets_s(self) -> list[float]:
        """Times before the frame time at which the blur renders are taken, s."""
        n = self.blur_samples
        if n == 1:
            return [0.0]
        span = self.spec.motion_blur / self.spec.fps
        return [span * i / (n - 1) for i in range(n)]

    def _auto_exposure(self, img: np.ndarray) -> float:
        """The correction in EV for this frame: the camera meters the mean of the scene (before
        its correction), holds the first frame's as its target, and when the corrected mean is
        off by more than :attr:`AE_DEADBAND_EV` steps by ``auto_exposure_ev`` toward it, at
        most once per :attr:`AE_EVERY_FRAMES` frames: the jumps of brightness real cameras
        make when a dark car or the sky fills the view."""
        metered = float(img[::8, ::8].mean()) + 1e-3
        if self._ae_target is None:
            self._ae_target = metered
        if self._frames % self.AE_EVERY_FRAMES == 0:
            off = math.log2(metered / self._ae_target) + self._ae_ev
            if abs(off) > self.AE_DEADBAND_EV:
                self._ae_ev -= math.copysign(self.spec.auto_exposure_ev, off)
        return self._ae_ev

    def capture(self, images: list[np.ndarray], t_s: float) -> tuple[np.ndarray, float] | None:
        s = self.spec
        if len(images) == 1 and s.exposure_std <= 0 and s.auto_exposure_ev <= 0:
            img16 = images[0].astype(np.int16)
        else:
            img = images[0].astype(np.float32) if len(images) == 1 else np.mean(
                np.stack(images).astype(np.float32), axis=0)
            if s.exposure_std > 0:  # mean-reverting random walk of the log gain
                self._log_gain = (0.9 * self._log_gain
                                  + s.exposure_std * float(self.rng.standard_normal()))
                img *= math.exp(self._log_gain)
            if s.auto_exposure_ev > 0:
                img *= 2.0 ** self._auto_exposure(img)
            img16 = np.clip(img + 0.5, 0, 255).astype(np.int16)
        if s.noise_std > 0:
            img16 += self._noise_for(img16.shape)
        out = np.clip(img16, 0, 255).astype(np.uint8)
        self._frames += 1
        self._queue.append((out, t_s))
        if len(self._queue) <= self._delay:
            return None
        return self._queue.popleft()


class SimCamera(Source):
    """The simulator's camera as a :class:`~looming.sources.base.Source` in simulated time
    (:class:`~looming.flight.loop.SimulatedSource`): at every camera period it renders the
    vehicle's pose (blur renders along its recent path), passes the renders through the
    :class:`CameraModel` and the run's frame faults, and delivers the newest frame due.

    Args:
        model: the camera model (latency, noise, exposure, blur).
        render: ``render(pose, t_s) -> BGR image`` of the pose ``(x, y, z, yaw, pitch, roll)``
            at ``t_s`` (moving obstacles move with time).
        pose_at: ``pose_at(t_s) -> (x, y, z, yaw, pitch, roll)`` of the vehicle.
        steps_per_frame: physics steps per camera period.
        step_s: one physics step, s.
        faults: the run's faults (``drop``, ``latency``, ``frozen``, ``black``, ``white``,
            ``exposure``).
    """

    live = True

    def __init__(self, model: CameraModel, render: Callable[..., np.ndarray],
                 pose_at: Callable[[float], tuple[float, ...]], steps_per_frame: int,
                 step_s: float, faults: Faults | None = None, name: str = "sim") -> None:
        self.model, self.render, self.pose_at = model, render, pose_at
        self.steps_per_frame, self.step_s = steps_per_frame, step_s
        self.faults = faults
        self.name = f"sim:{name}"
        self.fps = model.spec.fps
        self.captures = 0      # camera periods
        self.delivered = 0     # frames handed to the loop
        self.dropped = 0       # lost to a fault, or overtaken while late
        self._last_step = -1
        self._index = 0
        self._pending: list[tuple[float, Frame]] = []  # (delivery time, frame), in order
        self._last_good: np.ndarray | None = None
        self._last_index = -1

    def frames(self) -> Iterator[Frame]:
        raise LoomingError("the simulator's camera delivers frames in simulated time: fly it "
                           "with looming.flight.FlightLoop on a SimClock (looming.sim.runner)")

    def _capture(self, t_s: float) -> None:
        images = [self.render(self.model.shaken(self.pose_at(t_s - dt), t_s - dt), t_s - dt)
                  for dt in self.model.exposure_offsets_s()]
        self.captures += 1
        delivered = self.model.capture(images, t_s)
        if delivered is None:
            return
        image, t_cap = delivered
        index, self._index = self._index, self._index + 1
        f = self.faults
        if f is not None:
            if f.active("drop", t_s):
                self.dropped += 1
                return
            if f.active("frozen", t_s) and self._last_good is not None:
                image = self._last_good
            else:
                self._last_good = image
            if f.active("black", t_s):
                image = np.zeros_like(image)
            elif f.active("white", t_s):
                image = np.full_like(image, 255)
            exposure = f.active("exposure", t_s)
            if exposure is not None:
                image = np.clip(image.astype(np.float32) * exposure.gain + 0.5, 0,
                                255).astype(np.uint8)
            late = f.active("latency", t_s)
            delay = late.latency_s if late is not None else 0.0
        else:
            delay = 0.0
        self._pending.append((t_s + delay, Frame(image, t_cap, index)))

    def poll(self, t_s: float) -> Frame | None:
        step = int(round(t_s / self.step_s))
        if step % self.steps_per_frame == 0 and step != self._last_step:
            self._last_step = step
            self._capture(t_s)
        due = [f for d, f in self._pending if d <= t_s + 1e-9]
        if not due:
            return None
        self._pending = [p for p in self._pending if p[0] > t_s + 1e-9]
        newest = max(due, key=lambda f: f.index)
        if newest.index <= self._last_index:  # overtaken by a newer frame already delivered
            self.dropped += len(due)
            return None
        self.dropped += len(due) - 1  # latest frame only
        self._last_index = newest.index
        self.delivered += 1
        return newest
