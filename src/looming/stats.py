"""Percentiles of a long stream in constant memory (stage timings over a live flight)."""

from __future__ import annotations

import math

import numpy as np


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
