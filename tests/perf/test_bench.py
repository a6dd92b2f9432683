"""``looming bench``: the documented JSON records, the inputs, and errors that help."""

import json

import pytest

from looming._cli.main import main
from looming.eval import bench
from looming.perception.pipeline import STAGES

SMALL = ["--input", "synthetic", "--frames", "12", "--warmup", "2", "--no-progress"]


def _lines(capsys):
    return [json.loads(line) for line in capsys.readouterr().out.splitlines() if line.strip()]


def test_bench_json_has_the_documented_keys(capsys):
    assert main(["bench", *SMALL, "--size", "160x96", "--json"]) == 0
    (rec,) = _lines(capsys)
    assert rec["resolution"] == "160x96"
    assert rec["threads"] == 1
    assert rec["frames"] == 12
    assert set(rec["stages"]) == set(STAGES)
    for st in [*rec["stages"].values(), rec["total"]]:
        assert st["p99_ms"] >= st["median_ms"] >= 0
    assert rec["fps"] > 0
    assert rec["features_per_frame"]["max"] >= rec["features_per_frame"]["median"] >= 0
    assert rec["memory_mb"]["peak_rss"] > 0


def test_one_record_per_resolution_and_thread_count(capsys):
    assert main(["bench", *SMALL, "--size", "160x96", "--size", "128x72", "--threads", "1", "2",
                 "--json"]) == 0
    recs = _lines(capsys)
    assert [(r["resolution"], r["threads"]) for r in recs] == [
        ("160x96", 1), ("160x96", 2), ("128x72", 1), ("128x72", 2)]


def test_passes_report_each_frames_fastest_pass(capsys):
    assert main(["bench", *SMALL, "--size", "160x96", "--json", "--passes", "3"]) == 0
    (rec,) = _lines(capsys)
    assert rec["passes"] == 3 and rec["frames"] == 12
    fast = rec["total_fastest"]
    # each frame's fastest of three passes is never slower than the first pass's time
    assert fast["median_ms"] <= rec["total"]["median_ms"]
    assert fast["max_ms"] >= fast["p99_ms"] >= fast["median_ms"] > 0


def test_one_pass_has_no_fastest_record(capsys):
    assert main(["bench", *SMALL, "--size", "160x96", "--json"]) == 0
    (rec,) = _lines(capsys)
    assert "total_fastest" not in rec


def test_the_table_names_every_stage(capsys):
    assert main(["bench", *SMALL, "--size", "160x96"]) == 0
    out = capsys.readouterr().out
    for stage in STAGES:
        assert stage in out


def test_live_bench_reports_latency_and_drops(capsys):
    assert main(["bench", *SMALL, "--size", "160x96", "--live", "--rate", "60", "--json"]) == 0
    (rec,) = _lines(capsys)
    assert rec["released"] == 12
    assert rec["processed"] + rec["dropped"] == 12
    assert rec["latency_ms"]["p99"] >= rec["latency_ms"]["median"] > 0


def test_memory_bench_reports_rss_at_the_start_and_the_end(capsys):
    assert main(["bench", "--memory", "--input", "synthetic", "--size", "96x64", "--frames", "40",
                 "--no-progress", "--json"]) == 0
    (rec,) = _lines(capsys)
    assert rec["frames"] == 40
    assert rec["rss_start_mb"] > 0 and rec["rss_end_mb"] > 0
    assert rec["bookkeeping"]["carried_points"] >= 0


def test_frames_are_decoded_and_resized_before_timing(tmp_path):
    from looming.sources.synthetic import ApproachScene, write_video

    path = tmp_path / "clip.mp4"
    write_video(str(path), ApproachScene(n_frames=6))
    data = bench.load_input(str(path), (200, 100))
    assert len(data.images) == 6
    assert data.size == (200, 100)
    assert all(im.shape == (100, 200, 3) for im in data.images)
    # the clip loops with time running on
    times = [t for _, t, _ in data.stream(14)]
    assert times == sorted(times) and len(set(times)) == 14


@pytest.mark.parametrize("args,message", [
    (["--input", "no/such/clip.mp4"], "not found"),
    (["--input", "synthetic", "--frames", "0"], "--frames"),
    (["--input", "synthetic", "--live", "--memory"], "separate"),
    (["--input", "synthetic", "--passes", "0"], "--passes"),
], ids=["missing-input", "zero-frames", "live-and-memory", "zero-passes"])
def test_bad_arguments_give_one_sentence_and_exit_2(args, message, capsys):
    try:
        code = main(["bench", "--no-progress", *args])
    except SystemExit as exc:  # refused by argparse (the option's range)
        code = exc.code
    assert code == 2
    assert message in capsys.readouterr().err


def test_a_bad_size_is_refused():
    with pytest.raises(SystemExit) as exc:
        main(["bench", "--size", "640by360"])
    assert exc.value.code == 2


def test_a_simulator_input_without_the_simulator_says_so(capsys):
    import importlib.util

    if importlib.util.find_spec("looming.sim.runner") is not None:
        pytest.skip("the simulator is installed: sim: inputs run")
    assert main(["bench", "--no-progress", "--input", "sim:single-tree"]) == 2
    assert "simulator" in capsys.readouterr().err
