"""The contact clock of the decision (``decision.trigger = "clock"``).

Each approaching obstacle on the course (the course stage's ``on_course``, the window ahead
included) with time to contact ``ttc_s``, measured at ``t``, predicts contact at ``t + ttc_s``;
the window ahead measured and not growing predicts none (the way ahead is seen clear: contact at
infinity). The predicted contact is the median of the predictions of the last ``window_s``,
once they come from at least :data:`MIN_FRAMES` frames (one frame's glitch, as at the start of
a flight, makes no contact);
with no prediction at all (nothing measured: a cut, a frame-filling blur, a camera at rest in
front of what it approached) the last one stands and the clock runs on. The risk is::

    risk = tau / (tau + max(0, t_contact - t))        tau = decision.ttc_threat_s

0 with no prediction (or contact at infinity), 0.5 when contact is ``tau`` away, 1 at and after
it; the controller compares it with ``on_threshold`` and ``off_threshold``.

One frame's expansion is noisy (a template's best scale jumps between neighbours, a pass-by's
box crosses the FOE for a frame); the median over a short window is not, and the memory keeps
the alarm through the frames where a close obstacle can no longer be measured.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from looming.types import Obstacle

#: frames with predictions needed in the window before they make a contact time.
MIN_FRAMES = 3


class ContactWatch:
    """The predicted contact time from the obstacles on the course, frame by frame.

    Args:
        window_s: the prediction is the median of those made in the last ``window_s``.
    """

    def __init__(self, window_s: float) -> None:
        self.window_s = window_s
        self.reset()

    def reset(self) -> None:
        """Forget every prediction."""
        self._preds: deque[tuple[float, float]] = deque()  # (measured at, contact at), s
        #: the predicted contact time, s (``inf``: seen clear), or ``None`` before any.
        self.contact_s: float | None = None

    def update(self, t_s: float, obstacles: Sequence[Obstacle]) -> float | None:
        """Take in this frame's obstacles; the predicted contact time, s (or ``None``)."""
        for ob in obstacles:
            if not ob.on_course:
                continue
            if ob.approaching and math.isfinite(ob.ttc_s) and ob.ttc_s > 0:
                self._preds.append((t_s, t_s + ob.ttc_s))
            elif ob.kind == "ahead" and math.isfinite(ob.scale):
                self._preds.append((t_s, math.inf))
        while self._preds and self._preds[0][0] <= t_s - self.window_s - 1e-9:
            self._preds.popleft()
        if len({p[0] for p in self._preds}) >= MIN_FRAMES:
            self.contact_s = float(np.median([p[1] for p in self._preds]))
        return self.contact_s

    def risk(self, t_s: float, tau_s: float) -> float:
        """``tau / (tau + time to the predicted contact)`` in [0, 1] (module doc)."""
        if self.contact_s is None or not math.isfinite(self.contact_s):
            return 0.0
        return tau_s / (tau_s + max(0.0, self.contact_s - t_s))
