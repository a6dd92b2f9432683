"""The attitudes a vehicle reports (its telemetry, or a bag's IMU topic), kept for the frames'
times: :class:`AttitudeHistory`, and :func:`flu_from_quaternion` for a ROS orientation (REP 103).

A frame is taken between two telemetry samples; the attitude at its time is interpolated
between them (the yaw the short way round), and a frame with no sample within
:data:`MAX_GAP_S` of it, or in a hole of the stream, gets none: the pipeline then takes the
camera's rotation from the image.
"""

from __future__ import annotations

import bisect
import math
import threading

from looming.types import Attitude

#: an attitude is given for a time with a sample at most this far from it, s.
MAX_GAP_S = 0.1
#: samples kept (a few seconds at the usual 20-100 Hz).
SAMPLES = 256


class AttitudeHistory:
    """Attitude samples (FLU radians) on one clock, added from a telemetry thread and read
    from the flight loop's.

    Args:
        max_gap_s: an attitude is given only with a sample at most this far from the time.
        samples: keep this many (the newest); ``None``: all (a bag's topic, read whole).
    """

    def __init__(self, max_gap_s: float = MAX_GAP_S, samples: int | None = SAMPLES) -> None:
        self.max_gap_s = max_gap_s
        self.samples = samples
        self._t: list[float] = []
        self._v: list[tuple[float, float, float]] = []
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._t)

    def times(self) -> list[float]:
        with self._lock:
            return list(self._t)

    def add(self, t_s: float, yaw_rad: float, pitch_rad: float, roll_rad: float) -> bool:
        """Keep the attitude at ``t_s``; ``False`` (not kept) for a non-finite value, a sample
        older than the newest, or one repeated. A time more than a second before the newest
        is a clock that started again (a reboot, a bag played again): the history starts over."""
        if not all(math.isfinite(v) for v in (t_s, yaw_rad, pitch_rad, roll_rad)):
            return False
        with self._lock:
            last = self._t[-1] if self._t else -math.inf
            if t_s < last - 1.0:
                self._t, self._v = [], []
            elif t_s <= last:
                return False
            self._t.append(t_s)
            self._v.append((yaw_rad, pitch_rad, roll_rad))
            if self.samples is not None and len(self._t) > 2 * self.samples:
                del self._t[:-self.samples], self._v[:-self.samples]  # amortised
        return True

    def at(self, t_s: float) -> Attitude | None:
        """The attitude at ``t_s``, interpolated between the samples around it; ``None`` with
        no sample within ``max_gap_s`` of it or with a hole of more than twice that around it."""
        gap = self.max_gap_s
        with self._lock:
            times, n = self._t, len(self._t)
            if n == 0 or t_s > times[-1] + gap or t_s < times[0] - gap:
                return None
            after = bisect.bisect_left(times, t_s)
            if after in (0, n):
                yaw, pitch, roll = self._v[0 if after == 0 else -1]
            else:
                ta, tb = times[after - 1], times[after]
                if tb - ta > 2.0 * gap:
                    return None  # a hole in the stream around it
                a, b = self._v[after - 1], self._v[after]
                w = (t_s - ta) / (tb - ta)
                yaw = a[0] + w * math.remainder(b[0] - a[0], 2.0 * math.pi)
                pitch, roll = a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2])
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
