"""Percentiles of a long stream in constant memory (stage timings over a live flight), and the
counts and timings of a run (``summary.json``)."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from looming.types import Command, FrameResult


class StreamingPercentiles:
    """Counts of values in log-spaced bins: any number of values in a fixed ``(n_bins,)``
    array, percentiles within ``rel_error`` of the exact ones.

    Args:
        lo, hi: the range resolved, in the values' unit (below ``lo`` counts as ``lo``, above
            ``hi`` as ``hi``).
        rel_error: relative width of a bin (0.005: percentiles within 0.5%).
    """

    def __init__(self, lo: float = 1e-3, hi: float = 1e5, rel_error: float = 0.005) -> None:
        self.lo, self.hi = lo, hi
        self._log_step = math.log1p(rel_error)
        self._log_lo = math.log(lo)
        n = int(math.ceil((math.log(hi) - self._log_lo) / self._log_step)) + 1
        self.counts = np.zeros(n, np.int64)
        self.n = 0
        self.min = math.inf
        self.max = -math.inf

    def add(self, value: float) -> None:
        v = min(max(float(value), self.lo), self.hi)
        self.counts[int((math.log(v) - self._log_lo) / self._log_step)] += 1
        self.n += 1
        self.min = min(self.min, float(value))
        self.max = max(self.max, float(value))

    def __len__(self) -> int:
        return self.n

    def percentile(self, q: float) -> float:
        """The ``q``-th percentile (0-100); ``nan`` when empty. The extremes are exact."""
        if self.n == 0:
            return float("nan")
        if q <= 0:
            return self.min
        if q >= 100:
            return self.max
        rank = q / 100.0 * (self.n - 1)
        i = int(np.searchsorted(np.cumsum(self.counts), math.floor(rank) + 1))
        centre = math.exp(self._log_lo + (i + 0.5) * self._log_step)
        return min(max(centre, self.min), self.max)


def percentile(values: list[float] | StreamingPercentiles, q: float) -> float:
    if isinstance(values, StreamingPercentiles):
        return values.percentile(q)
    return float(np.percentile(values, q)) if len(values) else float("nan")


@dataclass
class RunStats:
    """Counts and timings gathered over a run (``summary.json``)."""

    source: str = ""
    mode: str = ""
    frames: int = 0
    processed: int = 0
    skipped: int = 0
    resets: int = 0
    commands: Counter[str] = field(default_factory=Counter)
    #: per stage, in constant memory (a live run can last hours): percentiles within 0.5%
    timings: dict[str, StreamingPercentiles] = field(default_factory=dict)
    wall_s: float = 0.0
    first_approaching: dict[str, Any] | None = None
    first_avoid: dict[str, Any] | None = None
    #: why frames were skipped (``frames of 1x1 px, ...``), or ``""``
    skip_reason: str = ""

    def add(self, result: FrameResult) -> None:
        self.processed += 1
        self.resets += int(result.reset and self.processed > 1)
        self.commands[result.control.command.value] += 1
        for k, v in result.timings_ms.items():
            if k not in self.timings:
                self.timings[k] = StreamingPercentiles()
            self.timings[k].add(v)
        if self.first_approaching is None:
            app = [o for o in result.obstacles if o.approaching]
            if app:
                best = min(app, key=lambda o: o.ttc_s)
                self.first_approaching = {"frame": result.frame, "t_s": round(result.t_s, 3),
                                          "ttc_s": round(best.ttc_s, 3) if math.isfinite(best.ttc_s) else None,
                                          "scale": round(best.scale, 3),
                                          "centre": [round(c, 1) for c in best.centre_px]}
        if self.first_avoid is None and result.control.command is not Command.FORWARD:
            self.first_avoid = {"frame": result.frame, "t_s": round(result.t_s, 3),
                                "command": result.control.command.value,
                                "threat": result.threat.as_dict()}

    def to_json(self) -> dict[str, Any]:
        total = self.timings.get("total", StreamingPercentiles())
        return {
            "source": self.source,
            "mode": self.mode,
            "frames": self.frames,
            "processed": self.processed,
            "skipped_frames": self.skipped,
            "resets": self.resets,
            "commands": dict(self.commands),
            "timings_ms": {k: {"median": round(percentile(v, 50), 3), "p99": round(percentile(v, 99), 3)}
                           for k, v in self.timings.items()},
            "fps": round(1000.0 / percentile(total, 50), 1) if total else None,
            "wall_s": round(self.wall_s, 3),
            "first_approaching": self.first_approaching,
            "first_avoid": self.first_avoid,
        }
