"""What a flight cost, from its path and commands against the run's geometry (the controller
never sees it): the sideways detour and the avoidances, true and false.

* **detour**: the largest distance of the path from the course (the line from the start toward
  the goal, along x), m.
* **avoidance**: a command other than ``forward`` after a ``forward`` one.
* **false avoidance**: one begun while nothing was in the drone's way: no obstacle within
  :data:`LOOKAHEAD_M` ahead along its heading and :data:`MARGIN_M` beyond its radius to
  either side, now or (moving obstacles) within the next :data:`LOOKAHEAD_S`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from looming.sim.scenario import Scenario, randomize
from looming.sim.world import Body

LOOKAHEAD_M = 5.0  # at 1 m/s, 5 s: past what an avoidance that late still needs
LOOKAHEAD_S = 4.0
MARGIN_M = 0.25


def _in_way(bodies: list[Body], x: float, y: float, yaw: float, half_m: float) -> bool:
    d = np.arange(0.0, LOOKAHEAD_M + 1e-9, 0.1)
    px, py = x + d * math.cos(yaw), y + d * math.sin(yaw)
    return any(float(np.min(b.distance(px, py))) < half_m for b in bodies)


def flight_costs(scenario: Scenario, run: dict[str, Any], seed: int | None = None
                 ) -> dict[str, Any]:
    """``detour_m``, ``avoidances``, ``false_avoidances``, ``distance_m`` (path length) and
    ``obstacles_in_reach`` (those not wholly beyond the goal line) of one run given as
    :meth:`~looming.sim.runner.RunResult.to_json`."""
    path = np.asarray([p[:4] if len(p) >= 4 else [*p[:3], 0.0] for p in run["path"]], float)
    y0 = float(run["start"][1]) if run.get("start") else float(path[0, 2])
    detour = float(np.max(np.abs(path[:, 2] - y0))) if len(path) else 0.0
    distance = float(np.sum(np.hypot(np.diff(path[:, 1]), np.diff(path[:, 2])))) if len(
        path) > 1 else 0.0
    setup = randomize(scenario, int(run["run"]), seed if seed is not None else run["seed"][0])
    specs = setup.obstacles
    half = scenario.drone.radius_m + MARGIN_M
    avoid = false = 0
    prev = "forward"
    for t, cmd in run["commands"]:
        if prev == "forward" and cmd not in ("forward", "script"):
            avoid += 1
            i = int(np.searchsorted(path[:, 0], t, side="right")) - 1
            _, x, y, yaw = path[max(0, i)]
            times = [t] + ([t + k * 0.5 for k in range(1, int(LOOKAHEAD_S / 0.5) + 1)]
                           if any(s.moving for s in specs) else [])
            way = any(_in_way([Body.of(dataclasses.replace(s, position=s.position_at(tt)))
                               for s in specs], x, y, yaw, half) for tt in times)
            false += not way
        prev = cmd
    # obstacles that stand wholly beyond the goal line (a background) cannot be passed
    goal = scenario.drone.goal_x_m
    in_reach = sum(1 for s in specs if _min_x(Body.of(s)) < goal)
    return {"detour_m": round(detour, 3), "avoidances": avoid, "false_avoidances": false,
            "distance_m": round(distance, 3), "obstacles_in_reach": in_reach}


def _min_x(body: Body) -> float:
    if body.radius_m > 0:
        return body.centre[0] - body.radius_m
    return float(body.corners()[:, 0].min())
