"""Closed-loop simulated flights: render -> camera model -> :class:`~looming.Pipeline` ->
velocity command -> dynamics -> collisions, until a collision, the goal line or the time limit.

The pipeline sees only the camera's frames; the controller never reads the geometry. Library
entry: :func:`run` (one or more runs of a scenario, headless) and :func:`fly` (one run).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from looming.config import Config, Mode
from looming.sim.camera import CameraModel
from looming.sim.dynamics import DroneState, Dynamics, check_rates
from looming.sim.render import Renderer
from looming.sim.scenario import Scenario, load, randomize
from looming.sim.world import World
from looming.types import FrameResult, Velocity

log = logging.getLogger(__name__)

#: A policy replacing the pipeline (scripted flights in tests): ``(frame_bgr, t_s) -> Velocity``.
Script = Callable[[np.ndarray, float], Velocity]


@dataclass
class RunResult:
    """One flight. ``path`` rows are ``[t_s, x_m, y_m, yaw_rad]`` per camera frame; ``commands`` rows are
    ``[t_s, command]`` per processed frame."""

    run: int
    seed: list[int]
    success: bool
    end: str  # goal | collision | timeout
    collided_with: str | None
    obstacles_avoided: int
    obstacles_total: int
    time_s: float
    min_clearance_m: float | None
    path: list[list[float]] = field(default_factory=list)
    commands: list[list[Any]] = field(default_factory=list)
    start: list[float] = field(default_factory=list)
    obstacles: list[dict[str, Any]] = field(default_factory=list)
    frames: int = 0

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def fly(scenario: Scenario, run_index: int = 0, seed: int | None = None,
        mode: Mode | str = Mode.PROPOSED, config: Config | None = None,
        script: Script | None = None,
        on_frame: Callable[[np.ndarray, FrameResult | None], None] | None = None,
        on_pose: Callable[[DroneState], None] | None = None) -> RunResult:
    """Fly run ``run_index`` of ``scenario`` (randomised by ``seed``).

    Args:
        scenario: the scene, drone and camera.
        run_index: which randomised instance (start offset, jitter, textures).
        seed: overrides ``[randomize] seed``.
        mode: the pipeline's ablation mode.
        config: pipeline configuration; ``decision.cruise_mps`` is set to ``drone.speed_mps``.
        script: fly this policy instead of the pipeline (tests, baselines).
        on_frame: called with every delivered frame (BGR) and its result (video writers).
        on_pose: called with the drone's true state just before each ``on_frame`` (recorders).
    """
    from looming.perception.pipeline import Pipeline

    setup = randomize(scenario, run_index, seed)
    d, cam = scenario.drone, scenario.camera
    (steps_per_frame,) = check_rates(d.physics_hz, cam.fps)
    cfg = (config or Config()).copy()
    cfg.decision.cruise_mps = d.speed_mps
    pipeline = None if script is not None else Pipeline(cfg, mode)
    rng = np.random.default_rng([setup.seed[0], setup.seed[1], 7])
    camera = CameraModel(cam, rng)
    dyn = Dynamics(d, setup.start, np.random.default_rng([setup.seed[0], setup.seed[1], 11]))
    world = World(setup.obstacles, d.radius_m)
    path: list[list[float]] = []
    commands: list[list[Any]] = []
    history: list[tuple[float, ...]] = []  # t, x, y, z, yaw, pitch, roll per step
    end, hit, t, step, frames = "timeout", None, 0.0, 0, 0
    renderer = Renderer(cam, scenario.scene, setup.obstacles, setup.texture_seed,
                        setup.light_azimuth_deg)
    try:
        st = dyn.state
        history.append((0.0, st.x, st.y, st.z, st.yaw, st.pitch, st.roll))
        max_steps = int(math.ceil(d.max_time_s * d.physics_hz))
        while step <= max_steps:
            if step % steps_per_frame == 0:
                images = [renderer.render_pose(camera.shaken(_pose_at(history, t - dt_back),
                                                             t - dt_back), t - dt_back)
                          for dt_back in camera.exposure_offsets_s()]
                delivered = camera.capture(images, t)
                path.append([round(t, 4), round(st.x, 4), round(st.y, 4), round(st.yaw, 4)])
                if delivered is not None:
                    image, t_cap = delivered
                    result = None
                    if script is not None:
                        velocity = script(image, t_cap)
                        commands.append([round(t, 4), "script"])
                    else:
                        assert pipeline is not None
                        result = pipeline.process(image, t_cap, frames)
                        velocity = result.velocity
                        commands.append([round(t, 4), result.command.value])
                    dyn.set_command(velocity)
                    if on_pose is not None:
                        on_pose(st)
                    if on_frame is not None:
                        on_frame(image, result)
                    frames += 1
            st = dyn.step()
            step += 1
            t = step / d.physics_hz
            history.append((t, st.x, st.y, st.z, st.yaw, st.pitch, st.roll))
            if len(history) > 4 * steps_per_frame:
                history.pop(0)
            hit = world.step(st.x, st.y, st.z, t)
            if hit is not None:
                end = "collision"
                break
            if st.x >= d.goal_x_m:
                end = "goal"
                break
    finally:
        renderer.close()
    path.append([round(t, 4), round(st.x, 4), round(st.y, 4), round(st.yaw, 4)])
    passed = [p and (hit != b.name) for p, b in zip(world.passed, world.bodies, strict=True)]
    return RunResult(
        run=run_index, seed=list(setup.seed), success=end == "goal", end=end, collided_with=hit,
        obstacles_avoided=int(sum(passed)), obstacles_total=len(world.bodies),
        time_s=round(t, 4),
        min_clearance_m=(round(world.min_clearance_m, 4)
                         if math.isfinite(world.min_clearance_m) else None),
        path=path, commands=commands, start=list(setup.start),
        obstacles=[{"name": o.name, "kind": o.kind, "position": list(o.position),
                    "radius_m": o.radius_m, "size_m": list(o.size_m), "yaw_deg": o.yaw_deg,
                    "height_m": o.height_m} for o in setup.obstacles],
        frames=frames,
    )


def _pose_at(history: list[tuple[float, ...]], t: float) -> tuple[float, ...]:
    """The pose ``(x, y, z, yaw, pitch, roll)`` at time ``t`` from the recent physics steps
    (the nearest earlier one)."""
    for row in reversed(history):
        if row[0] <= t + 1e-9:
            return row[1:]
    return history[0][1:]


def run(scenario: Scenario | str | Path = "single-tree", runs: int = 1, seed: int | None = None,
        mode: Mode | str = Mode.PROPOSED, config: Config | None = None,
        script: Script | None = None, progress: Callable[[RunResult], None] | None = None,
        **overrides: dict[str, Any]) -> list[RunResult]:
    """Fly ``runs`` runs of a scenario headless and return their results.

    ``scenario`` is a :class:`Scenario`, a built-in name or a TOML path; keyword tables
    (``drone={...}``, ``camera={...}``, ``scene={...}``, ``randomize={...}``) override its keys.
    """
    sc = scenario if isinstance(scenario, Scenario) else load(scenario)
    if overrides:
        sc = sc.with_overrides(**overrides)
    out = []
    for k in range(runs):
        res = fly(sc, k, seed, mode, config, script)
        log.info("run %d: %s (%s), avoided %d/%d", k, res.end, res.collided_with,
                 res.obstacles_avoided, res.obstacles_total)
        out.append(res)
        if progress is not None:
            progress(res)
    return out


def summary_of(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Totals over runs given as :meth:`RunResult.to_json` dictionaries."""
    return {
        "runs": len(results),
        "successes": sum(r["success"] for r in results),
        "obstacles_avoided": sum(r["obstacles_avoided"] for r in results),
        "obstacles_total": sum(r["obstacles_total"] for r in results),
        "collisions": sum(r["end"] == "collision" for r in results),
        "timeouts": sum(r["end"] == "timeout" for r in results),
    }
