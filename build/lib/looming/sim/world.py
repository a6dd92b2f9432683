"""Analytic world: obstacles as vertical cylinders (trees, poles, signs, people) and oriented
boxes (cars, boxes, walls, buildings, hedges), some of them moving along a path; the drone as a circle of ``radius_m`` in the horizontal plane at its altitude.

Clearance is the distance between the drone's circle and the obstacle's footprint (negative when
they overlap); an obstacle is hit when the clearance is <= 0 and the drone flies below its top.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from looming.sim.scenario import ROUND_KINDS, ObstacleSpec


@dataclass(frozen=True)
class Body:
    """An obstacle's footprint and height.

    Attributes:
        name: its name (``tree 1``, ``car 2``...).
        kind: one of :data:`~looming.sim.scenario.OBSTACLE_KINDS`.
        centre: ``(x, y)`` m.
        radius_m: cylinder radius (trees), 0 for boxes.
        half_size: ``(half length, half width)`` of a box, m.
        yaw_rad: box orientation, rad.
        height_m: top above the ground, m.
    """

    name: str
    kind: str
    centre: tuple[float, float]
    radius_m: float
    half_size: tuple[float, float]
    yaw_rad: float
    height_m: float

    @staticmethod
    def of(spec: ObstacleSpec) -> Body:
        if spec.kind in ROUND_KINDS:
            return Body(spec.name, spec.kind, spec.position, spec.radius_m, (0.0, 0.0), 0.0,
                        spec.height_m)
        length, width, height = spec.size_m
        return Body(spec.name, spec.kind, spec.position, 0.0, (length / 2, width / 2),
                    math.radians(spec.yaw_deg), height)

    def distance(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Distance from points to the footprint's boundary (negative inside), m."""
        dx = np.asarray(x, float) - self.centre[0]
        dy = np.asarray(y, float) - self.centre[1]
        if self.radius_m > 0:
            return np.hypot(dx, dy) - self.radius_m
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        u, v = c * dx + s * dy, -s * dx + c * dy  # into the box frame
        qx, qy = np.abs(u) - self.half_size[0], np.abs(v) - self.half_size[1]
        outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
        inside = np.minimum(np.maximum(qx, qy), 0.0)
        return outside + inside

    @property
    def max_x_m(self) -> float:
        """The farthest x of the footprint (the drone has passed it beyond this)."""
        if self.radius_m > 0:
            return self.centre[0] + self.radius_m
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        hx, hy = self.half_size
        return self.centre[0] + abs(c) * hx + abs(s) * hy

    def corners(self) -> np.ndarray:
        """``(4, 2)`` footprint corners of a box, m (empty for cylinders)."""
        if self.radius_m > 0:
            return np.empty((0, 2))
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        hx, hy = self.half_size
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.asarray(self.centre)


class World:
    """The obstacles of one run, with collision and progress bookkeeping."""

    def __init__(self, obstacles: tuple[ObstacleSpec, ...], drone_radius_m: float) -> None:
        self.specs = obstacles
        self.bodies = [Body.of(o) for o in obstacles]
        self.radius_m = drone_radius_m
        self.min_clearance_m = math.inf
        self.passed = [False] * len(self.bodies)

    def clearances(self, x: float, y: float) -> np.ndarray:
        """``(K,)`` clearance to each obstacle of a drone centred at ``(x, y)``, m."""
        return np.array([float(b.distance(x, y)) for b in self.bodies]) - self.radius_m

    def move_to(self, t_s: float) -> None:
        """Put the moving obstacles where they are ``t_s`` into the flight."""
        for i, spec in enumerate(self.specs):
            if spec.moving:
                self.bodies[i] = dataclasses.replace(self.bodies[i], centre=spec.position_at(t_s))

    def step(self, x: float, y: float, z: float, t_s: float = 0.0) -> str | None:
        """Update the clearance and passes at a drone position ``t_s`` into the flight; the name
        of what it hit, or None."""
        if not self.bodies:
            return None
        self.move_to(t_s)
        clear = self.clearances(x, y)
        below = np.array([z - self.radius_m < b.height_m for b in self.bodies])
        active = np.where(below, clear, np.inf)
        self.min_clearance_m = min(self.min_clearance_m, float(active.min()))
        for i, b in enumerate(self.bodies):
            if x - self.radius_m > b.max_x_m:
                self.passed[i] = True
        hit = np.flatnonzero(active <= 0.0)
        return self.bodies[int(hit[0])].name if hit.size else None
