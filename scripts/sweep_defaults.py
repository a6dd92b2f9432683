#!/usr/bin/env python3
"""Measure the choices the thesis leaves open, on footage everyone has: the synthetic approach
scenes (true time to contact known) and, when present, ../shared/data/looming-bottle.

    python scripts/sweep_defaults.py                     # the default sweep
    python scripts/sweep_defaults.py clustering.d_theta_px=15,30,60

For each value it prints: synthetic scenes (left / centre / right / static): sector right, median
relative error of the time to contact over the last 10 frames, false alarms on the static scene;
bottle: first frame seen approaching in the centre, first non-forward frame, share of non-forward
frames in the last 40 % of the clip.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from looming import Command, Pipeline
from looming.config import Config, apply_overrides
from looming.sources.files import VideoFileSource
from looming.sources.synthetic import ApproachScene

BOTTLE = Path(__file__).resolve().parents[2] / "shared" / "data" / "looming-bottle" / "approach_bottle_1.mp4"
DEFAULT = [
    "clustering.d_theta_px=15,30,60",
    "clustering.n_theta=1,3,6",
    "proximity.baseline_s=0.0,0.15,0.3,0.5",
    "proximity.method=template,tracks,fused",
    "features.max_corners=200,600,1200",
]


def synthetic(cfg: Config) -> dict[str, float]:
    ok, errs = 0, []
    for cx, want in ((0.2, "left"), (0.5, "centre"), (0.8, "right")):
        scene = ApproachScene(centre_x=cx, z0_m=5.0)
        pipe = Pipeline(cfg)
        res = [pipe.process(img, t) for img, t in scene.frames()]
        th = res[-1].threat.as_dict()
        ok += int(max(th, key=th.get) == want and th[want] > 0)
        for r in res[-10:]:
            app = [o for o in r.obstacles if o.approaching]
            true = scene.distance_m(r.t_s) / scene.speed_mps
            if app:
                errs.append(abs(min(o.ttc_s for o in app) - true) / true)
            else:
                errs.append(1.0)
    pipe = Pipeline(cfg)
    false_alarms = sum(pipe.process(img, t).command is not Command.FORWARD
                       for img, t in ApproachScene(static=True).frames())
    return {"sectors_ok": ok, "ttc_err": float(np.median(errs)), "static_alarms": false_alarms}


def bottle(cfg: Config) -> dict[str, float | None]:
    if not BOTTLE.exists():
        return {}
    pipe = Pipeline(cfg)
    first_app = first_avoid = None
    late = []
    n = 142
    for f in VideoFileSource(BOTTLE).frames():
        r = pipe.process(f.image, f.t_s, f.index)
        if first_app is None and any(o.approaching and 100 < o.centre_px[0] < 220 for o in r.obstacles):
            first_app = f.index
        if first_avoid is None and r.command is not Command.FORWARD:
            first_avoid = f.index
        if f.index >= 0.6 * n:
            late.append(r.command is not Command.FORWARD)
    return {"first_approach": first_app, "first_avoid": first_avoid,
            "late_avoid_share": round(float(np.mean(late)), 2)}


def main(argv: list[str]) -> None:
    sweeps = argv or DEFAULT
    print(f"{'setting':40s} {'sect':>4s} {'ttc_err':>7s} {'static':>6s} {'b_app':>5s} {'b_avoid':>7s} {'b_late':>6s}")
    for sweep in sweeps:
        key, values = sweep.split("=", 1)
        for value in values.split(","):
            cfg = apply_overrides(Config(), [f"{key}={value}"])
            s = synthetic(cfg)
            b = bottle(cfg)
            print(f"{key + '=' + value:40s} {s['sectors_ok']:4d} {s['ttc_err']:7.2f} {s['static_alarms']:6d} "
                  f"{str(b.get('first_approach')):>5s} {str(b.get('first_avoid')):>7s} {str(b.get('late_avoid_share')):>6s}",
                  flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
