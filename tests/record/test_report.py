"""``looming report DIR``: one self-contained page, rendered by a real headless chromium: its
images decode and its video loads, for a run, a simulator output and an evaluation."""

from __future__ import annotations

import json
import re
import time

import pytest

from looming._cli.main import main
from tests.record.browser import chromium

#: what the page reports about itself once it has loaded
PROBE = """
const imgs = [...document.images];
const vids = [...document.querySelectorAll('video')];
return {title: document.title,
        sections: [...document.querySelectorAll('section h2')].map(h => h.textContent),
        images: imgs.map(i => [i.complete, i.naturalWidth, i.naturalHeight]),
        videos: vids.map(v => [v.readyState, v.videoWidth, v.videoHeight, v.duration]),
        tables: document.querySelectorAll('table').length,
        external: [...document.querySelectorAll('[src]')].map(e => e.getAttribute('src'))
                   .filter(s => !s.startsWith('data:'))};
"""


def _load(driver, path, timeout_s=20.0):
    driver.get(path.resolve().as_uri())
    deadline = time.monotonic() + timeout_s
    while True:
        state = driver.execute_script(PROBE)
        ready = all(c and w > 0 for c, w, _ in state["images"]) and all(
            r >= 2 for r, *_ in state["videos"])  # HAVE_CURRENT_DATA: a frame is decoded
        if ready or time.monotonic() > deadline:
            return state
        time.sleep(0.2)


def test_a_run_report_renders_with_its_images_and_video(recorded, clip, tmp_path):
    import cv2

    out, records = recorded
    cap = cv2.VideoCapture(str(clip))
    size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    cap.release()
    page = tmp_path / "run.html"
    assert main(["report", str(out), "--out", str(page)]) == 0
    html = page.read_text()
    assert not re.search(r"(src|href)=\"(https?:)?//", html)  # nothing fetched from a network
    with chromium() as driver:
        state = _load(driver, page)
        driver.save_screenshot(str(tmp_path / "run.png"))
    assert state["sections"] == ["Run"]
    assert state["external"] == []
    # the moments (first approaching, first avoidance, highest risk) and the four figures
    moments = [r for r in records if r["command"] != "forward" or r["obstacles"]]
    assert moments
    assert 5 <= len(state["images"]) <= 7 and all(w > 100 for _, w, _ in state["images"])
    assert "<h3>Moments</h3>" in html and "first avoidance (" in html
    (ready, width, height, duration), = state["videos"]
    assert ready >= 2 and (width, height) == size
    assert duration == pytest.approx(len(records) / 15.0, abs=0.2)
    assert state["tables"] >= 3
    assert (tmp_path / "run.png").stat().st_size > 10_000




def test_a_sim_output_report(tmp_path, short_scenario):
    sim = tmp_path / "sim"
    scenario = short_scenario
    assert main(["sim", str(scenario), "--runs", "1", "--out", str(sim), "--no-progress",
                 "--video"]) == 0
    assert main(["report", str(sim)]) == 0
    results = json.loads((sim / "results.json").read_text())
    with chromium() as driver:
        state = _load(driver, sim / "report.html", timeout_s=30)
    assert state["sections"][0].startswith("Simulator: short-tree")
    assert len(state["images"]) == 1 and state["images"][0][1] > 300  # paths.png
    assert len(state["videos"]) == 1 and state["videos"][0][0] >= 2
    html = (sim / "report.html").read_text()
    assert f"<td>{results['runs'][0]['end']}</td>" in html


def test_an_evaluation_report_has_its_per_sequence_table(tmp_path):
    from looming.eval.common import Report, new_figure

    rep = Report("collision", "Collision")
    rep.overall.update({"auc": 0.81, "f1": 0.6})
    rep.data.update({"fps": 10.0, "sequences": {"seq_a": {"frames": 30, "auc": 0.9, "f1": 0.7},
                                                "seq_b": {"frames": 40, "auc": 0.7, "f1": 0.5}},
                     "frames": {"seq_a": {"score": [0.1] * 30}}})
    fig, ax = new_figure()
    ax.plot([0, 1], [0, 1])
    rep.plot("collision_roc.png", fig)
    rep.write(tmp_path)
    assert main(["report", str(tmp_path)]) == 0
    html = (tmp_path / "report.html").read_text()
    assert "<th>sequence</th><th>frames</th><th>auc</th><th>f1</th>" in html
    assert "<td>seq_b</td><td class=\"num\">40</td>" in html
    with chromium() as driver:
        state = _load(driver, tmp_path / "report.html")
    assert state["sections"] == ["Evaluation: collision"]
    assert len(state["images"]) == 1 and state["images"][0][1] > 100


def test_a_folder_without_output_is_one_clear_sentence(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "holds no looming output" in err and "Traceback" not in err
    assert main(["report", str(tmp_path / "missing")]) == 2
    assert "is not a folder" in capsys.readouterr().err
