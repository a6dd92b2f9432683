"""Faults injected into a simulated flight (a scenario's ``[[faults]]`` tables).

Each fault has a ``kind``, a start time ``start_s`` and either a ``duration_s`` (it lasts that
long; without one it lasts to the end of the flight) or a ``rate`` (the fraction of frames, or of
physics steps for ``link``, it hits inside its window, drawn from the run's seed), or both:

======================  =========================================================================
``drop``                the camera's frame is lost (never delivered)
``latency``             frames are delivered ``latency_s`` late (a Wi-Fi or driver stall)
``frozen``              the camera repeats the last frame from before the fault (new stamps,
                        same pixels)
``black`` / ``white``   the frame is all 0 / all 255 (a decoder or exposure failure)
``exposure``            the frame's brightness is multiplied by ``gain`` (an auto-exposure jump)
``pipeline``            the perception pipeline raises on the frame
``link``                the vehicle link is lost: the vehicle reports it, and receives nothing
======================  =========================================================================

Frames go through the flight loop and its fail-safe exactly as on a real drone
(:mod:`looming.flight.loop`), so these faults test the fail-safe in closed loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from looming.bounds import param

FAULT_KINDS = ("drop", "latency", "frozen", "black", "white", "exposure", "pipeline", "link")


class InjectedFault(RuntimeError):
    """The exception a ``pipeline`` fault raises inside the pipeline."""


@dataclass(frozen=True)
class FaultSpec:
    """One fault (``[[faults]]``): active from ``start_s`` for ``duration_s`` (``0``: to the end),
    hitting a fraction ``rate`` of the frames (or physics steps) in that window."""

    kind: str = param("drop", "what fails", choices=FAULT_KINDS)
    start_s: float = param(0.0, "when it starts, into the flight", unit="s", lo=0.0, hi=3600.0)
    duration_s: float = param(0.0, "how long it lasts (0 = to the end of the flight)", unit="s",
                              lo=0.0, hi=3600.0)
    rate: float = param(1.0, "the fraction of frames (link: physics steps) it hits in its window",
                        lo=0.001, hi=1.0)
    latency_s: float = param(0.5, "latency: how late the frames arrive", unit="s", lo=0.001,
                             hi=10.0)
    gain: float = param(3.0, "exposure: the brightness factor", lo=0.05, hi=20.0)

    def window(self, t_s: float) -> bool:
        """``t_s`` lies in the fault's window."""
        return t_s >= self.start_s - 1e-9 and (
            self.duration_s <= 0 or t_s < self.start_s + self.duration_s - 1e-9)


class Faults:
    """The faults of one run, asked at each frame or step. Deterministic: draws come from ``rng``
    in the order of the questions, and the loop asks them in simulated-time order."""

    def __init__(self, specs: tuple[FaultSpec, ...], rng: np.random.Generator) -> None:
        self.specs = specs
        self.rng = rng
        self.hits: dict[str, int] = {}

    def active(self, kind: str, t_s: float) -> FaultSpec | None:
        """The first fault of ``kind`` hitting at ``t_s``, or ``None``."""
        for f in self.specs:
            if f.kind == kind and f.window(t_s) and (
                    f.rate >= 1.0 or float(self.rng.random()) < f.rate):
                self.hits[kind] = self.hits.get(kind, 0) + 1
                return f
        return None

    def has(self, kind: str) -> bool:
        return any(f.kind == kind for f in self.specs)

    def first_start_s(self) -> float | None:
        """When the first fault starts, s (``None``: no faults)."""
        return min((f.start_s for f in self.specs), default=None)
