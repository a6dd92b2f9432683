"""The ``gaps`` strategy: the thesis's controller with a notion of free space, of being stuck and
of the course.

The thesis's controller (:class:`~looming.perception.decision.Controller`, strategy ``sectors``)
knows three sectors and moves sideways until the centre clears; it has no notion of how wide an
obstacle is or of the course it left. This one keeps its hysteresis and its sideways commands,
works from the same inputs (the obstacle list and the sector threat), and adds:

* **free space per column**: each obstacle's threat is spread over the image columns its box
  covers (a column is blocked at ``off_threshold``). The vehicle needs ``footprint_m`` to either
  side at the obstacle's distance (its time to contact times the cruise speed). A gap is a run
  of unblocked columns whose edges, each placed along its bearing at the distance of what
  bounds it (a column not measured at its nearest measured neighbour's, the window ahead at the
  nearest threat's), are that far apart (off the axis a metre subtends less), or one at the
  edge of the view (the way past the obstacle's end). An avoidance goes toward the gap that
  costs the least (the sideways move, and the distance from the course it leaves the vehicle
  at), and sets a **target offset**: the move that puts the footprint inside the gap at the
  obstacle's distance. The avoidance ends at
  the target once the centre has stayed clear ``settle_s``, and not before the target even when
  the thesis's rule (clear for ``hold_s``) would end it: the move is bounded by the obstacle's
  measured extent (and ``max_detour_m``), not by how long the threat lingers;
* **hover, then turn, when no gap is seen**: after ``stop_hover_s`` it yaws at
  ``scan_yaw_rate_radps`` toward the freer or the course side first (up to ``scan_max_deg``, then
  the other way) until what blocked the view has left it, and flies on along the new heading,
  slowly at first (:data:`PROBE_S`): the turn on the spot measured nothing along it. At the
  depth it stopped short of, the heading has put the footprint beside the end of what blocked
  the view, and it turns back to the course's heading there;
* **the course**: dead reckoning of the commands sent gives the offset from the course line
  (y = 0, the start's heading) and the heading; a depth measured along a turned heading counts
  along the course by the heading's cosine (with its offset, for what is seen beside). Once
  the vehicle has flown ``pass_depth_m`` beyond where the avoided obstacle stood, it slides
  back toward the course at
  ``return_lateral_mps`` once that side has looked free for :data:`RETURN_CLEAR_S` and nothing
  approaching off the course (a cell of the space stage, a group of tracked points) stands in
  the slide's way, goes on steadily while that side stays
  under ``on_threshold``, and turns back to the course heading. Until then, what it passed is
  beside it: a new avoidance takes no gap back toward it, and a scan turns away from it first.
  What it saw approaching within the slide's way is beside it later, out of view: the slide
  waits until the vehicle has flown ``pass_depth_m`` beyond the depth its time to contact gave,
  and until then a new avoidance takes a gap toward the course only when no other is seen;
* **a gap seen a moment before**: flying straight toward a wide obstacle, a gap beside the
  course slides toward the view's edge, and near the distance an avoidance begins at, its outer
  edge leaves the view; an avoidance that sees no gap takes the one seen flying straight on at
  least half the frames of the last :data:`GAP_MEMORY_S`, all on one side (the median of their
  targets, in metres), before it hovers and turns;
* **what the cells miss**: flying straight, a group of tracked points off the course that will
  be reached within ``ttc_threat_s`` blocks its columns in the gap search too (a car's boot,
  lower than its cabin, fills too little of a space-stage cell to set its growth).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from looming.config import DecisionConfig
from looming.perception.decision import Controller, sector_threat
from looming.types import Command, ControlOutput, Obstacle, Threat, Velocity, focal_px

COLUMNS = 64  # columns of the free-space profile
MAX_DT_S = 0.5  # dead reckoning: longer gaps between frames are not integrated
#: a slide back to the course begins only after the side it goes to has looked free this long
#: (a threat there that flickers off for a frame is still there), s
RETURN_CLEAR_S = 1.0
#: after a hover and turn, the vehicle flies on along the new heading at PROBE_FRACTION of the
#: cruise speed for PROBE_S: turning on the spot, the camera measured nothing along it (nothing
#: expands without forward motion), and the stages need about a second of steady forward
#: motion before they measure (the space stage 0.8 s, the window ahead 0.5 s, the clock three
#: frames); slower, the way it covers blind is shorter
PROBE_FRACTION = 0.5
PROBE_S = 2.0
#: an offset from the course line this small is on it: no slide back, nothing beside it, m
ON_COURSE_M = 0.1
#: an avoidance that sees no gap takes the one seen flying straight within this long: a gap
#: beside the course slides toward the view's edge as the vehicle comes closer, and near the
#: distance an avoidance begins at, its outer edge leaves the view (a 3 m gap 1.5 m off the
#: course needs 2.7 m of depth to show the footprint beside its near edge); its target, in
#: metres, is what it was a few frames before. Seen on at least half the frames of that time
#: (a gap seen on a frame or two, as the stages begin to measure again, is noise), at the
#: median of the targets they set, s
GAP_MEMORY_S = 0.5


def column_threat(obstacles: Sequence[Obstacle], width_px: int, columns: int = COLUMNS,
                  ttc_threat_s: float | None = None, within_s: float = math.inf,
                  kinds: tuple[str, ...] = ("column",)) -> np.ndarray:
    """``(columns,)`` the largest threat of the obstacles whose box covers each column.

    With ``ttc_threat_s``, an obstacle of ``kinds`` (by default the strips of the space stage,
    ``kind = "column"``) off the course counts with the threat of its own expansion
    (``ttc_threat_s / ttc``): the decision gives it none, since the vehicle passes it flying
    straight, but it is what a sideways move would meet."""
    out = np.zeros(columns)
    scale = columns / max(1, width_px)
    for ob in obstacles:
        threat = ob.threat
        if (threat <= 0 and ttc_threat_s is not None and ob.kind in kinds and ob.approaching
                and math.isfinite(ob.ttc_s) and 0 < ob.ttc_s <= within_s):
            threat = min(1.0, ttc_threat_s / ob.ttc_s)
        if threat <= 0:
            continue
        x, _, w, _ = ob.bbox_px
        a = max(0, int(math.floor(x * scale)))
        b = min(columns, int(math.ceil((x + w) * scale)))
        if b > a:
            out[a:b] = np.maximum(out[a:b], threat)
    return out


def unknown_columns(obstacles: Sequence[Obstacle], width_px: int, columns: int = COLUMNS
                    ) -> np.ndarray:
    """``(columns,)`` the columns the space stage did not see: with its cells in the frame,
    those whose lowest cell (the band about the horizon, where what the vehicle would hit at
    its altitude is seen) was not measured. A plain hedge beyond the view's edge is not a way
    past the end of the hedge in view. All ``False`` without cells (the stage off, or not
    measuring while the vehicle moves sideways)."""
    cells = [ob for ob in obstacles if ob.kind == "column"]
    out = np.zeros(columns, bool)
    if not cells:
        return out
    low = max(ob.bbox_px[1] + ob.bbox_px[3] for ob in cells)
    seen = np.zeros(columns, bool)
    scale = columns / max(1, width_px)
    for ob in cells:
        x, y, w, h = ob.bbox_px
        if y + h >= low - 1:
            a = max(0, int(math.floor(x * scale + 0.5)))
            b = min(columns, int(math.floor((x + w) * scale + 0.5)))
            seen[a:b] = True
    return ~seen


def free_runs(blocked: np.ndarray) -> list[tuple[int, int]]:
    """``[(first, last + 1), ...]`` the runs of columns that are not blocked."""
    runs, start = [], None
    for i, b in enumerate(blocked):
        if not b and start is None:
            start = i
        elif b and start is not None:
            runs.append((start, i))
            start = None
    if start is not None:
        runs.append((start, len(blocked)))
    return runs


class GapController(Controller):
    """The thesis's hysteresis with gaps, hover-and-turn and the course (see the module)."""

    def __init__(self, cfg: DecisionConfig) -> None:
        super().__init__(cfg)

    def reset(self) -> None:
        super().reset()
        self.x_m = self.y_m = self.yaw_rad = 0.0  # dead reckoning; the course is y = 0, yaw 0
        self._t: float | None = None
        self._v = Velocity()
        # the avoidance's target, along the body's left axis (:meth:`_across`), m
        self._target_y: float | None = None
        self._return_after_x = math.inf  # course return allowed once x passes this, m
        # after a hover and turn, back to the course's heading once x passes this (the depth of
        # what blocked the way: the turn's heading has put the footprint beside its end), m
        self._heading_after_x = math.inf
        # the slide back waits, too, until x passes what was seen approaching on the course's
        # side within the slide's reach (it is beside the vehicle then, out of view), m
        self._slide_after_x = -math.inf
        self._stop_since: float | None = None
        self._scan_dir = 0.0
        self._scanned = 0
        self._yaw_at_stop = 0.0
        self._stop_distance_m = self.cfg.ttc_threat_s * max(self.cfg.cruise_mps, 0.2)
        self._no_gap = False
        self._settled_since: float | None = None
        self._returning = False  # sliding back to the course
        self._side_seen_t = -math.inf  # when the course's side last looked threatening
        # the side of the last avoidance, kept until the vehicle has flown past what it avoided
        # (that is beside it then, out of the camera's view): no gap the other way till then
        self._passed_side: Command | None = None
        self._passed_until_x = -math.inf
        self._forbid = 0.0  # the sign of the moves gap_shift leaves out (0: none)
        self._probe_until = -math.inf  # flying on slowly after a hover and turn until then, s
        # flying straight, the frames of the last GAP_MEMORY_S: (when, the target of the gap
        # seen then along the left axis, m, or None)
        self._seen: deque[tuple[float, float | None]] = deque()

    # -- geometry ------------------------------------------------------------------------------
    def _focal_px(self, width_px: int) -> float:
        return focal_px(width_px, self.cfg.hfov_deg)

    def _across(self) -> float:
        """The position along the body's left axis, m: what a sideways move changes (the
        offset from the course only while the heading is the course's)."""
        return -math.sin(self.yaw_rad) * self.x_m + math.cos(self.yaw_rad) * self.y_m

    def _speed_mps(self) -> float:
        """The forward speed flown: the cruise speed, or a part of it after a hover and turn."""
        probing = self._t is not None and self._t < self._probe_until
        return self.cfg.cruise_mps * (PROBE_FRACTION if probing else 1.0)

    def _distance_m(self, obstacles: Sequence[Obstacle]) -> float:
        """How far the threatening obstacles are: the shortest time to contact times the speed
        flown (``ttc_threat_s`` of it when none is measured), 0.5 m at least."""
        c = self.cfg
        ttcs = [o.ttc_s for o in obstacles if o.threat >= c.off_threshold
                and math.isfinite(o.ttc_s) and o.ttc_s > 0]
        ttc = min(ttcs) if ttcs else c.ttc_threat_s
        return max(0.5, min(ttc, 2.0 * c.ttc_threat_s) * max(self._speed_mps(), 0.2))

    def _blocking(self, obstacles: Sequence[Obstacle], width_px: int) -> np.ndarray:
        """``(COLUMNS,)`` the threat the gap search reads in each column: the obstacles', a cell
        of the space stage off the course by its own expansion, and flying straight, a group of
        tracked points off the course that will be reached within ``ttc_threat_s`` (a car's low
        boot beyond its cabin, below the space stage's cells' middle, is seen by its corners;
        moving sideways, a group's growth tells no time to contact)."""
        c = self.cfg
        col = column_threat(obstacles, width_px, ttc_threat_s=c.ttc_threat_s)
        if self.state is Command.FORWARD:
            col = np.maximum(col, column_threat(obstacles, width_px,
                                                ttc_threat_s=c.ttc_threat_s,
                                                within_s=c.ttc_threat_s, kinds=("points",)))
        return col

    def _column_distance(self, obstacles: Sequence[Obstacle], width_px: int,
                         unknown: np.ndarray) -> np.ndarray:
        """``(COLUMNS,)`` how far what blocks each column is: the nearest of the obstacles
        that block it, each at its own time to contact times the speed flown (as
        :meth:`_distance_m`); at the nearest threat's distance: the window ahead (a window
        28 degrees wide, not an obstacle's extent: at its own depth its edges would claim more
        metres the farther what it sees), an obstacle with no time to contact, and a column
        blocked by no obstacle of its own (a sector's lost-track cue, a column the space stage
        did not see)."""
        c = self.cfg
        speed = max(self._speed_mps(), 0.2)
        nearest = self._distance_m(obstacles)
        out = np.full(COLUMNS, math.inf)
        for ob in obstacles:
            mask = self._blocking([ob], width_px) >= c.off_threshold
            if not mask.any():
                continue
            far = (max(0.5, min(ob.ttc_s, 2.0 * c.ttc_threat_s) * speed)
                   if ob.kind != "ahead" and math.isfinite(ob.ttc_s) and ob.ttc_s > 0
                   else nearest)
            out[mask] = np.minimum(out[mask], far)
        if unknown.any():
            # a column the space stage did not measure lies at the depth of the nearest column
            # that something blocks at a depth of its own (a plain stretch of what it sees)
            own = np.flatnonzero(np.isfinite(out))
            if own.size:
                for i in np.flatnonzero(unknown & ~np.isfinite(out)):
                    out[i] = out[own[np.argmin(np.abs(own - i))]]
        out[~np.isfinite(out)] = nearest
        return out

    def gap_shift(self, threat: Threat, obstacles: Sequence[Obstacle], width_px: int
                  ) -> float | None:
        """The sideways move (m, left positive) that puts the footprint in the cheapest gap at
        the obstacles' distance; 0 when the way ahead is free, ``None`` when no gap is seen."""
        c = self.cfg
        col = self._blocking(obstacles, width_px)
        # a sector whose threat is more than its obstacles' (the lost-track cue) counts whole
        own = sector_threat(obstacles, width_px, c)
        extra = [t if t > o + 1e-6 else 0.0 for t, o in zip(
            (threat.left, threat.centre, threat.right), (own.left, own.centre, own.right),
            strict=True)]
        edges = np.linspace(0, width_px, COLUMNS + 1)
        mid = (edges[:-1] + edges[1:]) / 2.0
        c0 = width_px * (1.0 - c.centre_width) / 2.0
        floor = np.asarray(extra)[np.digitize(mid, [c0, width_px - c0])]
        blocked = np.maximum(col, floor) >= c.off_threshold
        unknown = unknown_columns(obstacles, width_px)
        blocked |= unknown
        if not blocked.any():
            return 0.0
        # a run's edges placed at the depth of what bounds them, along their bearings (left
        # positive): a gap is as wide as the footprint when the footprint fits between them,
        # whatever its bearing (off the axis a metre subtends a smaller angle) and however far
        # each side stands (a bin beyond a fence's end bounds the gap at its own depth)
        depth = self._column_distance(obstacles, width_px, unknown)
        bearing = (width_px / 2.0 - edges) / self._focal_px(width_px)
        best: tuple[float, float] | None = None
        for a, b in free_runs(blocked):
            # beyond the view's edge the run goes on
            hi = math.inf if a == 0 else float(depth[a - 1] * bearing[a]) - c.footprint_m
            lo = -math.inf if b == COLUMNS else float(depth[b] * bearing[b]) + c.footprint_m
            if hi < lo:
                continue  # narrower than the footprint
            shift = min(max(0.0, lo), hi)
            if shift * self._forbid > 0.05:
                continue  # back toward what the last avoidance passed and is beside it now
            cost = abs(self.y_m + shift * math.cos(self.yaw_rad)) + 0.5 * abs(shift)
            if best is None or cost < best[0]:
                best = (cost, shift)
        return None if best is None else best[1]

    def _direction(self, threat: Threat, obstacles: Sequence[Obstacle], width_px: int
                   ) -> Command:
        """Toward the cheapest gap (and set the target offset); the thesis's rule without one.
        Until what the last avoidance passed is behind, no gap is taken back toward it."""
        passing = self._passed_side is not None and self.x_m < self._passed_until_x
        shift = self._allowed_gap(threat, obstacles, width_px)
        if shift is None:
            shift = self._gap_seen()  # a moment ago, its outer edge out of view now
        # the obstacle's depth along the course (the distance is along the heading)
        depth = self._distance_m(obstacles) * math.cos(self.yaw_rad)
        self._return_after_x = self.x_m + depth + self.cfg.pass_depth_m
        # turned after a hover and turn, the heading comes back once level with it
        self._heading_after_x = self.x_m + depth
        self._no_gap = shift is None
        if shift is None or abs(shift) < 0.05:
            side = super()._direction(threat, obstacles, width_px)
            if passing:
                assert self._passed_side is not None
                side = self._passed_side
            self._target_y = self._across() + (1.0 if side is Command.LEFT else -1.0) * \
                self.cfg.footprint_m
            return side
        self._target_y = self._across() + shift
        return Command.LEFT if shift > 0 else Command.RIGHT

    def _gap_seen(self) -> float | None:
        """The shift to the gap seen flying straight over the last GAP_MEMORY_S, on at least
        half its frames and on one side (the median of their targets); ``None`` without."""
        now = self._t if self._t is not None else 0.0
        frames = [g for t, g in self._seen if now - t <= GAP_MEMORY_S]
        targets = [g for g in frames if g is not None]
        if not targets or 2 * len(targets) < len(frames):
            return None
        shifts = np.asarray(targets) - self._across()
        if not ((shifts > 0).all() or (shifts < 0).all()):
            return None  # gaps either side: none seen steadily
        return float(np.median(shifts))

    def _allowed_gap(self, threat: Threat, obstacles: Sequence[Obstacle], width_px: int
                     ) -> float | None:
        """:meth:`gap_shift` without the moves the course rules out: until what the last
        avoidance passed is behind, none back toward it; beside the course with something
        seen approaching between the line of flight and the course not yet passed (it is
        beside, out of view), none toward the course while another is seen."""
        passing = self._passed_side is not None and self.x_m < self._passed_until_x
        self._forbid = (-1.0 if self._passed_side is Command.LEFT else 1.0) if passing else 0.0
        beside = (not passing and abs(self.y_m) > ON_COURSE_M and self.x_m < self._slide_after_x)
        if beside:
            self._forbid = -math.copysign(1.0, self.y_m)
        shift = self.gap_shift(threat, obstacles, width_px)
        if shift is None and beside:
            self._forbid = 0.0
            shift = self.gap_shift(threat, obstacles, width_px)
        self._forbid = 0.0
        return shift

    def _remembered(self, side: Command, t_s: float) -> Command:
        """The thesis's side memory, and until what the last avoidance passed is behind."""
        if (self._passed_side is not None and self.x_m < self._passed_until_x
                and side is not self._passed_side):
            return self._passed_side
        return super()._remembered(side, t_s)

    # -- dead reckoning -------------------------------------------------------------------------
    def _integrate(self, t_s: float) -> None:
        if self._t is not None:
            dt = min(MAX_DT_S, max(0.0, t_s - self._t))
            v = self._v
            cy, sy = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
            self.x_m += (cy * v.vx_mps - sy * v.vy_mps) * dt
            self.y_m += (sy * v.vx_mps + cy * v.vy_mps) * dt
            self.yaw_rad += v.yaw_rate_radps * dt
        self._t = t_s

    def _out(self, command: Command, v: Velocity) -> ControlOutput:
        c = self.cfg
        if command is not Command.FORWARD:
            self._returning = False
        v = v.clamped(c.max_speed_mps, c.max_vz_mps, c.max_yaw_rate_radps)
        self.state, self._v = command, v
        return ControlOutput(command, v)

    # -- the decision ---------------------------------------------------------------------------
    def decide(self, threat: Threat, obstacles: Sequence[Obstacle], width_px: int,
               t_s: float) -> ControlOutput:
        c = self.cfg
        self._integrate(t_s)
        before = self.state
        if before is Command.STOP and self._stop_since is not None:
            return self._scan(threat, obstacles, width_px, t_s)
        self._no_gap = False
        out = super().decide(threat, obstacles, width_px, t_s)
        cmd = out.command
        if before is Command.FORWARD and cmd is Command.FORWARD:
            # flying straight: the gap it would take now, for an avoidance a moment later
            shift = self._allowed_gap(threat, obstacles, width_px)
            target = None
            if shift is not None and abs(shift) >= 0.05:
                target = self._across() + shift
            self._seen.append((t_s, target))
            while self._seen and t_s - self._seen[0][0] > GAP_MEMORY_S:
                self._seen.popleft()
        elif before is not Command.FORWARD:
            self._seen.clear()
        if (before in (Command.LEFT, Command.RIGHT) and cmd in (Command.LEFT, Command.RIGHT)
                and cmd is not before and self._target_y is not None):
            # the thesis's rule turns back when the side it moves to looks worse; with a gap
            # chosen, what it sees there is the gap's edge: keep on toward the target
            cmd = before
            self.state = before
            out = ControlOutput(before, self._velocity(before))
        if cmd is Command.STOP or (before is Command.FORWARD and self._no_gap
                                   and cmd in (Command.LEFT, Command.RIGHT)):
            return self._stop(t_s, obstacles)
        if cmd in (Command.LEFT, Command.RIGHT):
            side = 1.0 if cmd is Command.LEFT else -1.0
            # the target is not re-aimed on the way: moving sideways, what the camera sees
            # translates, and the growth its parallax gives the window ahead and the groups of
            # points is no time to contact (the space stage measures nothing then); while the
            # centre stays blocked the move goes on past the target anyway
            if abs(self.y_m) > c.max_detour_m and threat.centre >= c.off_threshold:
                return self._stop(t_s, obstacles)  # larger than it looked: look around
            reached = (self._target_y is not None
                       and (self._target_y - self._across()) * side <= 0.05)
            if reached and threat.centre < c.off_threshold:
                if self._settled_since is None:
                    self._settled_since = t_s
                if t_s - self._settled_since >= c.settle_s:  # at the gap, the way clear: go
                    self._side, self._side_until = cmd, t_s + c.side_memory_s
                    self._passed_side, self._passed_until_x = cmd, self._return_after_x
                    self._settled_since, self._target_y = None, None
                    self._clear_since = None
                    return self._forward(threat, obstacles, width_px, t_s)
            else:
                self._settled_since = None
            return self._out(cmd, out.velocity)
        # forward: the thesis's rule ended the avoidance; not before the target offset
        if before in (Command.LEFT, Command.RIGHT) and self._target_y is not None:
            side = 1.0 if before is Command.LEFT else -1.0
            if (self._target_y - self._across()) * side > 0.05:
                self.state = before  # and forward as soon as the target is reached
                self._side, self._side_until = None, -math.inf
                self._clear_since = t_s - c.hold_s
                return self._out(before, self._velocity(before))
        if before in (Command.LEFT, Command.RIGHT):
            self._passed_side, self._passed_until_x = before, self._return_after_x
        self._target_y = None
        return self._forward(threat, obstacles, width_px, t_s)

    def _forward(self, threat: Threat, obstacles: Sequence[Obstacle] = (), width_px: int = 0,
                 t_s: float = math.inf) -> ControlOutput:
        """Cruise; once the obstacle is passed, slide back toward the course while that side
        looks free, and turn back to the course heading."""
        c = self.cfg
        vy = yaw_rate = 0.0
        pass_ok = math.isinf(self._return_after_x) or self.x_m >= self._return_after_x
        heading_ok = pass_ok or self.x_m >= self._heading_after_x
        if abs(self.y_m) > ON_COURSE_M:
            self._slide_after_x = max(self._slide_after_x,
                                      self._beside_course(obstacles, width_px))
        passed = self.x_m >= max(self._return_after_x, self._slide_after_x)
        if (heading_ok and abs(self.yaw_rad) > math.radians(2.0)
                and threat.centre < c.off_threshold):
            yaw_rate = -math.copysign(min(c.scan_yaw_rate_radps, 2.0 * abs(self.yaw_rad)),
                                      self.yaw_rad)
        if passed and abs(self.y_m) > ON_COURSE_M:
            # hysteresis: a return begun goes on while that side and the centre stay under
            # on_threshold, so the velocity sent is steady and the stages that need a steady
            # motion (the space stage, the course stage's expansion) keep measuring on the way
            side = threat.left if self.y_m < 0 else threat.right
            limit = c.on_threshold if self._returning else c.off_threshold
            if side >= limit or threat.centre >= limit:
                self._side_seen_t, self._returning = t_s, False
            else:
                self._returning = ((self._returning or t_s - self._side_seen_t >= RETURN_CLEAR_S)
                                   and not self._return_blocked(obstacles, width_px))
            if self._returning:
                vy = -math.copysign(min(c.return_lateral_mps, abs(self.y_m)), self.y_m)
                vy *= math.cos(self.yaw_rad)
        else:
            self._returning = False
        return self._out(Command.FORWARD, Velocity(self._speed_mps(), vy, 0.0, yaw_rate))

    def _beside_course(self, obstacles: Sequence[Obstacle], width_px: int) -> float:
        """How far along x the slide back must wait for what is seen approaching between
        the line of flight and the course: an obstacle off the course (a cell of the space
        stage, a group of tracked points) reached within ``ttc_threat_s`` whose near edge,
        at the depth its time to contact gives, lies within the slide's way (the offset from
        the course and the footprint) is passed ``pass_depth_m`` beyond that depth; ``-inf``
        when nothing is."""
        c = self.cfg
        if width_px <= 0:
            return -math.inf
        toward = -1.0 if self.y_m > 0 else 1.0  # the course's side, left positive
        focal = self._focal_px(width_px)
        reach = abs(self.y_m) + c.footprint_m
        speed = max(self._speed_mps(), 0.2)
        out = -math.inf
        for ob in obstacles:
            if (ob.kind not in ("column", "points") or not ob.approaching
                    or not math.isfinite(ob.ttc_s) or not 0 < ob.ttc_s <= c.ttc_threat_s):
                continue
            x, _, w, _ = ob.bbox_px
            # the box's bearings (left positive); its edge nearest the line of flight
            a = math.atan((width_px / 2.0 - x) / focal)
            b = math.atan((width_px / 2.0 - (x + w)) / focal)
            # in the course side's sense (toward it positive): the nearer and the farther edge
            lo, hi = sorted((a * toward, b * toward))
            if hi <= 0.0:
                continue  # wholly on the other side
            depth = ob.ttc_s * speed
            if depth * math.tan(max(0.0, lo)) <= reach:
                # its near edge's depth along the course (the heading may be turned)
                left = depth * math.tan(max(0.0, lo)) * toward
                along = depth * math.cos(self.yaw_rad) - left * math.sin(self.yaw_rad)
                out = max(out, self.x_m + along + c.pass_depth_m)
        return out

    def _return_blocked(self, obstacles: Sequence[Obstacle], width_px: int) -> bool:
        """Whether something stands in the way of the slide back: a column between straight
        ahead and the slide's direction (and the footprint beyond it, 2 m on) holds an obstacle
        on the course, or something off the course that will be reached within
        ``ttc_threat_s``: a cell of the space stage or a group of tracked points (a parked car,
        a tree, or a low crate below the space stage's strips, that the sector threat leaves
        out because flying straight passes it)."""
        c = self.cfg
        if width_px <= 0 or not obstacles:
            return False
        col = column_threat(obstacles, width_px, ttc_threat_s=c.ttc_threat_s,
                            within_s=c.ttc_threat_s, kinds=("column", "points"))
        edges = np.linspace(0, width_px, COLUMNS + 1)
        mid = np.arctan((width_px / 2.0 - (edges[:-1] + edges[1:]) / 2.0)
                        / self._focal_px(width_px))  # left positive
        reach = math.atan(c.return_lateral_mps / max(self._speed_mps(), 0.2)) \
            + math.atan(c.footprint_m / 2.0)
        toward = -1.0 if self.y_m > 0 else 1.0  # the course's side
        band = (mid * toward >= 0.0) & (mid * toward <= reach)
        return bool((col[band] >= c.off_threshold).any())

    def _stop(self, t_s: float, obstacles: Sequence[Obstacle] = ()) -> ControlOutput:
        self.state = Command.STOP
        self._stop_since, self._yaw_at_stop = t_s, self.yaw_rad
        self._stop_distance_m = self._distance_m(obstacles)
        self._scan_dir, self._scanned = 0.0, 0
        return self._out(Command.STOP, Velocity())

    def _scan(self, threat: Threat, obstacles: Sequence[Obstacle], width_px: int,
              t_s: float) -> ControlOutput:
        """Hover, then turn to look for a way; move on toward it when the centre clears."""
        c = self.cfg
        assert self._stop_since is not None
        if t_s - self._stop_since < c.stop_hover_s:
            return self._out(Command.STOP, Velocity())
        turned = abs(self.yaw_rad - self._yaw_at_stop)
        # what blocked the whole view must leave it, with the footprint beside it
        need = min(math.radians(c.scan_max_deg), math.radians(c.hfov_deg) / 2.0
                   + math.atan(c.footprint_m / self._stop_distance_m))
        if self._scan_dir != 0.0 and turned >= need and threat.centre < c.off_threshold:
            # what blocked the way is at the view's edge now, and the centre is clear: fly on
            # along the new heading (the camera looks where it goes)
            self._stop_since = None
            self._clear_since = None
            self._target_y = None
            depth = self._stop_distance_m * math.cos(self._yaw_at_stop)  # along the course
            self._return_after_x = self.x_m + depth + c.pass_depth_m
            self._heading_after_x = self.x_m + depth
            self._probe_until = t_s + PROBE_S  # blind along the new heading: slowly at first
            return self._out(Command.FORWARD, Velocity(self._speed_mps()))
        limit = math.radians(c.scan_max_deg)
        if self._scan_dir == 0.0:
            self._scan_dir = 1.0 if self.y_m <= 0 else -1.0  # toward the course first
            if abs(threat.left - threat.right) > 0.15:
                self._scan_dir = 1.0 if threat.left < threat.right else -1.0
            if self._passed_side is not None and self.x_m < self._passed_until_x:
                # what the last avoidance passed is beside: turn away from it first
                self._scan_dir = 1.0 if self._passed_side is Command.LEFT else -1.0
            if self.yaw_rad * self._scan_dir >= limit:
                self._scan_dir = -self._scan_dir  # already turned that far: the other way
            self._scanned = 1
        # the bound is from the course's heading, not from where this scan began: a scan that
        # starts where the last one left the heading does not turn the drone round
        if self.yaw_rad * self._scan_dir >= limit:
            if self._scanned >= 2:  # looked both ways: back off a little and start over
                self._scanned, self._scan_dir, self._stop_since = 0, 0.0, t_s
                return self._out(Command.STOP, Velocity(-0.3, 0.0))
            self._scan_dir, self._scanned = -self._scan_dir, self._scanned + 1
        return self._out(Command.STOP, Velocity(0.0, 0.0, 0.0,
                                                self._scan_dir * c.scan_yaw_rate_radps))
