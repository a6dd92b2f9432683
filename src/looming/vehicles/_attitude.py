"""The attitudes a vehicle reports, kept for the frames' times: :class:`AttitudeHistory`, and
:func:`flu_from_quaternion` for a ROS orientation (REP 103).

A frame is taken between two telemetry samples; the attitude at its time is interpolated
between them (the yaw the short way round), and a frame with no sample within
:data:`MAX_GAP_S` of it, or in a hole of the stream, gets none: the pipeline then takes the
camera's rotation from the image.
"""

from __future__ import annotations

import math
import threading
from collections import deque

from looming.types import Attitude

#: an attitude is given for a time with a sample at most this far from it, s.
MAX_GAP_S = 0.1
#: samples kept (a few seconds at the usual 20-100 Hz).
SAMPLES = 256


class AttitudeHistory:
    """Attitude samples (FLU radians) on one clock, added from a telemetry thread and read
    from the flight loop's."""

    def __init__(self, max_gap_s: float = MAX_GAP_S, samples: int = SAMPLES) -> None:
        self.max_gap_s = max_gap_s
        self._samples: deque[tuple[float, float, float, float]] = deque(maxlen=samples)
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._samples)

    def times(self) -> list[float]:
        with self._lock:
            return [s[0] for s in self._samples]

    def add(self, t_s: float, yaw_rad: float, pitch_rad: float, roll_rad: float) -> bool:
        """Keep the attitude at ``t_s``; ``False`` (not kept) for a non-finite value, a sample
        older than the newest, or one repeated. A time more than a second before the newest
        is a clock that started again (a reboot, a bag played again): the history starts over."""
        if not all(math.isfinite(v) for v in (t_s, yaw_rad, pitch_rad, roll_rad)):
            return False
        with self._lock:
            last = self._samples[-1][0] if self._samples else -math.inf
            if t_s < last - 1.0:
                self._samples.clear()
            elif t_s <= last:
                return False
            self._samples.append((t_s, yaw_rad, pitch_rad, roll_rad))
        return True

    def at(self, t_s: float) -> Attitude | None:
        """The attitude at ``t_s``, interpolated between the samples around it; ``None`` with
        no sample within ``max_gap_s`` of it or with a hole of more than twice that around it."""
        with self._lock:
            samples = list(self._samples)
        gap = self.max_gap_s
        if not samples or t_s > samples[-1][0] + gap or t_s < samples[0][0] - gap:
            return None
        after = next((i for i, s in enumerate(samples) if s[0] >= t_s), len(samples))
        if after in (0, len(samples)):
            _, yaw, pitch, roll = samples[0 if after == 0 else -1]
        else:
            a, b = samples[after - 1], samples[after]
            if b[0] - a[0] > 2.0 * gap:
                return None  # a hole in the stream around it
            w = (t_s - a[0]) / (b[0] - a[0])
            yaw = a[1] + w * math.remainder(b[1] - a[1], 2.0 * math.pi)
            pitch, roll = a[2] + w * (b[2] - a[2]), a[3] + w * (b[3] - a[3])
        return Attitude(yaw_rad=math.remainder(yaw, 2.0 * math.pi), pitch_rad=pitch,
                        roll_rad=roll)


def flu_from_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """``(yaw, pitch, roll)`` of :class:`~looming.types.Attitude` (yaw to the left, nose up,
    left side up) from the orientation of a FLU body in an ENU world (REP 103, as a
    ``sensor_msgs/Imu`` gives it): the Z-Y-X angles, with the pitch's sign turned (a rotation
    about the body's left axis is nose down)."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError("the orientation is not a rotation (a zero quaternion)")
    x, y, z, w = x / n, y / n, z / n, w / n
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    nose_down = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return yaw, -nose_down, roll
