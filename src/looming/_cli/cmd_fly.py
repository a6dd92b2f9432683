"""``looming fly --vehicle NAME --connect ADDRESS``: fly a drone with the obstacle detector."""

from __future__ import annotations

import argparse
import sys

from looming._cli.common import add_config_options, config_from_args, number
from looming._cli.record_options import add_record_options, finish_recording, start_recording
from looming.flight.loop import MAX_DURATION_S, MIN_DURATION_S
from looming.vehicles.registry import VEHICLES

ORDER = 20
HELP = "fly a drone (tello, mavlink, ardrone) with the obstacle detector in the loop"


def register(p: argparse.ArgumentParser) -> None:
    listing = "; ".join(f"{name}: {entry[3]}" for name, entry in sorted(VEHICLES.items()))
    p.add_argument("--vehicle", required=True, metavar="NAME", help=f"the vehicle ({listing})")
    p.add_argument("--connect", required=True, metavar="ADDRESS",
                   help="where the vehicle is: 192.168.10.1 (tello), udpin:0.0.0.0:14540 "
                        "(mavlink), 192.168.1.1 (ardrone)")
    p.add_argument("--source", default=None,
                   help="frames from a video file, image folder, stream URL or cam:N instead of "
                        "the vehicle's own camera (mavlink needs one)")
    p.add_argument("--out", default="flight", metavar="DIR",
                   help="output folder for frames.jsonl, sent.jsonl, summary.json (default: flight)")
    p.add_argument("--dry-run", action="store_true",
                   help="send nothing (no take-off); log what would have been sent")
    p.add_argument("--duration", type=number(MIN_DURATION_S, MAX_DURATION_S, unit="s"),
                   default=None, metavar="S",
                   help=f"land after S seconds in the air ({MIN_DURATION_S:g} to "
                        f"{MAX_DURATION_S:g} s)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_options(p, flight=True)
    add_record_options(p)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from looming.fly import fly

    cfg, mode = config_from_args(args)
    bar = tqdm(unit="frame", desc=f"{args.vehicle}{' (dry run)' if args.dry_run else ''}",
               file=sys.stderr, disable=args.no_progress or None)

    def tick(result, safe) -> None:  # type: ignore[no-untyped-def]
        bar.update(1)
        bar.set_postfix_str(f"{safe.control.command.value} {safe.health.value}", refresh=False)

    # a flight never waits for its recorders: they drop frames when they fall behind
    recording = start_recording(args, lossless=False, config=cfg, mode=mode.value,
                                vehicle=args.vehicle, source=args.source or "the vehicle's camera")
    observers = []
    if recording is not None:
        from looming.record.observer import RecordingObserver

        observers.append(RecordingObserver(recording, centre_width=cfg.decision.centre_width))
    try:
        summary = fly(args.vehicle, args.connect, args.source, args.out, cfg, mode,
                      dry_run=args.dry_run, duration_s=args.duration, on_frame=tick,
                      observers=observers)
    finally:
        bar.close()
        finish_recording(recording, args.out)
    f = summary["flight"]
    print(f"{summary['processed']} frames ({f['dropped_frames']} dropped by latest-frame, "
          f"{f['perception_errors']} pipeline errors); sent {f['sent']} (re-sent at "
          f"{f['command_rate_hz']} Hz){' (dry run: nothing sent)' if f['dry_run'] else ''}")
    if f["first_fault"]:
        ff = f["first_fault"]
        print(f"first fail-safe action: {ff['health']} ({ff['reason']}) at t={ff['t_s']} s")
    av = summary["first_avoid"]
    if av:
        print(f"first avoidance command: {av['command']} at frame {av['frame']} (t={av['t_s']} s)")
    print(f"landed: {f['land_reason']}" + (f" (land command failed: {f['land_error']})"
                                           if f["land_error"] else ""))
    print(f"wrote {args.out}/frames.jsonl, {args.out}/sent.jsonl, {args.out}/summary.json")
    if f["refused_frames"]:  # frames of a size looming does not take: no decision from them
        print(f"looming: error: {f['refused']} ({f['refused_frames']} such frames, no command "
              "from any: the vehicle hovered, then landed)", file=sys.stderr)
        return 2
    return 1 if f["land_error"] else 0
