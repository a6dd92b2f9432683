"""``looming run SOURCE``: the pipeline on a video file, an image folder, a camera or a bag."""

from __future__ import annotations

import argparse
import sys

from looming._cli.common import add_config_options, config_from_args, kept, number
from looming._cli.record_options import add_record_options, finish_recording, start_recording

ORDER = 10
HELP = "run the obstacle detector on a video file, image folder, camera (cam:N) or ROS bag"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", help="video file, image folder, cam:N, .bag/.mcap/ROS 2 bag folder, "
                   "or synthetic (a generated approach clip)")
    add_config_options(p)
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default: out)")
    p.add_argument("--max-frames", type=number(1, 10**9, integer=True), default=None,
                   metavar="N", help="stop after N frames")
    p.add_argument("--no-video", action="store_true", help="do not write annotated.mp4")
    p.add_argument("--topic", default=None, help="image topic, for bags")
    p.add_argument("--imu-topic", default=None, metavar="TOPIC",
                   help="a bag's sensor_msgs/Imu topic: its orientation at each frame's stamp is "
                   "the camera's attitude (the rotation is then taken from it, not the image)")
    p.add_argument("--fps", type=number(0.1, 1000.0, unit="fps"), default=None, metavar="F",
                   help="frame rate of an image folder (default 30): image N is at "
                   "(N - first N) / F s, as in `looming eval collision --fps`")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_record_options(p)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from looming import runner
    from looming.errors import Stopped
    from looming.perception.pipeline import Pipeline
    from looming.sources.files import open_source

    cfg, mode = config_from_args(args)
    pipeline = Pipeline(cfg, mode)
    source = open_source(args.source, topic=args.topic, fps=args.fps, imu_topic=args.imu_topic)
    total = source.length
    if args.max_frames is not None and total is not None:
        total = min(total, args.max_frames)
    bar = tqdm(total=total, unit="frame", desc=source.name, file=sys.stderr,
               disable=args.no_progress or source.live or None)

    def tick(frame, result) -> None:  # type: ignore[no-untyped-def]
        bar.update(1)
        bar.set_postfix_str(result.control.command.value, refresh=False)

    observer = None
    try:
        # a file waits for the recorders (every frame is kept); a camera does not
        recording = start_recording(args, lossless=not source.live, config=cfg,
                                    mode=mode.value, source=source.name)
    except BaseException:
        source.close()
        raise
    if recording is not None:
        from looming.record import FrameRecord

        centre_width = cfg.decision.centre_width

        def observer(frame, result, record) -> None:  # type: ignore[no-untyped-def]
            recording.submit(FrameRecord(frame.image.copy(), result, risk=record.get("risk"),
                                         centre_width=centre_width))

    try:
        summary = runner.run(pipeline, source, args.out, video=not args.no_video,
                             max_frames=args.max_frames, on_frame=tick, observer=observer)
    except Stopped as exc:
        bar.close()
        print(f"looming: stopped by {exc.signame}; {kept(args.out, runner.RUN_OUTPUTS)}",
              file=sys.stderr)
        return exc.exit_code
    finally:
        bar.close()
        finish_recording(recording, args.out)
    print(f"{summary['processed']} frames ({summary['skipped_frames']} skipped), "
          f"{summary['fps']} fps median; commands {summary['commands']}")
    fa = summary["first_approaching"]
    if fa:
        print(f"first approaching obstacle: frame {fa['frame']} (t={fa['t_s']} s), "
              f"time to contact {fa['ttc_s']} s, at x={fa['centre'][0]} px")
    av = summary["first_avoid"]
    if av:
        print(f"first avoidance command: {av['command']} at frame {av['frame']} (t={av['t_s']} s)")
    print(f"wrote {args.out}/frames.jsonl, {args.out}/summary.json"
          + ("" if args.no_video else f", {args.out}/annotated.mp4"))
    hint = course_hint(summary["commands"], cfg.course.enabled)
    if hint:
        print(hint)
    return 0


#: with the course stage off, a run of at least HINT_MIN_FRAMES frames whose commands avoid on
#: more than HINT_AVOID_SHARE of them gets a hint: the thesis's decision on a camera moving
#: through the world alarms on what it passes (docs/eval.md: 46 % of the clear frames of the
#: real collision sequences).
HINT_AVOID_SHARE = 0.5
HINT_MIN_FRAMES = 60


def course_hint(commands: dict[str, int], course_on: bool) -> str | None:
    """The hint to turn the course stage on after a run that avoided on most frames, or ``None``."""
    n = sum(commands.values())
    avoid = n - commands.get("forward", 0)
    if course_on or n < HINT_MIN_FRAMES or avoid <= HINT_AVOID_SHARE * n:
        return None
    return (f"note: {100.0 * avoid / n:.0f} % of the frames were avoidance commands with the "
            "course stage off; on footage from a camera moving through the world, the defaults "
            "(or --set course.enabled=true) keep only what lies on the collision course "
            "(docs/pipeline.md)")
