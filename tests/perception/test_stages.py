"""The stage contract: the pipeline holds its stages as data, and timing, reset and the stage
list come from that list; the proximity strategies are chosen by name."""

import dataclasses

import numpy as np
import pytest

from looming import Config, Pipeline
from looming.config import Mode, ProximityConfig
from looming.perception.base import FrameState, Stage
from looming.perception.pipeline import STAGE_TYPES, STAGES
from looming.perception.proximity import EXPANSION_STRATEGIES, Proximity, expansion_strategy
from looming.sources.synthetic import ApproachScene


def _records(results):
    """The frame records without the timings (which differ from run to run)."""
    out = []
    for r in results:
        rec = r.to_json()
        rec.pop("timings_ms")
        rec.pop("frame")
        out.append(rec)
    return out


def test_the_stage_list_is_the_timing_keys_and_each_stage_keeps_the_contract():
    pipe = Pipeline()
    assert [s.name for s in pipe.stages] == list(STAGES)
    for t in STAGE_TYPES:
        assert issubclass(t, Stage)
        assert hasattr(Config(), t.section), f"{t.__name__}: no config table '{t.section}'"
    scene = ApproachScene(n_frames=4)
    r = [pipe.process(img, t) for img, t in scene.frames()][-1]
    assert list(r.timings_ms) == [*STAGES, "total"]


@pytest.mark.parametrize("mode", [m.value for m in Mode])
def test_the_switches_are_the_config_tables_enabled_fields(mode):
    pipe = Pipeline(mode=mode)
    cfg = pipe.config
    for slot in pipe.stages:
        table = getattr(cfg, type(slot.stage).section)
        assert slot.enabled == getattr(table, "enabled", True)


@pytest.mark.parametrize("mode", ["proposed", "flow-only"])
def test_reset_forgets_every_stage_so_a_second_clip_runs_as_on_a_fresh_pipeline(mode):
    first = ApproachScene(centre_x=0.3, z0_m=4.0, n_frames=20)
    second = ApproachScene(centre_x=0.6, z0_m=5.0, n_frames=20, seed=3)
    used = Pipeline(mode=mode)
    for img, t in first.frames():
        used.process(img, t)
    used.reset()
    # later times, so only reset() (not time going backwards) makes the stages forget
    again = [used.process(img, t + 100.0) for img, t in second.frames()]
    fresh_pipe = Pipeline(mode=mode)
    fresh = [fresh_pipe.process(img, t + 100.0) for img, t in second.frames()]
    assert _records(again) == _records(fresh)
    assert again[0].reset
    assert sum(len(r.obstacles) for r in again) > 0


def test_reset_clears_the_tracking_stage_too():
    pipe = Pipeline()
    for img, t in ApproachScene(z0_m=5.0).frames():
        pipe.process(img, t)
    tracking = pipe.stage("tracking")
    assert tracking._last is not None  # the gain compensation's cached frame
    pipe.reset()
    assert tracking._last is None


def test_a_stage_without_a_switch_refuses_to_be_switched_off():
    frame = FrameState(np.zeros((8, 8), np.uint8), 0.0, 0.0)
    with pytest.raises(Exception, match="cannot be switched off"):
        Pipeline().stage("tracking").off(frame)


def test_a_stage_that_needs_a_result_not_yet_made_says_which():
    frame = FrameState(np.zeros((8, 8), np.uint8), 0.0, 0.0)
    with pytest.raises(Exception, match="stage 'tracking'"):
        Pipeline().stage("depth").process(frame)


def test_the_expansion_strategies_are_the_configs_choices():
    choices = dataclasses.fields(ProximityConfig)
    method = next(f for f in choices if f.name == "method")
    assert set(EXPANSION_STRATEGIES) == set(method.metadata["choices"])
    for name in EXPANSION_STRATEGIES:
        assert expansion_strategy(name) is EXPANSION_STRATEGIES[name]


def test_a_bad_strategy_name_lists_the_valid_ones():
    with pytest.raises(ValueError, match="template, tracks, fused"):
        expansion_strategy("constellation")
    with pytest.raises(ValueError, match="choose one of"):
        Proximity(ProximityConfig(method="nope"))


def _obstacles_by(method):
    cfg = Config()
    cfg.proximity.method = method
    pipe = Pipeline(cfg)
    return [o for img, t in ApproachScene(z0_m=5.0).frames() for o in pipe.process(img, t).obstacles
            if o.kind == "points"]  # not the course stage's window ahead


def test_the_strategy_named_in_the_config_is_the_one_that_measures():
    template, tracks, fused = (_obstacles_by(m) for m in ("template", "tracks", "fused"))
    assert any(np.isfinite(o.score) for o in template)  # windows matched, scored
    assert not any(np.isfinite(o.score) for o in tracks)  # no window matched at all
    assert any(o.approaching for o in tracks)
    # fused: the tracks where enough points were followed over the baseline, else the template
    assert any(o.approaching and np.isnan(o.score) for o in fused)
    assert any(np.isfinite(o.score) for o in fused)
