"""Closed-loop simulated flights: the simulator's camera (render -> camera model -> faults) is
the flight loop's source, its dynamics the vehicle, and the flight goes through the same loop as a
real drone's (pipeline -> controller -> fail-safe -> clamp), in simulated time, until a collision,
the goal line, the time limit or a fail-safe landing.

The pipeline sees only the camera's frames; the controller never reads the geometry. Library
entry: :func:`run` (one or more runs of a scenario, headless) and :func:`fly` (one run).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from looming.config import Config, Mode
from looming.flight.clock import SimClock
from looming.sim.camera import CameraModel, SimCamera
from looming.sim.dynamics import DroneState, Dynamics, SimVehicle, check_rates
from looming.sim.faults import Faults, InjectedFault
from looming.sim.render import Renderer
from looming.sim.scenario import Scenario, load, randomize
from looming.sim.world import World
from looming.types import Attitude, Command, ControlOutput, FrameResult, Threat, Velocity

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
    failsafe: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


class _Scripted:
    """A scripted policy in the pipeline's place: its velocity is the decision (``command``
    ``script`` in the run's log)."""

    mode = Mode.PROPOSED

    def __init__(self, script: Script) -> None:
        self.script = script

    def process(self, image: np.ndarray, t_s: float, frame: int,
                attitude: Attitude | None = None) -> FrameResult:
        empty = np.zeros((0, 2), np.float32)
        velocity = self.script(image, t_s)
        return FrameResult(frame, t_s, None, empty, empty, np.zeros(0, bool), empty, (), (),
                           Threat(), ControlOutput(Command.FORWARD, velocity))


class _FaultyPipeline:
    """The pipeline, raising :class:`~looming.sim.faults.InjectedFault` while a ``pipeline``
    fault hits."""

    def __init__(self, pipeline: Any, faults: Faults, clock: SimClock) -> None:
        self.pipeline, self.faults, self.clock = pipeline, faults, clock
        self.mode = pipeline.mode

    def process(self, image: np.ndarray, t_s: float, frame: int,
                attitude: Attitude | None = None) -> FrameResult:
        if self.faults.active("pipeline", self.clock.now()):
            raise InjectedFault(f"injected pipeline fault at t={self.clock.now():.3f} s")
        return self.pipeline.process(image, t_s, frame, attitude)


def fly(scenario: Scenario, run_index: int = 0, seed: int | None = None,
        mode: Mode | str = Mode.PROPOSED, config: Config | None = None,
        script: Script | None = None,
        on_frame: Callable[[np.ndarray, FrameResult | None], None] | None = None,
        duration_s: float | None = None,
        on_pose: Callable[[DroneState], None] | None = None,
        observers: Sequence[Callable[[Any], None]] = ()) -> RunResult:
    """Fly run ``run_index`` of ``scenario`` (randomised by ``seed``) through the flight loop
    (:class:`~looming.flight.loop.FlightLoop`, its fail-safe included) in simulated time.

    The scenario's camera is the loop's source (:class:`~looming.sim.camera.SimCamera`), its
    dynamics the vehicle (:class:`~looming.sim.dynamics.SimVehicle`); the physics steps on the
    loop's :class:`~looming.flight.clock.SimClock`. The flight ends at a collision, the goal line,
    the time limit, or on the ground after a fail-safe landing (``end`` ``landed``).

    Args:
        scenario: the scene, drone and camera (and its ``[[faults]]``).
        run_index: which randomised instance (start offset, jitter, textures).
        seed: overrides ``[randomize] seed``.
        mode: the pipeline's ablation mode.
        config: pipeline configuration; ``decision.cruise_mps`` is set to ``drone.speed_mps``.
        script: fly this policy instead of the pipeline (tests, baselines).
        on_frame: called with every delivered frame (BGR) and its result (video writers;
            ``None`` when the frame was not processed).
        duration_s: the loop lands after this long, like ``looming fly --duration``.
        on_pose: called with the drone's true state just before each ``on_frame`` (recorders).
        observers: more output sinks of the flight loop (recorders), after ``on_pose`` and
            ``on_frame``: each gets every ``FrameEvent`` (what was sent, the fail-safe).
    """
    from looming.flight.loop import FlightLoop, FrameEvent
    from looming.perception.pipeline import Pipeline

    setup = randomize(scenario, run_index, seed)
    d, cam = scenario.drone, scenario.camera
    (steps_per_frame,) = check_rates(d.physics_hz, cam.fps)
    cfg = (config or Config()).copy()
    cfg.decision.cruise_mps = d.speed_mps
    cfg.decision.hfov_deg = cam.hfov_deg
    faults = Faults(scenario.faults, np.random.default_rng([setup.seed[0], setup.seed[1], 13]))
    rng = np.random.default_rng([setup.seed[0], setup.seed[1], 7])
    dyn = Dynamics(d, setup.start, np.random.default_rng([setup.seed[0], setup.seed[1], 11]))
    vehicle = SimVehicle(dyn, faults, history=4 * steps_per_frame + 1)
    world = World(setup.obstacles, d.radius_m)
    path: list[list[float]] = []
    commands: list[list[Any]] = []
    max_steps = int(math.ceil(d.max_time_s * d.physics_hz))
    ending: dict[str, Any] = {"end": "timeout", "hit": None}
    renderer = Renderer(cam, scenario.scene, setup.obstacles, setup.texture_seed,
                        setup.light_azimuth_deg)
    loop: FlightLoop | None = None

    def physics(t: float) -> None:  # one step of the world, on the loop's clock
        st = vehicle.step(t)
        hit = world.step(st.x, st.y, st.z, t)
        end = ("collision" if hit is not None else "goal" if st.x >= d.goal_x_m
               else "landed" if vehicle.landing and st.z <= 0.0
               else "timeout" if clock.steps > max_steps else None)
        if end is None and clock.steps % steps_per_frame == 0:
            path.append([round(t, 4), round(st.x, 4), round(st.y, 4), round(st.yaw, 4)])
        if end is not None:
            ending.update(end=end, hit=hit, done=True)
            if loop is not None:
                loop.stop(end)

    clock = SimClock(d.physics_hz, physics)
    camera = SimCamera(CameraModel(cam, rng), renderer.render_pose, vehicle.pose_at, steps_per_frame,
                       clock.step_s, faults, scenario.name)
    pipeline: Any = (_Scripted(script) if script is not None else Pipeline(cfg, mode))
    if faults.has("pipeline"):
        pipeline = _FaultyPipeline(pipeline, faults, clock)

    def log_frame(event: FrameEvent) -> None:
        t = round(event.t_s, 4)
        if event.result is None:
            commands.append([t, event.safe.control.command.value])
        else:
            commands.append([t, "script" if script is not None else event.result.command.value])
        if on_pose is not None:
            on_pose(dyn.state)
        if on_frame is not None:
            assert event.frame.image is not None
            on_frame(event.frame.image, event.result)

    loop = FlightLoop(pipeline, camera, vehicle, cfg, None, clock=clock, takeoff=False,
                      handle_signals=False, observers=[log_frame, *observers],
                      duration_s=duration_s)
    st = dyn.state
    path.append([0.0, round(st.x, 4), round(st.y, 4), round(st.yaw, 4)])
    try:
        summary = loop.run()["flight"]
        while not ending.get("done"):  # a fail-safe landing: down to the ground
            clock.step()
    finally:
        renderer.close()
    st = dyn.state
    t = clock.now()
    hit = ending["hit"]
    path.append([round(t, 4), round(st.x, 4), round(st.y, 4), round(st.yaw, 4)])
    passed = [p and (hit != b.name) for p, b in zip(world.passed, world.bodies, strict=True)]
    return RunResult(
        run=run_index, seed=list(setup.seed), success=ending["end"] == "goal", end=ending["end"],
        collided_with=hit,
        obstacles_avoided=int(sum(passed)), obstacles_total=len(world.bodies),
        time_s=round(t, 4),
        min_clearance_m=(round(world.min_clearance_m, 4)
                         if math.isfinite(world.min_clearance_m) else None),
        path=path, commands=commands, start=list(setup.start),
        obstacles=[{"name": o.name, "kind": o.kind, "position": list(o.position),
                    "radius_m": o.radius_m, "size_m": list(o.size_m), "yaw_deg": o.yaw_deg,
                    "height_m": o.height_m} for o in setup.obstacles],
        frames=camera.delivered,
        failsafe={"health": summary["health"], "first_fault": summary["first_fault"],
                  "health_changes": summary["health_changes"],
                  "received": [[t, v.as_list()] for t, v in vehicle.received],
                  "land_reason": summary["land_reason"], "landed_at_s": summary["landed_at_s"],
                  "perception_errors": summary["perception_errors"],
                  "repeated_frames": summary["repeated_frames"],
                  "blank_frames": summary["blank_frames"], "camera_dropped": camera.dropped,
                  "fault_hits": dict(faults.hits)},
    )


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
