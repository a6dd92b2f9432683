"""scripts/stress_data.py: copies of the labelled sequences under a change of camera."""

import importlib.util
from pathlib import Path

import cv2
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _load(monkeypatch, data: Path):  # type: ignore[no-untyped-def]
    monkeypatch.setenv("LOOMING_DATA", str(data))
    spec = importlib.util.spec_from_file_location("stress_data", ROOT / "scripts" / "stress_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def data(tmp_path: Path) -> Path:
    rng = np.random.default_rng(0)
    for ds in ("dronet-zurich-bicycle", "pulp-himax-collision"):
        seq = tmp_path / "data" / ds / "seq"
        seq.mkdir(parents=True)
        for n in (1, 2, 3):
            cv2.imwrite(str(seq / f"frame_{n}.pgm"), rng.integers(0, 256, (24, 32), dtype=np.uint8))
        (seq / "labels.txt").write_text("0\n0\n1\n")
    return tmp_path / "data"


def test_each_variant_is_a_data_folder_with_the_frames_changed_and_the_labels_kept(
        monkeypatch, tmp_path, data):
    mod = _load(monkeypatch, data)
    out = tmp_path / "out"
    assert mod.main([str(out), "--variants", "x2,half,dark,jpeg"]) == 0
    src = cv2.imread(str(data / "pulp-himax-collision" / "seq" / "frame_2.pgm"), 0)
    for name, shape in (("x2", (48, 64)), ("half", (12, 16)), ("dark", (24, 32)), ("jpeg", (24, 32))):
        seq = out / name / "pulp-himax-collision" / "seq"
        assert (seq / "labels.txt").read_text() == "0\n0\n1\n"
        im = cv2.imread(str(seq / "frame_2.pgm"), 0)
        assert im.shape == shape, name
    dark = cv2.imread(str(out / "dark" / "pulp-himax-collision" / "seq" / "frame_2.pgm"), 0)
    assert np.abs(dark.astype(int) - (src * 0.4).astype(int)).max() <= 1
    assert not (out / "noise").exists()  # only the variants asked for


def test_an_unknown_variant_or_absent_data_is_refused_with_a_sentence(monkeypatch, tmp_path, data,
                                                                      capsys):
    mod = _load(monkeypatch, data)
    assert mod.main([str(tmp_path / "o"), "--variants", "x3"]) == 2
    assert "unknown variant 'x3'" in capsys.readouterr().err
    mod = _load(monkeypatch, tmp_path / "nothing")
    assert mod.main([str(tmp_path / "o")]) == 2
    assert "is absent (set LOOMING_DATA)" in capsys.readouterr().err


def test_drop_keeps_every_other_frame_with_its_label_and_mirror_flips(monkeypatch, tmp_path, data):
    mod = _load(monkeypatch, data)
    out = tmp_path / "out"
    assert mod.main([str(out), "--variants", "drop,drop-odd,mirror,bright"]) == 0
    src_dir = data / "dronet-zurich-bicycle" / "seq"
    even = out / "drop" / "dronet-zurich-bicycle" / "seq"
    assert sorted(p.name for p in even.glob("*.pgm")) == ["frame_2.pgm"]
    assert (even / "labels.txt").read_text() == "0\n"
    odd = out / "drop-odd" / "dronet-zurich-bicycle" / "seq"
    assert sorted(p.name for p in odd.glob("*.pgm")) == ["frame_1.pgm", "frame_3.pgm"]
    assert (odd / "labels.txt").read_text() == "0\n1\n"
    src = cv2.imread(str(src_dir / "frame_3.pgm"), 0)
    assert np.array_equal(cv2.imread(str(odd / "frame_3.pgm"), 0), src)  # dropped, not changed
    mirrored = cv2.imread(str(out / "mirror" / "dronet-zurich-bicycle" / "seq" / "frame_3.pgm"), 0)
    assert np.array_equal(mirrored, src[:, ::-1])
    bright = cv2.imread(str(out / "bright" / "dronet-zurich-bicycle" / "seq" / "frame_3.pgm"), 0)
    assert np.array_equal(bright, np.clip(src * 1.6, 0, 255).astype(np.uint8))


def test_a_sequence_without_its_labels_or_with_a_broken_frame_is_one_sentence(monkeypatch, tmp_path,
                                                                             data, capsys):
    (data / "pulp-himax-collision" / "seq" / "labels.txt").unlink()
    mod = _load(monkeypatch, data)
    assert mod.main([str(tmp_path / "o"), "--variants", "dark"]) == 2
    err = capsys.readouterr().err
    assert "labels.txt" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()  # nothing written before the check
    (data / "pulp-himax-collision" / "seq" / "labels.txt").write_text("0\n0\n1\n")
    (data / "dronet-zurich-bicycle" / "seq" / "frame_2.pgm").write_bytes(b"not an image")
    assert mod.main([str(tmp_path / "o"), "--variants", "dark"]) == 2
    assert "frame_2.pgm is not a readable image" in capsys.readouterr().err
