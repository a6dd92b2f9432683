"""The one flight loop (source -> pipeline -> controller -> fail-safe -> clamp -> vehicle) and its
clocks; see :mod:`looming.flight.loop`."""

from looming.flight.clock import SimClock, WallClock
from looming.flight.loop import FlightLoop, FrameEvent, JsonlObserver, Observer, SimulatedSource

__all__ = ["FlightLoop", "FrameEvent", "JsonlObserver", "Observer", "SimClock", "SimulatedSource",
           "WallClock"]
