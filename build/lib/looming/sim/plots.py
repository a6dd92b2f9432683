"""Top-view plot of a scenario's runs, like the thesis's flight-path figures (5.9-5.20)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from looming.sim.scenario import ObstacleSpec, Scenario  # noqa: E402
from looming.sim.world import Body  # noqa: E402


def _draw_obstacle(ax: Any, ob: dict[str, Any], alpha: float) -> None:
    spec = ObstacleSpec(kind=ob["kind"], position=tuple(ob["position"]), radius_m=ob["radius_m"],
                        height_m=ob["height_m"], size_m=tuple(ob["size_m"]),
                        yaw_deg=ob["yaw_deg"], name=ob["name"])
    body = Body.of(spec)
    # plotted with y to the left: horizontal axis -y, vertical axis x (the flight goes up)
    patch: Circle | Polygon
    if body.radius_m > 0:
        patch = Circle((-body.centre[1], body.centre[0]), body.radius_m, color="saddlebrown",
                       alpha=alpha)
    else:
        c = body.corners()
        patch = Polygon(list(zip(-c[:, 1], c[:, 0], strict=True)), closed=True,
                        color="dimgray", alpha=alpha)
    ax.add_patch(patch)


def paths_png(path: str | Path, scenario: Scenario, runs: list[dict[str, Any]],
              title: str | None = None) -> Path:
    """Write a top view: obstacles to scale (each run's jittered position, faint), the start and
    goal line, and every run's path in its own colour (a cross where it collided)."""
    fig, ax = plt.subplots(figsize=(5.0, 6.5), dpi=110)
    colours = plt.get_cmap("tab10")
    for r in runs:
        for ob in r["obstacles"]:
            _draw_obstacle(ax, ob, 0.35 if len(runs) > 1 else 0.8)
    for k, r in enumerate(runs):
        xs = [p[1] for p in r["path"]]
        ys = [-p[2] for p in r["path"]]
        label = f"run {r['run']}: {r['end']}"
        ax.plot(ys, xs, color=colours(k % 10), lw=1.6, label=label)
        if r["end"] == "collision":
            ax.plot(ys[-1], xs[-1], "x", color=colours(k % 10), ms=10, mew=2.5)
    d = scenario.drone
    ax.axhline(d.goal_x_m, color="green", ls="--", lw=1)
    ax.text(0, d.goal_x_m + 0.2, "goal", color="green", ha="center", fontsize=8)
    ax.plot(-d.start[1], d.start[0], "k^", ms=7)
    ax.set_aspect("equal")
    ax.set_xlabel("y (m, right of the start to the right)")
    ax.set_ylabel("x (m, forward)")
    all_y = [-p[2] for r in runs for p in r["path"]] + [-3.0, 3.0]
    ax.set_xlim(max(-12.0, min(all_y) - 1.0), min(12.0, max(all_y) + 1.0))
    ax.set_ylim(d.start[0] - 1.0, d.goal_x_m + 1.0)
    ax.set_title(title or scenario.name, fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out)
    plt.close(fig)
    return out
