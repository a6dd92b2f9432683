"""Copies of the labelled real sequences under a change of camera, for the stress figures of
docs/pipeline.md ("The working size"):

    .venv/bin/python scripts/stress_data.py OUT [--variants half,x1.5,x2,dark,noise,jpeg,...]
    LOOMING_DATA=OUT/x2 .venv/bin/python scripts/issue11_check.py --no-compare

Each variant is a folder laid out like ``../shared/data`` (``dronet-zurich-bicycle/SEQ``,
``pulp-himax-collision/SEQ``, ``frame_N.pgm`` and ``labels.txt``). The camera's size:
``half``, ``x1.5``, ``x2`` resize every frame (``cv2.resize``: area average down, bilinear up);
``crop`` enlarges the middle 80 % of each frame back to its size (a narrower lens). Its
exposure: ``dark`` scales the grey levels to 40 %, ``bright`` to 160 % (clipped: over-exposed),
``gamma`` applies a gamma of 0.5 (shadows lifted), ``lowc`` halves the contrast about the
frame's mean, ``flicker`` multiplies each frame by its own gain in [0.8, 1.2] (an automatic
exposure that hunts; seed 0). Its noise: ``noise`` adds Gaussian noise of 6 grey levels (seed
0), ``jpeg`` re-encodes at quality 30, ``blur`` is a 9 px horizontal box (motion blur). Its
mounting: ``mirror`` flips each frame left to right (the same ride mirrored: nothing a detector
should notice), ``roll`` turns each frame by 8 degrees (a tilted mount). Its frame rate:
``drop`` keeps the frames with even numbers only, ``drop-odd`` those with odd numbers (half
the frame rate; the numbers, so the times, are kept, and the labels of the dropped frames go
with them). The data folder is
``../shared/data`` beside the repository, or ``LOOMING_DATA``.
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


def _bright(im: np.ndarray, _rng: np.random.Generator) -> np.ndarray:
    return np.clip(im.astype(np.float32) * 1.6, 0, 255).astype(np.uint8)


def _gamma(im: np.ndarray, _rng: np.random.Generator) -> np.ndarray:
    return (255.0 * (im / 255.0) ** 0.5).astype(np.uint8)


def _low_contrast(im: np.ndarray, _rng: np.random.Generator) -> np.ndarray:
    m = float(im.mean())
    return np.clip(m + (im.astype(np.float32) - m) * 0.5, 0, 255).astype(np.uint8)


def _flicker(im: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return np.clip(im.astype(np.float32) * rng.uniform(0.8, 1.2), 0, 255).astype(np.uint8)


def _blur(im: np.ndarray, _rng: np.random.Generator) -> np.ndarray:
    return cv2.blur(im, (9, 1))


def _mirror(im: np.ndarray, _rng: np.random.Generator) -> np.ndarray:
    return cv2.flip(im, 1)


def _roll(im: np.ndarray, _rng: np.random.Generator) -> np.ndarray:
    h, w = im.shape[:2]
    m = cv2.getRotationMatrix2D((w / 2.0, h / 2.0), 8.0, 1.0)
    return cv2.warpAffine(im, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


def _crop(im: np.ndarray, _rng: np.random.Generator) -> np.ndarray:
    h, w = im.shape[:2]
    mid = im[int(round(h * 0.1)) : int(round(h * 0.9)), int(round(w * 0.1)) : int(round(w * 0.9))]
    return cv2.resize(mid, (w, h), interpolation=cv2.INTER_LINEAR)


def _same(im: np.ndarray, _rng: np.random.Generator) -> np.ndarray:
    return im


VARIANTS: dict[str, Callable[[np.ndarray, np.random.Generator], np.ndarray]] = {
    "half": _resize(0.5), "x1.5": _resize(1.5), "x2": _resize(2.0), "crop": _crop,
    "dark": _dark, "bright": _bright, "gamma": _gamma, "lowc": _low_contrast,
    "flicker": _flicker, "noise": _noise, "jpeg": _jpeg, "blur": _blur,
    "mirror": _mirror, "roll": _roll, "drop": _same, "drop-odd": _same,
}
#: variants that keep only some frames: frame number -> kept
KEEP: dict[str, Callable[[int], bool]] = {"drop": lambda n: n % 2 == 0,
                                          "drop-odd": lambda n: n % 2 == 1}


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
    from looming.errors import LoomingError
    from looming.eval.collision import read_sequence

    try:  # the layout checked (labels.txt, one label a frame) before anything is written
        seqs = [(ds, read_sequence(q)) for ds in DATASETS
                for q in sorted(q for q in (DATA / ds).iterdir() if q.is_dir())]
    except LoomingError as exc:
        print(f"stress_data.py: {exc}", file=sys.stderr)
        return 2
    for name in names:
        rng = np.random.default_rng(0)
        keep = KEEP.get(name, lambda _n: True)
        for ds, seq in seqs:
            dst = Path(a.out) / name / ds / seq.name
            dst.mkdir(parents=True, exist_ok=True)
            kept = []
            for num, f, label in zip(seq.numbers, seq.paths, seq.labels, strict=True):
                if not keep(int(num)):
                    continue
                im = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
                if im is None:
                    print(f"stress_data.py: {f} is not a readable image", file=sys.stderr)
                    return 2
                cv2.imwrite(str(dst / f.name), VARIANTS[name](im, rng))
                kept.append("1" if label else "0")
            (dst / "labels.txt").write_text("".join(f"{lab}\n" for lab in kept))
            for f in seq.folder.iterdir():
                if f.is_file() and f.suffix != ".pgm" and f.name != "labels.txt":
                    shutil.copy(f, dst / f.name)
        print(f"{name}: {Path(a.out) / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
