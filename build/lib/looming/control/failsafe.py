"""Never fly blind: the fail-safe between perception and a vehicle.

:class:`FailSafe` turns the controller's output into what may be sent. Hover (zero velocity) at
once when the newest frame is older than ``stale_after_s``, when the pipeline raised, or when the
vehicle link is lost; land when that has lasted ``land_after_s``. Once landing, it stays landing.
A forward command is only ever passed through with fresh, working perception and a live link.
"""

from __future__ import annotations

import enum
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

from looming.types import Command, ControlOutput, Velocity

log = logging.getLogger(__name__)


class Health(str, enum.Enum):
    OK = "ok"
    STALE = "stale"            # no fresh frame for stale_after_s
    PERCEPTION_ERROR = "perception-error"
    LINK_LOST = "link-lost"
    LANDING = "landing"


@dataclass(frozen=True)
class SafeOutput:
    """What to send, and why."""

    control: ControlOutput
    health: Health
    reason: str = ""


class FailSafe:
    """Fail-safe state machine. Feed it events, then ask :meth:`output` what to send.

    Args:
        stale_after_s: a frame older than this is stale, s.
        land_after_s: hovering for a fault this long leads to landing, s.
        clock: monotonic time source in seconds (injected for tests).
    """

    def __init__(self, stale_after_s: float = 0.3, land_after_s: float = 3.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if stale_after_s <= 0 or land_after_s < 0:
            raise ValueError("stale_after_s must be > 0 and land_after_s >= 0")
        self.stale_after_s = stale_after_s
        self.land_after_s = land_after_s
        self.clock = clock
        self._last_frame: float | None = None
        self._perception_ok = True
        self._perception_reason = ""
        self._link_ok = True
        self._fault_since: float | None = None
        self._landing = False
        self._land_reason = ""
        self.started = clock()

    def frame_arrived(self, t: float | None = None) -> None:
        """A fresh frame arrived (monotonic time ``t``, default now)."""
        self._last_frame = self.clock() if t is None else t

    def perception(self, ok: bool, reason: str = "") -> None:
        """The pipeline processed the last frame (``True``) or raised, or the frame was refused
        (``False``; ``reason`` says why, default: the pipeline failed)."""
        self._perception_ok = ok
        self._perception_reason = reason or "the pipeline failed on the last frame"

    def link(self, ok: bool) -> None:
        """The vehicle link is alive (``True``) or lost (``False``)."""
        self._link_ok = ok

    def land(self, reason: str) -> None:
        """Land now and stay landing (end of the source, Ctrl-C, SIGTERM, ...)."""
        if not self._landing:  # asked for (end of the source, a signal): not a fault
            log.info("landing: %s", reason)
        self._landing = True
        self._land_reason = self._land_reason or reason

    @property
    def landing(self) -> bool:
        return self._landing

    def fault(self, now: float | None = None) -> tuple[Health, str]:
        """The current fault, if any."""
        now = self.clock() if now is None else now
        if not self._link_ok:
            return Health.LINK_LOST, "vehicle link lost"
        if not self._perception_ok:
            return Health.PERCEPTION_ERROR, self._perception_reason
        if self._last_frame is None:
            if now - self.started > self.stale_after_s:
                return Health.STALE, "no frame yet"
            return Health.STALE, "waiting for the first frame"
        age = now - self._last_frame
        if age > self.stale_after_s:
            return Health.STALE, f"newest frame is {age:.2f} s old"
        return Health.OK, ""

    def output(self, control: ControlOutput | None, now: float | None = None) -> SafeOutput:
        """What may be sent now, given the controller's latest ``control`` (``None`` if none)."""
        now = self.clock() if now is None else now
        if self._landing:
            return SafeOutput(ControlOutput(Command.LAND, Velocity()), Health.LANDING,
                              self._land_reason)
        health, reason = self.fault(now)
        if health is Health.OK and control is not None:
            self._fault_since = None
            return SafeOutput(control, Health.OK)
        if control is None and health is Health.OK:
            health, reason = Health.STALE, "no decision yet"
        if self._fault_since is None:
            self._fault_since = now
            # before the first frame a hover is the normal start, not a fault to warn about
            (log.info if self._last_frame is None else log.warning)("hovering: %s", reason)
        if now - self._fault_since >= self.land_after_s:
            log.warning("landing: %s for %.1f s", reason, now - self._fault_since)
            self.land(f"{reason} for {now - self._fault_since:.1f} s")
            return SafeOutput(ControlOutput(Command.LAND, Velocity()), Health.LANDING,
                              self._land_reason)
        return SafeOutput(ControlOutput.hover(), health, reason)
