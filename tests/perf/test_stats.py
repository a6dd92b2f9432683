"""Run statistics in constant memory: percentiles of stage timings over a long live run."""

import numpy as np
import pytest

from looming.stats import RunStats, StreamingPercentiles


def test_percentiles_are_within_half_a_percent_of_the_exact_ones():
    rng = np.random.default_rng(0)
    values = rng.lognormal(mean=1.5, sigma=0.6, size=20000)  # ms-like timings
    sp = StreamingPercentiles()
    for v in values:
        sp.add(v)
    for q in (1, 50, 90, 99):
        assert sp.percentile(q) == pytest.approx(np.percentile(values, q), rel=0.006)
    assert sp.percentile(0) == values.min() and sp.percentile(100) == values.max()
    assert len(sp) == 20000


def test_memory_does_not_grow_with_the_number_of_values():
    sp = StreamingPercentiles()
    size = sp.counts.nbytes
    for v in np.linspace(0.0, 2e5, 50000):  # including zeros and values beyond the range
        sp.add(v)
    assert sp.counts.nbytes == size
    assert sp.counts.sum() == 50000


def test_an_empty_stream_has_no_percentile():
    assert np.isnan(StreamingPercentiles().percentile(50))


def test_run_stats_timings_stay_bounded(tmp_path):
    from looming import Pipeline
    from looming.sources.synthetic import ApproachScene

    stats = RunStats()
    pipe = Pipeline()
    for img, t in ApproachScene(n_frames=10).frames():
        stats.add(pipe.process(img, t))
    sizes = {k: v.counts.nbytes for k, v in stats.timings.items()}
    r = pipe.process(img, t + 1.0)
    for _ in range(2000):
        stats.add(r)
    assert {k: v.counts.nbytes for k, v in stats.timings.items()} == sizes
    summary = stats.to_json()
    assert summary["timings_ms"]["total"]["median"] == pytest.approx(r.timings_ms["total"],
                                                                      rel=0.006)
