"""``looming sim SCENARIO``: closed-loop simulated flights with the pipeline deciding."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from looming._cli.common import add_config_options, config_from_args, number
from looming._cli.record_options import (
    add_record_options,
    finish_recording,
    per_run,
    start_recording,
)

#: what ``looming sim`` writes; an earlier run's files are removed first.
SIM_OUTPUTS = ("results.json", "paths.png", "run_*.mp4")
#: ``--seed`` range (numpy's seed sequences take non-negative integers).
MAX_SEED = 2**32 - 1
#: free space below which ``looming sim`` stops (besides twice the size of results.json).
MARGIN_BYTES = 1 << 20

ORDER = 20
HELP = "fly the pipeline in the simulator (a scenario .toml or single-tree, two-trees, two-cars)"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario file (.toml) or built-in name: single-tree, "
                   "two-trees, two-cars")
    p.add_argument("--runs", type=number(1, 100000, integer=True), default=1, metavar="N",
                   help="number of runs (default 1)")
    p.add_argument("--seed", type=number(0, MAX_SEED, integer=True), default=None, metavar="S",
                   help=f"randomisation seed, 0 to {MAX_SEED} (default: the scenario's "
                        "[randomize] seed)")
    p.add_argument("--out", default="out/sim", metavar="DIR", help="output folder (default out/sim)")
    p.add_argument("--video", action="store_true", help="write DIR/run_K.mp4 with the overlays")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_options(p, flight=True)
    add_record_options(p, runs=True)


def _scene(sc: Any, k: int, seed: int | None) -> Any:
    """The obstacles of run ``k`` (as :func:`looming.sim.runner.fly` randomises them) and the
    goal line, for the recorders' 3-D scene (moving obstacles at their start)."""
    import math

    from looming.record import Scene, SceneObject
    from looming.sim.scenario import randomize

    objects = []
    for ob in randomize(sc, k, seed).obstacles:
        size = ((2 * ob.radius_m, 2 * ob.radius_m, ob.height_m) if ob.kind == "tree"
                else tuple(ob.size_m))
        objects.append(SceneObject(ob.name, ob.kind, tuple(ob.position), size,  # type: ignore[arg-type]
                                   math.radians(ob.yaw_deg)))
    return Scene(tuple(objects), sc.drone.goal_x_m, sc.name)


def _recording_hooks(bg: Any, centre_width: float) -> tuple[Any, Any]:
    """``(on_pose, observer)`` for :func:`looming.sim.runner.fly`: each processed frame goes to
    the recorders with what was sent after it and the drone's true pose then."""
    from looming.record import Pose
    from looming.record.observer import RecordingObserver

    state: dict[str, Any] = {}

    def on_pose(st: Any) -> None:
        state["pose"] = Pose(st.x, st.y, st.z, st.yaw, st.pitch, st.roll)

    return on_pose, RecordingObserver(bg, pose=lambda _t: state.get("pose"),
                                      centre_width=centre_width)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from looming.errors import LoomingError, OutputError, Stopped, ended_by
    from looming.outputs import DiskGuard, prepare_dir, write_json
    from looming.sim import runner
    from looming.sim.plots import paths_png
    from looming.sim.scenario import load
    from looming.sim.video import VideoWriter

    cfg, mode = config_from_args(args)
    sc = load(args.scenario)
    out = prepare_dir(args.out, SIM_OUTPUTS)
    results: list[dict[str, Any]] = []

    def doc(ended: str, error: str = "") -> dict[str, Any]:
        d = {"scenario": sc.name, "mode": mode.value, "seed": args.seed, "ended": ended,
             "config": args.config, "set": list(args.overrides),
             "strategy": cfg.decision.strategy, "space": cfg.space.enabled,
             "runs_requested": args.runs, "summary": runner.summary_of(results),
             "runs": results}
        if error:
            d["error"] = error
        return d

    bar = tqdm(total=args.runs, desc=f"sim {sc.name} ({mode.value})", unit="run",
               disable=args.no_progress)
    failure: BaseException | None = None
    # the outputs must still fit when the disk fills up: results.json (replaced whole, so twice
    # its size), paths.png and a video's index
    guard = DiskGuard(out)
    try:
        write_json(out / "results.json", doc("running"))
        for k in range(args.runs):
            guard.margin_bytes = MARGIN_BYTES + 2 * (out / "results.json").stat().st_size
            guard.check(f"{len(results)} runs")
            writer = (VideoWriter(out / f"run_{k}.mp4", sc.camera.fps, guard) if args.video
                      else None)
            # simulated time waits for the recorders: every frame is recorded
            recording = start_recording(per_run(args, k, args.runs), lossless=True,
                                        config=cfg, mode=mode.value, scenario=sc.name,
                                        run=str(k))
            try:
                on_pose, observers = None, []
                if recording is not None:
                    recording.scene(_scene(sc, k, args.seed))
                    on_pose, observer = _recording_hooks(recording, cfg.decision.centre_width)
                    observers.append(observer)
                res = runner.fly(sc, k, args.seed, mode, cfg, on_frame=writer, on_pose=on_pose,
                                 observers=observers)
            finally:
                if writer is not None:
                    writer.close()
                finish_recording(recording, None)
            results.append(res.to_json())
            if writer is not None:
                results[-1]["video_frames"] = writer.frames
            # after every run: a stop, a crash or kill -9 keeps the runs that finished
            write_json(out / "results.json", doc("running"))
            if writer is not None and writer.error is not None:  # the disk is filling up
                raise writer.error
            bar.update(1)
            bar.set_postfix_str(f"run {k}: {res.end}")
    except BaseException as exc:
        failure = exc
        if not isinstance(exc, Stopped):
            raise
    finally:
        bar.close()
        error = str(failure) if isinstance(failure, LoomingError) else ""
        try:
            write_json(out / "results.json", doc(ended_by(failure), error))
            if results:
                paths_png(out / "paths.png", sc, results, f"{sc.name}, {mode.value}")
        except OutputError:
            if failure is None:
                raise
    if isinstance(failure, Stopped):
        print(f"looming: stopped by {failure.signame} during run {len(results)}; kept the "
              f"{len(results)} finished runs in {out / 'results.json'} (ended: "
              f"{failure.signame})" + (f" and the videos in {out}" if args.video else ""),
              file=sys.stderr)
        return failure.exit_code
    for r in results:
        what = r["end"] + (f" with {r['collided_with']}" if r["collided_with"] else "")
        clear = r["min_clearance_m"]
        print(f"run {r['run']}: {what} after {r['time_s']:.1f} s, avoided "
              f"{r['obstacles_avoided']}/{r['obstacles_total']}, min clearance "
              f"{'-' if clear is None else f'{clear:.2f} m'}")
    s = runner.summary_of(results)
    print(f"{s['successes']}/{s['runs']} runs reached the goal; obstacles avoided "
          f"{s['obstacles_avoided']}/{s['obstacles_total']} (controller "
          f"{cfg.decision.strategy}, space stage {'on' if cfg.space.enabled else 'off'}; "
          f"--config {args.config})")
    print(f"results: {out / 'results.json'}")
    print(f"path plot: {out / 'paths.png'}")
    if args.video:
        print(f"onboard video: {out / 'run_0.mp4'}" + (" ..." if args.runs > 1 else ""))
    return 0
