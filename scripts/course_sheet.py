"""The picture of docs/eval.md's collision-course section: the defaults on a real ride, a few
annotated frames side by side (what is passed by, the window ahead, the command).

    .venv/bin/python scripts/course_sheet.py [SEQUENCE_DIR] [--frames 100,180,250,262]
        [--fps 10] [--out docs/images/course_gopr0255.jpg]

SEQUENCE_DIR defaults to ../shared/data/dronet-zurich-bicycle/GOPR0255 (or LOOMING_DATA).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import cv2
import numpy as np

from looming import Config, Pipeline
from looming.eval.collision import open_collisions
from looming.viz.overlay import draw

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("LOOMING_DATA", ROOT.parent / "shared" / "data"))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("sequence", nargs="?", default=str(DATA / "dronet-zurich-bicycle" / "GOPR0255"))
    p.add_argument("--frames", default="100,180,250,262", help="frame numbers to show")
    p.add_argument("--fps", type=float, default=10.0)
    p.add_argument("--out", default=str(ROOT / "docs" / "images" / "course_gopr0255.jpg"))
    args = p.parse_args()
    folder = Path(args.sequence)
    if not folder.is_dir():
        raise SystemExit(f"course_sheet: {folder} is not a folder of frames with labels.txt")
    (seq,) = [
        s for s in open_collisions([folder.parent]) if s.name.endswith(folder.name)]
    want = {int(n) for n in args.frames.split(",")}
    pipe = Pipeline(Config())
    tiles = []
    for num, path, label in zip(seq.numbers, seq.paths, seq.labels, strict=True):
        grey = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        res = pipe.process(grey, (num - seq.numbers[0]) / args.fps, frame=int(num))
        if int(num) in want:
            tile = draw(grey, res)
            tile = cv2.resize(tile, (tile.shape[1] * 2, tile.shape[0] * 2),
                              interpolation=cv2.INTER_NEAREST)
            cv2.putText(tile, f"label {int(label)}", (tile.shape[1] - 110, tile.shape[0] - 12),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2, cv2.LINE_AA)
            tiles.append(tile)
    if not tiles:
        raise SystemExit(f"course_sheet: none of frames {args.frames} is in {folder}")
    rows = [np.hstack(tiles[i:i + 2]) if len(tiles[i:i + 2]) == 2
            else np.hstack([tiles[i], np.zeros_like(tiles[i])]) for i in range(0, len(tiles), 2)]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(args.out, np.vstack(rows), [cv2.IMWRITE_JPEG_QUALITY, 80])
    print(f"wrote {args.out} ({len(tiles)} frames)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
