"""The contact clock: a per-frame risk that grows as a predicted contact nears.

The centre-sector threat says how fast the way ahead is approaching *in this frame*. Two things
make it a poor per-frame measure of how close the obstacle is:

* when the obstacle is close its image is large, blurred and often textureless (a car panel, a
  person's trousers); nothing is tracked, so there is no measurement and the threat is 0 exactly
  where the danger is highest;
* one frame's expansion is noisy: the estimate flips between "approaching" and "no estimate"
  from frame to frame.

The clock remembers. Every approaching obstacle in the centre sector with time to contact
``ttc_s``, measured at ``t``, predicts contact at ``t + ttc_s``. The clock's contact time is the
median of the predictions made in the last ``risk.window_s``; with no new prediction it keeps the
last one and keeps running (so the risk keeps rising through frames without measurements). Its
risk is::

    risk = tau / (tau + max(0, t_contact - t))       tau = decision.ttc_threat_s

0 with no prediction, 0.5 when contact is ``tau`` away, 1 at and after the predicted contact.
The clock forgets the prediction when the centre sector shows trackable texture
(``risk.min_points`` tracked points) and no approach has been measured there for
``risk.memory_s``: the way ahead is visible and not approaching.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from looming.config import Config
from looming.types import FrameResult


class ContactClock:
    """Contact-clock risk in [0, 1] from the pipeline's results, frame by frame.

    Args:
        config: uses ``risk.*``, ``decision.centre_width`` and ``decision.ttc_threat_s``.

    Call :meth:`update` once per :class:`~looming.types.FrameResult` in time order;
    :meth:`reset` at a cut.
    """

    def __init__(self, config: Config | None = None) -> None:
        cfg = config or Config()
        self.risk_cfg = cfg.risk
        self.centre_width = cfg.decision.centre_width
        self.tau_s = cfg.decision.ttc_threat_s
        self.reset()

    def reset(self) -> None:
        """Forget every prediction."""
        self._preds: deque[tuple[float, float]] = deque()  # (measured at, contact at), s
        self.contact_s: float | None = None  # the clock's predicted contact time, s
        self._last_approach_s = -math.inf

    def update(self, result: FrameResult, width_px: int) -> float:
        """The risk at ``result.t_s`` after taking in its centre-sector obstacles.

        Args:
            result: the pipeline's result for this frame.
            width_px: the frame width, px.
        """
        c = self.risk_cfg
        t = result.t_s
        c0 = width_px * (1.0 - self.centre_width) / 2.0
        c1 = width_px - c0
        for ob in result.obstacles:
            x, _, w, _ = ob.bbox_px
            overlap = max(0.0, min(x + w, c1) - max(x, c0)) / max(1.0, min(float(w), c1 - c0))
            if overlap >= c.centre_fraction and ob.approaching and math.isfinite(ob.ttc_s):
                self._preds.append((t, t + ob.ttc_s))
                self._last_approach_s = t
        while self._preds and self._preds[0][0] <= t - c.window_s:
            self._preds.popleft()
        if self._preds:
            self.contact_s = float(np.median([p[1] for p in self._preds]))
        if self.contact_s is not None and t - self._last_approach_s >= c.memory_s:
            pts = result.points
            n_centre = int(np.count_nonzero((pts[:, 0] >= c0) & (pts[:, 0] < c1))) if len(pts) else 0
            if n_centre >= c.min_points:
                self.reset()
        if self.contact_s is None:
            return 0.0
        return self.tau_s / (self.tau_s + max(0.0, self.contact_s - t))
