"""Per-frame time of the whole pipeline and of its heavy stages, on decoded frames."""

from __future__ import annotations

import itertools

import cv2
import pytest

from looming import Pipeline
from looming.config import Config
from looming.perception.features import Features
from looming.perception.foreground import Foreground

SIZES = [(640, 360), (1280, 720)]
IDS = ["640x360", "1280x720"]


@pytest.mark.parametrize("size", SIZES, ids=IDS)
@pytest.mark.parametrize("spec", ["bikes", "synthetic"])
def test_pipeline_frame(benchmark, inputs, spec, size):
    """One ``Pipeline.process`` call, frame after frame of the looping clip (state carries)."""
    data = inputs(spec, size)
    pipe = Pipeline()
    stream = itertools.cycle(range(len(data.images)))
    clock = itertools.count()

    def step() -> None:
        i = next(stream)
        pipe.process(data.images[i], next(clock) / data.fps)

    for _ in range(30):  # warm-up: the background model learns, tracks start
        step()
    benchmark.pedantic(step, rounds=min(300, 2 * len(data.images)), iterations=1)


@pytest.mark.parametrize("size", SIZES, ids=IDS)
def test_foreground_frame(benchmark, inputs, size):
    data = inputs("bikes", size)
    fg = Foreground(Config().foreground)
    greys = [cv2.cvtColor(im, cv2.COLOR_BGR2GRAY) for im in data.images]
    frames = itertools.cycle(greys)
    benchmark.pedantic(lambda: fg.apply(next(frames)), rounds=200, iterations=1,
                       warmup_rounds=20)


@pytest.mark.parametrize("size", SIZES, ids=IDS)
def test_features_in_foreground(benchmark, inputs, size):
    data = inputs("bikes", size)
    fg = Foreground(Config().foreground)
    feats = Features(Config().features)
    pairs = []
    for im in data.images[:120]:
        g = cv2.cvtColor(im, cv2.COLOR_BGR2GRAY)
        pairs.append((g, fg.apply(g)))
    frames = itertools.cycle(pairs[20:])
    benchmark.pedantic(lambda: feats.detect(*next(frames)), rounds=200, iterations=1)
