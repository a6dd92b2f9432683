"""The flight loop's clocks: wall time on a real drone, simulated time in the simulator.

Both give ``now()`` in seconds (monotonic). :class:`WallClock` is real time: the loop runs its
frame and command threads. :class:`SimClock` only moves when :meth:`SimClock.step` is called; each
step calls the simulation (physics, collisions) once, so a flight on it is single-threaded and the
same seed gives the same flight.
"""

from __future__ import annotations

import time
from collections.abc import Callable


class WallClock:
    """Real (monotonic) time."""

    realtime = True

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, dt_s: float) -> None:
        time.sleep(max(0.0, dt_s))


class SimClock:
    """Simulated time in whole steps at ``rate_hz`` (``t = steps / rate_hz``: no drift, and the
    same float for the same step every time).

    Args:
        rate_hz: steps per second (the simulator's physics rate).
        on_step: called after each step with the new time (the simulation advances there).
    """

    realtime = False

    def __init__(self, rate_hz: float, on_step: Callable[[float], None] | None = None) -> None:
        if not rate_hz > 0:
            raise ValueError(f"SimClock.rate_hz must be > 0, got {rate_hz!r}")
        self.rate_hz = rate_hz
        self.step_s = 1.0 / rate_hz
        self.on_step = on_step
        self.steps = 0

    def now(self) -> float:
        return self.steps / self.rate_hz

    def step(self) -> float:
        """Advance one step; returns the new time."""
        self.steps += 1
        t = self.now()
        if self.on_step is not None:
            self.on_step(t)
        return t

    def sleep(self, dt_s: float) -> None:
        """Advance by whole steps until ``dt_s`` has passed (at least one step)."""
        end = self.now() + dt_s - 1e-9
        self.step()
        while self.now() < end:
            self.step()
