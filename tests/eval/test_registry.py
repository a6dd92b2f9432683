"""The evaluations behind one signature: evaluate(name, path, config, mode, **options)."""

import pytest

from looming.config import Config
from looming.errors import ConfigError
from looming.eval.common import Report
from looming.eval.registry import EVALUATIONS, evaluate, evaluation, options_of


def test_every_evaluation_of_the_command_line_is_in_the_registry():
    from looming._cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._subparsers._group_actions if a.dest == "command")
    eval_parser = sub.choices["eval"]
    names = next(a for a in eval_parser._subparsers._group_actions).choices
    assert set(names) == set(EVALUATIONS)


@pytest.mark.parametrize("name", sorted(EVALUATIONS))
def test_each_evaluation_lists_its_options(name):
    opts = options_of(name)
    assert "progress" in opts
    assert not {"path", "config", "mode"} & set(opts)


def test_a_bad_name_lists_the_valid_ones():
    with pytest.raises(ConfigError, match="foreground, tracking, collision, speed"):
        evaluation("colision")


def test_an_option_the_evaluation_does_not_take_is_named_with_the_ones_it_does():
    with pytest.raises(ConfigError, match="no option tolerance_px: it takes .*fps"):
        evaluate("collision", "somewhere", tolerance_px=2.0)


def test_the_speed_sweep_runs_through_the_registry():
    cfg = Config()
    cfg.features.quality_level = 0.01
    rep = evaluate("speed", None, cfg, "no-foreground", budgets=(50, 200), n_frames=6,
                   synthetic=True)
    assert isinstance(rep, Report) and rep.name == "speed"
    assert rep.data["overall"]
