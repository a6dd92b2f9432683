"""Copies of the labelled real sequences under a change of camera, for the stress figures of
docs/pipeline.md ("The working size"):

    .venv/bin/python scripts/stress_data.py OUT [--variants half,x1.5,x2,dark,noise,jpeg]
    LOOMING_DATA=OUT/x2 .venv/bin/python scripts/issue11_check.py --no-compare

Each variant is a folder laid out like ``../shared/data`` (``dronet-zurich-bicycle/SEQ``,
``pulp-himax-collision/SEQ``, ``frame_N.pgm`` and ``labels.txt``): ``half``, ``x1.5``, ``x2``
resize every frame (``cv2.resize``: area average down, bilinear up); ``dark`` scales the grey
levels to 40 %; ``noise`` adds Gaussian noise of 6 grey levels (seed 0); ``jpeg`` re-encodes at
quality 30. The data folder is ``../shared/data`` beside the repository, or ``LOOMING_DATA``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("LOOMING_DATA", ROOT.parent / "shared" / "data"))
DATASETS = ("dronet-zurich-bicycle", "pulp-himax-collision")


def _resize(k: float) -> Callable[[np.ndarray, np.random.Generator], np.ndarray]:
    def f(im: np.ndarray, _rng: np.random.Generator) -> np.ndarray:
        return cv2.resize(im, None, fx=k, fy=k,
                          interpolation=cv2.INTER_AREA if k < 1 else cv2.INTER_LINEAR)
    return f


def _dark(im: np.ndarray, _rng: np.random.Generator) -> np.ndarray:
    return (im.astype(np.float32) * 0.4).astype(np.uint8)


def _noise(im: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return np.clip(im + rng.normal(0.0, 6.0, im.shape), 0, 255).astype(np.uint8)


def _jpeg(im: np.ndarray, _rng: np.random.Generator) -> np.ndarray:
    ok, buf = cv2.imencode(".jpg", im, [cv2.IMWRITE_JPEG_QUALITY, 30])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)


VARIANTS: dict[str, Callable[[np.ndarray, np.random.Generator], np.ndarray]] = {
    "half": _resize(0.5), "x1.5": _resize(1.5), "x2": _resize(2.0),
    "dark": _dark, "noise": _noise, "jpeg": _jpeg,
}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", help="output folder (one subfolder per variant)")
    p.add_argument("--variants", default=",".join(VARIANTS),
                   help=f"comma-separated, of {', '.join(VARIANTS)} (default: all)")
    a = p.parse_args(argv)
    names = [v for v in a.variants.split(",") if v]
    bad = [v for v in names if v not in VARIANTS]
    if bad:
        print(f"stress_data.py: unknown variant {bad[0]!r}: choose from {', '.join(VARIANTS)}",
              file=sys.stderr)
        return 2
    missing = [d for d in DATASETS if not (DATA / d).is_dir()]
    if missing:
        print(f"stress_data.py: {DATA / missing[0]} is absent (set LOOMING_DATA)", file=sys.stderr)
        return 2
    for name in names:
        rng = np.random.default_rng(0)
        for ds in DATASETS:
            for seq in sorted(q for q in (DATA / ds).iterdir() if q.is_dir()):
                dst = Path(a.out) / name / ds / seq.name
                dst.mkdir(parents=True, exist_ok=True)
                for f in sorted(seq.iterdir()):
                    if f.suffix == ".pgm":
                        im = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
                        cv2.imwrite(str(dst / f.name), VARIANTS[name](im, rng))
                    elif f.is_file():
                        shutil.copy(f, dst / f.name)
        print(f"{name}: {Path(a.out) / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
