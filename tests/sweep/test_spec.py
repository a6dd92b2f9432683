"""The sweep file: settings from grids, zips and random ranges; one-sentence errors with the line."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from looming.sweep.spec import SpecError, load, parse

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parents[2]


def spec(text: str, tmp_path: Path):  # type: ignore[no-untyped-def]
    p = tmp_path / "s.toml"
    p.write_text(textwrap.dedent(text))
    return load(p)


def test_grid_is_every_combination_and_zip_pairs_values(tmp_path: Path) -> None:
    s = spec("""
        [grid]
        decision.on_threshold = [0.4, 0.6]
        "features.max_corners" = [100, 200, 300]
        [zip]
        decision.off_threshold = [0.1, 0.2]
        proximity.s_theta = [1.1, 1.2]
        [probe]
        tasks = 1
        """, tmp_path)
    assert s.axes == ("decision.on_threshold", "features.max_corners", "decision.off_threshold",
                      "proximity.s_theta")
    assert len(s.settings) == 2 * 3 * 2
    pairs = {(d["decision.off_threshold"], d["proximity.s_theta"])
             for d in (x.as_dict() for x in s.settings)}
    assert pairs == {(0.1, 1.1), (0.2, 1.2)}
    cfg = s.config_for(s.settings[-1])
    assert (cfg.decision.on_threshold, cfg.features.max_corners) == (0.6, 300)


def test_random_samples_are_reproducible_and_inside_the_range(tmp_path: Path) -> None:
    text = """
        [random]
        samples = 20
        seed = 4
        decision.on_threshold = [0.3, 0.7]
        features.max_corners = [100, 400]
        proximity.s_theta = {range = [1.05, 1.5], log = true}
        foreground.method = {choices = ["mog", "mog2"]}
        [probe]
        tasks = 1
        """
    a, b = spec(text, tmp_path), spec(text, tmp_path)
    assert a.settings == b.settings and len(a.settings) == 20
    vals = [s.as_dict() for s in a.settings]
    assert all(0.3 <= v["decision.on_threshold"] <= 0.7 for v in vals)
    assert all(isinstance(v["features.max_corners"], int) and 100 <= v["features.max_corners"] <= 400
               for v in vals)
    assert all(1.05 <= v["proximity.s_theta"] <= 1.5 for v in vals)
    assert {v["foreground.method"] for v in vals} == {"mog", "mog2"}
    assert len({v["decision.on_threshold"] for v in vals}) == 20


def test_set_fixes_a_value_and_seeds_take_the_scenario_seed(tmp_path: Path) -> None:
    s = spec(f"""
        [set]
        decision.on_threshold = 0.55
        [flights]
        scenarios = ["single-tree", "{DATA / 'tiny.toml'}"]
        seeds = ["scenario", 7]
        runs = 3
        """, tmp_path)
    assert s.base.decision.on_threshold == 0.55
    assert s.seeds == (None, 7) and s.runs == 3
    assert s.scenarios[0] == "single-tree" and s.scenarios[1].endswith("tiny.toml")
    assert [x.label for x in s.settings] == ["base"]


def test_the_repository_sweep_is_the_six_seed_comparison() -> None:
    s = load(ROOT / "sweeps" / "closed-loop.toml")
    assert s.scenarios == ("single-tree", "two-trees", "two-cars")
    assert s.seeds == (None, 7, 3, 11, 5, 13) and s.runs == 5
    assert [m.value for m in s.modes] == ["proposed"]


@pytest.mark.parametrize(("text", "expected"), [
    ("[grid]\ndecision.on_treshold = [0.4]\n", "grid.decision.on_treshold (line 2): unknown "
     "configuration key; did you mean 'decision.on_threshold'?"),
    ("[probe]\ntasks = 1\n\n[grid]\ndecision.on_threshold = [0.4, 1.5]\n",
     "grid.decision.on_threshold (line 5): must be a number in [0, 1], got 1.5"),
    ("[flights]\nscenarios = ['single-tree']\nseeds = ['d', 7]\n",
     "flights.seeds (line 3): must hold integers in [0, 4294967295] or \"scenario\""),
    ("[flights]\nscenarios = ['single-tree']\nseeds = [4294967296]\n",
     "flights.seeds (line 3): must hold integers in [0, 4294967295]"),
    ("[flights]\nscenarios = ['single-tree']\nruns = 1000000000000\n",
     "flights.runs (line 3): must be an integer in [1, 100000], got 1000000000000"),
    ("[probe]\ntasks = 1000000000000\n", "probe.tasks (line 2): must be an integer in "
     "[1, 100000]"),
    ("[sweep]\nworkers = 100000\n[probe]\ntasks = 1\n", "sweep.workers (line 2): must be an "
     "integer in [1, 256]"),
    ("[random]\nsamples = 100000000000\nfeatures.max_corners = [100, 400]\n[probe]\ntasks = 1\n",
     "random.samples (line 2): must be an integer in [1, 100000]"),
    ("[grid]\nfeatures.max_corners = [" + ", ".join(str(v) for v in range(100, 200)) + "]\n"
     "tracking.window_px = [" + ", ".join(str(v) for v in range(5, 45)) + "]\n"
     "clustering.n_theta = [" + ", ".join(str(v) for v in range(2, 42)) + "]\n[probe]\ntasks = 1\n",
     "grid (line 1): makes 160,000 settings, more than a sweep takes (100,000)"),
    ("[grid]\nfeatures.max_corners = [" + ", ".join(str(v) for v in range(100, 500)) + "]\n"
     "[flights]\nscenarios = ['single-tree']\nruns = 300\n",
     "the sweep makes 120,000 tasks, more than one sweep takes (100,000)"),
    ("[sweep]\nname = '../../escaped'\n[probe]\ntasks = 1\n", "sweep.name (line 2): must be a "
     "name (it names the output folder out/sweep-NAME), not empty or a path"),
    ("[sweep]\nname = ''\n[probe]\ntasks = 1\n", "sweep.name (line 2): must be a name"),
    ("[flights]\nscenarios = ['single-tre']\n", "flights.scenarios (line 2): unknown scenario "
     "'single-tre'"),
    ("[zip]\ndecision.on_threshold = [0.4, 0.5]\nproximity.s_theta = [1.1]\n",
     "zip.decision.on_threshold (line 2): the lists of [zip] must have one length"),
    ("[random]\nsamples = 3\ndecision.on_threshold = [0.7, 0.3]\n",
     "random.decision.on_threshold (line 3): must be a range [lo, hi] with lo <= hi"),
    ("[random]\ndecision.on_threshold = [0.3, 0.7]\n", "random (line 1): needs samples = N"),
    ("[sweep]\nmodes = ['proposed', 'flow_only']\n", "sweep.modes (line 2): unknown mode "
     "'flow_only'"),
    ("[sweep]\nname = 'x'\nworkrs = 2\n", "sweep.workrs (line 3): unknown key; did you mean "
     "'workers'?"),
    ("[flight]\nscenarios = []\n", "flight (line 1): unknown key; did you mean 'flights'?"),
    ("[[eval]]\nkind = 'colision'\n", "eval[0].kind (line 2): must be one of collision, "
     "foreground, tracking"),
    ("[[eval]]\nkind = 'collision'\ndatasets = ['no-such-dir']\n",
     "eval[0].datasets (line 3): the dataset folder"),
    ("[[eval]]\nkind = 'collision'\ndatasets = ['.']\nfps = -1\n",
     "eval[0].fps (line 4): must be a positive float, got -1"),
    ("[set]\ndecision.on_threshold = 0.5\n[grid]\ndecision.on_threshold = [0.4]\n[probe]\n"
     "tasks = 1\n", "grid.decision.on_threshold (line 4): is set twice"),
    ("[grid]\ndecision.on_threshold = [0.1]\n[probe]\ntasks = 1\n",
     "grid.decision.on_threshold (line 2): decision.off_threshold must not exceed"),
    ("[probe]\ntasks = 1\n[grid]\ndecision.on_threshold = [0.3]\ndecision.off_threshold = [0.35]\n",
     "grid (line 3): the setting decision.on_threshold=0.3 decision.off_threshold=0.35 is "
     "invalid: decision.off_threshold must not exceed"),
    ("[sweep]\nname = 'x'\n", "nothing to run"),
    ("[grid\n", "is not valid TOML"),
])
def test_errors_are_one_sentence_with_the_key_and_its_line(text: str, expected: str,
                                                          tmp_path: Path) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(SpecError) as exc:
        load(p)
    msg = str(exc.value)
    assert msg.startswith(str(p)), msg
    assert expected in msg, msg
    assert "\n" not in msg


def test_a_missing_file_is_one_sentence(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match="sweep file not found"):
        load(tmp_path / "none.toml")


def test_the_cli_prints_the_error_without_a_traceback(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    from looming._cli.main import main

    p = tmp_path / "bad.toml"
    p.write_text("[grid]\ndecision.on_threshold = ['high']\n")
    assert main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "grid.decision.on_threshold (line 2): must be a number in [0, 1], got 'high'" in err
    assert "Traceback" not in err


def test_set_on_the_command_line_joins_the_set_table(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text("[set]\ndecision.on_threshold = 0.6\n[probe]\ntasks = 1\n")
    s = load(p, ["proximity.crop_at_edges=true", "decision.on_threshold=0.7"])
    assert s.base.proximity.crop_at_edges is True and s.base.decision.on_threshold == 0.7
    with pytest.raises(SpecError, match=r"--set decision.on_threshold=2: decision.on_threshold "
                       r"must be a number in \[0, 1\]"):
        load(p, ["decision.on_threshold=2"])
    p.write_text("[grid]\ndecision.on_threshold = [0.6]\n[probe]\ntasks = 1\n")
    with pytest.raises(SpecError, match="is set twice"):
        load(p, ["decision.on_threshold=0.7"])


def test_parse_without_a_file_reads_text() -> None:
    s = parse("[probe]\ntasks = 3\nsleep_s = 0.01\n")
    assert (s.probe_tasks, s.probe_sleep_s) == (3, 0.01)


def test_the_example_of_the_docs_is_a_valid_sweep_file(tmp_path: Path) -> None:
    doc = (ROOT / "docs" / "sweep.md").read_text()
    text = doc.split("```toml\n", 1)[1].split("```", 1)[0]
    for name in ("pulp", "zurich"):
        (tmp_path / name).mkdir()
    text = text.replace("../shared/data/pulp-himax-collision", "pulp").replace(
        "../shared/data/dronet-zurich-bicycle", "zurich")
    (tmp_path / "my-world.toml").write_text((DATA / "tiny.toml").read_text())
    s = spec(text, tmp_path)
    assert len(s.settings) == 3 * 2 * 2 * 16 and len(s.modes) == 2
    assert s.base.proximity.crop_at_edges is True and s.probe_tasks == 200
    assert s.evals[0].options == {"fps": 10.0} and len(s.scenarios) == 4


def test_collision_options_and_pooled_datasets(tmp_path: Path) -> None:
    from looming.sweep.tasks import plan

    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "labels.txt").write_text(name)  # two datasets, two contents
    s = spec("""
        [[eval]]
        kind = "collision"
        datasets = ["a", "b"]
        fps = 10
        clear_s = 0
        gap = "reset"
        [[eval]]
        kind = "collision"
        datasets = ["a", "b"]
        pooled = true
        """, tmp_path)
    assert s.evals[0].options == {"fps": 10.0, "clear_s": 0.0, "gap": "reset"}
    targets = [t["target"] for t in plan(s)]
    assert targets[:2] == [str(tmp_path / "a"), str(tmp_path / "b")]
    assert targets[2] == [str(tmp_path / "a"), str(tmp_path / "b")] and len(targets) == 3
    (tmp_path / "bad.toml").write_text("[[eval]]\nkind = 'collision'\ndatasets = ['a']\n"
                                       "gap = 'keep'\n")
    with pytest.raises(SpecError, match=r"eval\[0\].gap \(line 4\): must be one of carry, reset"):
        load(tmp_path / "bad.toml")
    (tmp_path / "bad.toml").write_text("[[eval]]\nkind = 'tracking'\ndatasets = ['a']\n"
                                       "pooled = true\n")
    with pytest.raises(SpecError, match=r"eval\[0\].pooled \(line 4\): must be true or false "
                       r"\(collision only"):
        load(tmp_path / "bad.toml")


def test_the_repository_sweep_of_real_footage_names_every_evaluation() -> None:
    data = ROOT.parent / "shared" / "data"
    if not (data / "pulp-himax-collision").exists():
        pytest.skip(f"needs the shared data set {data} (not present outside the looming workplace)")
    s = load(ROOT / "sweeps" / "real-footage.toml")
    assert [e.kind for e in s.evals] == ["collision", "collision", "foreground", "tracking"]
    assert s.evals[0].pooled and len(s.evals[0].datasets) == 2 and len(s.modes) == 4


def test_a_sweep_file_that_is_not_utf8_is_one_sentence(tmp_path: Path) -> None:
    p = tmp_path / "latin.toml"
    p.write_bytes("[probe]\ntasks = 2\n# caf\xe9\n".encode("latin-1"))
    with pytest.raises(SpecError, match=r"is not UTF-8 text \(byte 0xe9 on line 3\)"):
        load(p)
    p.write_bytes(bytes(range(256)))
    with pytest.raises(SpecError, match="is a binary file"):
        load(p)
