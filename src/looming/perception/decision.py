"""The decision: threat per image sector -> forward / left / right / stop and a body velocity.

Threat of one obstacle, in [0, 1]:
  * flow cue (depth stage): near points relative to ``flow_points_full``, times the obstacle's
    near fraction when it is not classed near;
  * expansion cue (proximity stage): ``ttc_threat_s / ttc_s`` for an approaching obstacle.
The obstacle's threat is the larger of the cues that are on. A sector's threat is the largest
obstacle threat in it, weighted by how much of the obstacle lies in the sector.

The controller has hysteresis: it starts avoiding when the centre threat reaches ``on_threshold``,
keeps its direction while avoiding (no left-right flip-flop, the thesis's Fig. 5.19 failure), and
returns to forward only after the centre threat stayed under ``off_threshold`` for ``hold_s``.

:class:`Decision` is the pipeline's last stage: each obstacle's threat, the lost-track cue, the
sector threats and the controller's command.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from looming.config import DecisionConfig
from looming.perception.base import FrameState, Stage
from looming.perception.contact import ContactWatch
from looming.perception.course import CourseResult
from looming.perception.proximity import ProximityResult
from looming.perception.tracking import TrackingResult
from looming.types import Command, ControlOutput, Obstacle, Threat, Velocity

if TYPE_CHECKING:
    from looming.config import Config


def obstacle_threat(n_near: int, near_fraction: float, near: bool, approaching: bool,
                    ttc_s: float, cfg: DecisionConfig, use_flow: bool, use_expansion: bool) -> float:
    """Threat of one obstacle in [0, 1] from its flow and expansion cues."""
    threat = 0.0
    if use_flow:
        t_flow = min(1.0, n_near / cfg.flow_points_full)
        threat = t_flow if near else t_flow * near_fraction * 0.5
    if use_expansion and approaching and ttc_s > 0:
        threat = max(threat, min(1.0, cfg.ttc_threat_s / ttc_s) if math.isfinite(ttc_s) else 0.0)
    return float(min(1.0, max(0.0, threat)))


def sector_threat(obstacles: Sequence[Obstacle], width_px: int, cfg: DecisionConfig) -> Threat:
    """Threat per sector (left, centre, right) of a frame ``width_px`` wide."""
    c0 = width_px * (1.0 - cfg.centre_width) / 2.0
    c1 = width_px - c0
    sectors = ((0.0, c0), (c0, c1), (c1, float(width_px)))
    out = [0.0, 0.0, 0.0]
    for ob in obstacles:
        if ob.threat <= 0:
            continue
        x, _, w, _ = ob.bbox_px
        for i, (a, b) in enumerate(sectors):
            if b <= a:
                continue
            overlap = max(0.0, min(x + w, b) - max(x, a))
            frac = overlap / max(1.0, min(float(w), b - a))
            out[i] = max(out[i], ob.threat * min(1.0, frac))
    return Threat(*(min(1.0, v) for v in out))


def lost_track_threat(points_px: np.ndarray, ok: np.ndarray, width_px: int,
                      cfg: DecisionConfig, height_px: int | None = None) -> Threat:
    """Threat per sector from the tracks lost between two frames (the lost-track cue).

    A near obstacle's image moves and deforms faster than Lucas-Kanade follows (flow and
    expansion grow as 1/distance), so the points on it fail the forward-backward check while the
    far scene keeps tracking. A sector's threat is its fraction of lost points over
    ``lost_full``, when it held at least ``lost_min_points`` points.

    With ``height_px``, only the points above ``ground_row`` of the height count: below it the
    ground passes under the vehicle, close and fast, and its points are lost as they run out of
    the frame's bottom edge, whatever stands ahead (the rule that gives an obstacle below
    ``ground_row`` no threat).

    Args:
        points_px: ``(N, 2) float32`` the points in the previous frame, px.
        ok: ``(N,) bool`` which of them were tracked into this frame.
        width_px: the frame width, px.
        height_px: the frame height, px (``None``: every point counts).
    """
    if cfg.lost_full <= 0 or points_px.shape[0] == 0:
        return Threat()
    if height_px is not None and cfg.ground_row < 1.0:
        above = points_px[:, 1] <= cfg.ground_row * height_px
        points_px, ok = points_px[above], ok[above]
    c0 = width_px * (1.0 - cfg.centre_width) / 2.0
    sector = np.digitize(points_px[:, 0], [c0, width_px - c0])  # 0 left, 1 centre, 2 right
    n = np.bincount(sector, minlength=3)
    n_lost = np.bincount(sector, weights=~ok, minlength=3)
    frac = np.divide(n_lost, n, out=np.zeros(3), where=n >= cfg.lost_min_points)
    return Threat(*(float(v) for v in np.clip(frac / cfg.lost_full, 0.0, 1.0)))


def combine(a: Threat, b: Threat) -> Threat:
    """The larger threat of ``a`` and ``b`` in each sector."""
    return Threat(max(a.left, b.left), max(a.centre, b.centre), max(a.right, b.right))


class Decider(Protocol):
    """A controller strategy: threat and obstacles of one frame -> a command."""

    def reset(self) -> None: ...

    def decide(self, threat: Threat, obstacles: Sequence[Obstacle], width_px: int,
               t_s: float) -> ControlOutput: ...


def make_controller(cfg: DecisionConfig) -> Decider:
    """The controller ``cfg.strategy`` names: ``sectors`` (:class:`Controller`, the thesis's) or
    ``gaps`` (:class:`~looming.perception.gaps.GapController`)."""
    if cfg.strategy == "sectors":
        return Controller(cfg)
    if cfg.strategy == "gaps":
        from looming.perception.gaps import GapController

        return GapController(cfg)
    raise ValueError(f"unknown decision.strategy '{cfg.strategy}': choose sectors or gaps")


#: a threat whose centre of mass lies within this fraction of the frame's width of its middle
#: gives no side: the freer sector decides (left on a tie).
TIE_FRACTION = 0.01


class Controller:
    """Hysteresis state machine from sector threats to a command and a velocity (strategy
    ``sectors``: the thesis's left / centre / right, sideways commands)."""

    def __init__(self, cfg: DecisionConfig) -> None:
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self.state = Command.FORWARD
        self._clear_since: float | None = None
        self._side: Command | None = None  # the side of the last avoidance
        self._side_until = -math.inf  # ... remembered until this time, s
        # the last confirm_window frames: centre threat >= on_threshold
        self._above: deque[bool] = deque(maxlen=self.cfg.confirm_window)

    def _velocity(self, command: Command) -> Velocity:
        c = self.cfg
        if command is Command.FORWARD:
            v = Velocity(c.cruise_mps, 0.0, 0.0, 0.0)
        elif command is Command.LEFT:
            v = Velocity(c.avoid_forward_mps, c.avoid_lateral_mps, 0.0, 0.0)
        elif command is Command.RIGHT:
            v = Velocity(c.avoid_forward_mps, -c.avoid_lateral_mps, 0.0, 0.0)
        else:
            v = Velocity()
        return v.clamped(c.max_speed_mps, c.max_vz_mps, c.max_yaw_rate_radps)

    def _direction(self, threat: Threat, obstacles: Sequence[Obstacle], width_px: int) -> Command:
        """Away from the threat: the freer side, or away from the threat's centre of mass."""
        if abs(threat.left - threat.right) > 0.15:
            return Command.LEFT if threat.left < threat.right else Command.RIGHT
        total = sum(o.threat for o in obstacles)
        if total > 0:
            x_mean = sum(o.threat * o.centre_px[0] for o in obstacles) / total
            # a threat centred within TIE_FRACTION of the middle is a tie (else rounding in
            # the last digit, as of a time base, picks the side)
            if abs(x_mean - width_px / 2.0) > TIE_FRACTION * width_px:
                return Command.RIGHT if x_mean < width_px / 2.0 else Command.LEFT
        return Command.LEFT if threat.left <= threat.right else Command.RIGHT

    def _remembered(self, side: Command, t_s: float) -> Command:
        """``side``, unless an avoidance to the other side ended less than ``side_memory_s``
        ago: the obstacle it passed is now beside the drone, outside the camera's view, so
        stepping back toward it would be blind (the thesis's sideways collisions, 5.3.2-5.3.3)."""
        if self._side is not None and t_s < self._side_until and side is not self._side:
            return self._side
        return side

    def decide(self, threat: Threat, obstacles: Sequence[Obstacle], width_px: int,
               t_s: float) -> ControlOutput:
        c = self.cfg
        blocked = min(threat.left, threat.centre, threat.right) >= c.stop_threshold
        self._above.append(threat.centre >= c.on_threshold)
        if blocked:
            self.state, self._clear_since = Command.STOP, None
        elif self.state is Command.FORWARD:
            if threat.centre >= c.on_threshold and sum(self._above) >= c.confirm_frames:
                self.state = self._remembered(self._direction(threat, obstacles, width_px), t_s)
                self._clear_since = None
        elif self.state is Command.STOP:
            if threat.centre < c.on_threshold:
                self.state = self._remembered(self._direction(threat, obstacles, width_px), t_s)
        else:  # avoiding LEFT or RIGHT
            target = threat.left if self.state is Command.LEFT else threat.right
            other = threat.right if self.state is Command.LEFT else threat.left
            if (target >= c.on_threshold and other < c.off_threshold
                    and self._remembered(Command.RIGHT if self.state is Command.LEFT
                                         else Command.LEFT, t_s) is not self.state):
                self.state = Command.RIGHT if self.state is Command.LEFT else Command.LEFT
                self._clear_since = None
            elif threat.centre < c.off_threshold:
                if self._clear_since is None:
                    self._clear_since = t_s
                if t_s - self._clear_since >= c.hold_s:
                    self._side, self._side_until = self.state, t_s + c.side_memory_s
                    self.state, self._clear_since = Command.FORWARD, None
            else:
                self._clear_since = None
        return ControlOutput(self.state, self._velocity(self.state))


@dataclass(frozen=True)
class DecisionResult:
    """The decision stage's result.

    Attributes:
        obstacles: the proximity stage's obstacles, each with its threat.
        threat: threat per sector (obstacles and the lost-track cue).
        control: the controller's command and velocity.
    """

    obstacles: tuple[Obstacle, ...]
    threat: Threat
    control: ControlOutput


class Decision(Stage[DecisionResult]):
    """Threat of each obstacle (the flow cue when the depth stage is on, the expansion cue when
    the proximity stage is on; 0 below ``ground_row``, and 0 off the collision course when the
    course stage ran), the lost-track cue from the tracking stage, the sector threats, and the
    command of the :class:`Controller`.

    With ``trigger = "clock"`` the centre threat the controller compares with its thresholds is
    the risk of the predicted contact of the obstacles on the course
    (:class:`~looming.perception.contact.ContactWatch`), or the lost-track cue's when larger;
    the left and right threats still come from this frame's obstacles (they choose the side).
    """

    name = "decision"
    section = "decision"

    def __init__(self, cfg: DecisionConfig, use_flow: bool = True,
                 use_expansion: bool = True) -> None:
        self.cfg = cfg
        self.use_flow = use_flow
        self.use_expansion = use_expansion
        self.controller = make_controller(cfg)
        self.watch = ContactWatch(cfg.clock_window_s)

    @classmethod
    def from_config(cls, config: Config) -> Decision:
        return cls(config.decision, use_flow=config.depth.enabled,
                   use_expansion=config.proximity.enabled)

    def reset(self) -> None:
        self.controller.reset()
        self.watch.reset()

    def _threat(self, ob: Obstacle, height: int, course: bool = True) -> float:
        cfg = self.cfg
        if ((course and not ob.on_course)
                or (ob.kind == "points" and ob.bbox_px[1] > cfg.ground_row * height)):
            return 0.0
        return obstacle_threat(ob.n_near, ob.near_fraction, ob.near, ob.approaching, ob.ttc_s,
                               cfg, use_flow=self.use_flow, use_expansion=self.use_expansion)

    def process(self, frame: FrameState) -> DecisionResult:
        cfg = self.cfg
        width, height = frame.width_px, frame.grey.shape[0]
        course = frame.results.get("course")
        found = (course.obstacles if isinstance(course, CourseResult)
                 else frame.get("proximity", ProximityResult).obstacles)
        # the space stage's cells (perception/space.py; its result type is not imported here:
        # that module reads this one's result, the velocity sent)
        found = found + tuple(getattr(frame.results.get("space"), "columns", ()))
        obstacles = tuple(dataclasses.replace(ob, threat=self._threat(ob, height)) for ob in found)
        tracks = frame.get("tracking", TrackingResult)
        lost = lost_track_threat(tracks.tried, tracks.ok, width, cfg, height)
        threat = sector_threat(obstacles, width, cfg) if obstacles else Threat()
        if cfg.trigger == "clock" and self.use_expansion:  # the clock needs times to contact
            self.watch.update(frame.t_s, [ob for ob in obstacles if ob.threat > 0 or ob.kind == "ahead"])
            risk = self.watch.risk(frame.t_s, cfg.ttc_threat_s)
            if cfg.hold_on_view and getattr(self.controller, "state", None) in (Command.LEFT,
                                                                            Command.RIGHT):
                # stepping aside, what it avoids translates without growing and is off the
                # course: the avoidance lasts while a point obstacle in the centre is a threat
                # by this frame's cues, on the course or not (then hold_s)
                seen = [dataclasses.replace(ob, threat=self._threat(ob, height, course=False))
                        for ob in found if ob.kind == "points"]
                risk = max(risk, sector_threat(seen, width, cfg).centre) if seen else risk
            threat = Threat(threat.left, risk, threat.right)
        threat = combine(threat, lost)
        control = self.controller.decide(threat, obstacles, width, frame.t_s)
        return DecisionResult(obstacles, threat, control)
