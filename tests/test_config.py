import pytest

from looming.config import (
    Config,
    Mode,
    apply_overrides,
    build,
    describe,
    from_dict,
    load_toml,
    to_toml,
)
from looming.errors import ConfigError


def test_thesis_defaults():
    c = Config()
    assert c.foreground.method == "mog" and c.foreground.learning_rate == 0.1
    assert c.foreground.min_contour_area == 0.01
    assert c.features.quality_level == 0.1
    assert c.tracking.max_level == 3
    assert (c.proximity.scale_min, c.proximity.scale_max, c.proximity.n_scales) == (1.1, 1.9, 9)


def test_every_parameter_is_documented_with_a_range():
    for key, _default, _unit, rng, doc in describe():
        assert doc, f"{key} has no description"
        # free-form strings (ROS topic and node names) have no range; str choices show theirs
        assert rng or isinstance(_default, (bool, str)), f"{key} has no range"


def test_override_parses_toml_values_and_checks_types():
    c = apply_overrides(Config(), ["features.max_corners=400", "foreground.method=mog2",
                                   "foreground.roi=[0, 0.2, 1, 0.8]", "depth.enabled=false"])
    assert c.features.max_corners == 400 and c.foreground.method == "mog2"
    assert c.foreground.roi == [0.0, 0.2, 1.0, 0.8] and c.depth.enabled is False
    with pytest.raises(ConfigError, match="integer"):
        apply_overrides(Config(), ["features.max_corners=many"])
    with pytest.raises(ConfigError, match=r"\[0, 1\]"):
        apply_overrides(Config(), ["foreground.learning_rate=1.5"])


@pytest.mark.parametrize("bad,suggestion", [
    ("proximity.s_tehta=1.2", "proximity.s_theta"),
    ("featurs.max_corners=3", "features"),
    ("tracking.maxlevel=2", "tracking.max_level"),
])
def test_unknown_key_fails_with_the_closest_valid_name(bad, suggestion):
    with pytest.raises(ConfigError, match=suggestion):
        apply_overrides(Config(), [bad])


def test_toml_round_trip_and_file_errors(tmp_path):
    c = apply_overrides(Config(), ["decision.hold_s=1.5"])
    p = tmp_path / "c.toml"
    p.write_text(to_toml(c))
    assert load_toml(p) == c
    p.write_text("[decision]\nhold_s = 'x'\n")
    with pytest.raises(ConfigError, match="decision.hold_s"):
        load_toml(p)
    p.write_text("[decision\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_toml(p)
    with pytest.raises(ConfigError, match="not found"):
        build(tmp_path / "missing.toml")


def test_modes_switch_stages_without_touching_the_original():
    base = Config()
    assert not Mode.NO_FOREGROUND.apply(base).foreground.enabled
    assert not Mode.FLOW_ONLY.apply(base).proximity.enabled
    # the collision course is told by expansion: off with it
    assert not Mode.FLOW_ONLY.apply(base).course.enabled and base.course.enabled
    assert Mode.TEMPLATE_ONLY.apply(base).course.enabled
    assert not Mode.TEMPLATE_ONLY.apply(base).depth.enabled
    assert base.foreground.enabled and base.proximity.enabled and base.depth.enabled
    with pytest.raises(ConfigError, match="proposed"):
        Mode.parse("fast")


def test_cross_field_checks():
    with pytest.raises(ConfigError, match="off_threshold"):
        from_dict({"decision": {"on_threshold": 0.2, "off_threshold": 0.3}})


def test_thesis_preset_turns_off_the_extensions():
    from looming.config import presets

    assert "thesis" in presets()
    c = build("thesis")
    assert c.tracking.persist is False and c.proximity.method == "template"
    assert c.proximity.baseline_s == 0.0 and c.proximity.include_unit_scale is False
    assert c.foreground.learning_rate == 0.1  # thesis values stay


def test_every_parameter_description_is_one_short_line():
    from looming.config import describe

    for key, _default, _unit, _range, doc in describe():
        assert doc and "\n" not in doc, key
        assert len(doc) <= 140, f"{key}: {len(doc)} characters; the measurements go in docs/"


def test_gaps_preset_is_the_defaults_with_the_gaps_controller_and_the_space_stage():
    c, d = build("gaps"), build("course")
    assert c.decision.strategy == "gaps" and c.space.enabled and c.course.ground_clear_m == 0.5
    assert c.course.rotation == "homography"
    c.decision.strategy, c.space.enabled, c.course.ground_clear_m, c.course.rotation = (
        d.decision.strategy, d.space.enabled, d.course.ground_clear_m, d.course.rotation)
    assert c == d  # nothing else differs
