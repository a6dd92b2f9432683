"""``looming run --fps`` on an image folder: the frame times follow the frame numbers at the
given rate, as in ``looming eval collision --fps``, so the two can be compared frame by frame."""

import json

import pytest

from looming._cli.main import main
from looming.eval.collision import evaluate_collision


def _records(out):
    return [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]


def test_run_fps_sets_the_folder_times_from_the_frame_numbers(tmp_path, write_sequence):
    # frames 1-10, then 14-17 (a gap of three left-out frames)
    write_sequence(tmp_path / "s", list(range(1, 11)) + list(range(14, 18)), [0] * 14)
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "s"), "--fps", "10", "--out", str(out), "--no-video",
                 "--no-progress"]) == 0
    recs = _records(out)
    assert [r["frame"] for r in recs] == list(range(14))  # positions, 0-based
    times = [r["t_s"] for r in recs]
    assert times[:10] == pytest.approx([k / 10 for k in range(10)])
    assert times[10:] == pytest.approx([1.3, 1.4, 1.5, 1.6])  # the gap is a jump in time
    # the default is 30 fps
    assert main(["run", str(tmp_path / "s"), "--out", str(out), "--no-video",
                 "--no-progress"]) == 0
    assert _records(out)[3]["t_s"] == pytest.approx(0.1)


def test_run_and_eval_agree_at_one_frame_rate(tmp_path, write_sequence):
    write_sequence(tmp_path / "s", list(range(1, 31)), [0] * 20 + [1] * 10)
    for fps in (5.0, 20.0):
        out = tmp_path / f"out{fps:g}"
        assert main(["run", str(tmp_path / "s"), "--fps", f"{fps:g}", "--out", str(out),
                     "--no-video", "--no-progress"]) == 0
        rep = evaluate_collision(tmp_path / "s", fps=fps, onsets=False)
        assert [r["command"] for r in _records(out)] == rep.data["frames"]["s"]["command"]
        assert [r["risk"] for r in _records(out)] == rep.data["frames"]["s"]["score"]
    # the test means something only if the frame rate changes what the pipeline does
    a = json.loads((tmp_path / "out5" / "summary.json").read_text())
    b = json.loads((tmp_path / "out20" / "summary.json").read_text())
    assert a["commands"] != b["commands"] or a["first_avoid"] != b["first_avoid"]


def test_fps_on_a_source_that_is_no_image_folder_is_one_sentence(capsys, tmp_path):
    assert main(["run", "synthetic", "--fps", "10", "--out", str(tmp_path / "o"),
                 "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--fps sets the frame rate of an image folder" in err[0]


@pytest.mark.parametrize("bad", ["0", "nan", "-5", "inf"])
@pytest.mark.parametrize("command", ["run", "eval"])
def test_a_bad_fps_is_refused_with_its_range(bad, command, tmp_path, write_sequence, capsys):
    write_sequence(tmp_path / "s", [1, 2, 3], [0, 0, 0])
    head = ["run", str(tmp_path / "s")] if command == "run" else ["eval", "collision",
                                                                  str(tmp_path / "s")]
    with pytest.raises(SystemExit) as info:
        main([*head, "--fps", bad, "--out", str(tmp_path / "o"), "--no-progress"])
    assert info.value.code == 2
    assert f"argument --fps: must be a number in [0.1, 1000] fps, got {bad}" in \
        capsys.readouterr().err


def test_the_folder_source_refuses_a_bad_rate_from_library_callers(tmp_path, write_sequence):
    from looming.errors import SourceError
    from looming.sources.files import ImageFolderSource

    write_sequence(tmp_path / "s", [1, 2, 3], [0, 0, 0])
    for bad in (0.0, float("nan"), -1.0):
        with pytest.raises(SourceError, match="positive number"):
            ImageFolderSource(tmp_path / "s", fps=bad)
