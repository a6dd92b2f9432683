"""A careless user's stress test of the looming command line (docs/robustness.md).

    .venv/bin/python scripts/stress-cli.py OUT.json [ID,ID,...]

Writes its fixtures and outputs under /tmp/stress. Each case is a command line and what it should give
(refuse: exit 2 with one sentence; ok: exit 0; any: either), run in a forked child of this
process (looming imported once) under a 6 GB address-space limit and a 90 s timeout, and
classified by its exit status and stderr: handled, traceback, crash (a signal), accepted (exit 0
where a refusal was due), unclear (exit 2 without one looming sentence), hang. The messages are
then read by hand (docs/robustness.md gives the judged counts). Set PYTHONPATH to run another
checkout's code.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import sys
import time
from pathlib import Path

import cv2
import numpy as np

FX = Path("/tmp/stress/fx")
RUNS = Path("/tmp/stress/runs")


def fixtures() -> None:
    if FX.exists():
        shutil.rmtree(FX)
    FX.mkdir(parents=True)
    rng = np.random.default_rng(0)
    (FX / "empty.mp4").write_bytes(b"")
    (FX / "text.mp4").write_text("hello, not a video\n")
    (FX / "emptydir").mkdir()
    (FX / "junkdir").mkdir()
    (FX / "junkdir" / "readme.txt").write_text("x")
    (FX / "frames").mkdir()
    for i in range(5):
        cv2.imwrite(str(FX / "frames" / f"f{i}.png"), rng.integers(0, 255, (48, 64, 3), np.uint8))
    (FX / "bin.toml").write_bytes(bytes(range(256)))
    (FX / "latin1.toml").write_bytes("[features]\n# caf\xe9\n".encode("latin-1"))
    (FX / "empty.toml").write_text("")
    (FX / "nan.toml").write_text("[features]\nquality_level = nan\n")
    (FX / "inf.toml").write_text("[features]\nquality_level = inf\n")
    (FX / "hugeint.toml").write_text("[features]\nmax_corners = 1000000000000000000000000000\n")
    (FX / "list.toml").write_text("features = [1, 2]\n")
    (FX / "deep.toml").write_text("[features.sub]\nx = 1\n")
    (FX / "dupkey.toml").write_text("[features]\nmax_corners = 1\nmax_corners = 2\n")
    (FX / "outfile").write_text("a file\n")
    # scenarios
    base = BASE_SCENARIO
    (FX / "sc_ok.toml").write_text(base)
    (FX / "sc_rates.toml").write_text(base.replace("fps = 15.0", "fps = 7.0"))
    (FX / "sc_nanspeed.toml").write_text(base.replace("speed_mps = 1.0", "speed_mps = nan"))
    (FX / "sc_goalbehind.toml").write_text(base.replace("goal_x_m = 2.5", "goal_x_m = -5.0"))
    (FX / "sc_inside.toml").write_text(base.replace("position = [6.0, 0.0]", "position = [0.0, 0.0]"))
    (FX / "sc_noobst.toml").write_text(base.split("[[obstacles]]")[0])
    (FX / "sc_fault_bad.toml").write_text(base + '\n[[faults]]\nkind = "drop"\nstart_s = 3.0\nend_s = 1.0\n')
    (FX / "sc_fault_kind.toml").write_text(base + '\n[[faults]]\nkind = "meteor"\nstart_s = 0.0\nend_s = 1.0\n')
    (FX / "sc_strpos.toml").write_text(base.replace("position = [6.0, 0.0]", 'position = "here"'))
    (FX / "sc_height0.toml").write_text(base.replace("height_m = 4.5", "height_m = 0.0"))
    (FX / "sc_bom.toml").write_bytes(b"\xef\xbb\xbf" + base.encode())
    # sweeps
    (FX / "sw_latin1.toml").write_bytes("[probe]\ntasks = 2\n# caf\xe9\n".encode("latin-1"))
    (FX / "sw_bin.toml").write_bytes(bytes(range(256)))
    (FX / "sw_empty.toml").write_text("")
    (FX / "sw_grid_empty.toml").write_text("[grid]\nfeatures.max_corners = []\n[probe]\ntasks = 2\n")
    (FX / "sw_grid_huge.toml").write_text(
        "[grid]\n" + "".join(f"{k} = [{', '.join(str(v) for v in vs)}]\n" for k, vs in [
            ("features.max_corners", range(100, 140)), ("features.min_distance_px", range(1, 41)),
            ("tracking.window_px", range(5, 45)), ("tracking.max_level", [0, 1, 2, 3]),
            ("clustering.d_theta_px", range(5, 45)), ("clustering.n_theta", range(2, 42))])
        + "[probe]\ntasks = 1\n")
    (FX / "sw_random_huge.toml").write_text("[random]\nsamples = 100000000000\nfeatures.max_corners = [100, 400]\n[probe]\ntasks = 1\n")
    (FX / "sw_runs_huge.toml").write_text('[flights]\nscenarios = ["single-tree"]\nruns = 1000000000000\n')
    (FX / "sw_probe_huge.toml").write_text("[probe]\ntasks = 1000000000000\n")
    (FX / "sw_seed_huge.toml").write_text('[flights]\nscenarios = ["single-tree"]\nseeds = [100000000000000000000000]\n')
    (FX / "sw_workers_huge.toml").write_text("[sweep]\nworkers = 100000\n[probe]\ntasks = 2\n")
    (FX / "sw_grid_mixed.toml").write_text('[grid]\nfeatures.max_corners = [100, "a"]\n[probe]\ntasks = 2\n')
    (FX / "sw_grid_scalar.toml").write_text('[grid]\nfeatures.max_corners = 100\n[probe]\ntasks = 2\n')
    (FX / "sw_grid_nan.toml").write_text('[grid]\nfeatures.quality_level = [nan, 0.1]\n[probe]\ntasks = 2\n')
    (FX / "sw_zip_uneven.toml").write_text('[zip]\nfeatures.max_corners = [100, 200]\ntracking.window_px = [11]\n[probe]\ntasks = 2\n')
    (FX / "sw_random_badrange.toml").write_text('[random]\nsamples = 2\nfeatures.max_corners = [400, 100]\n[probe]\ntasks = 2\n')
    (FX / "sw_random_inf.toml").write_text('[random]\nsamples = 2\nfeatures.quality_level = [0.01, inf]\n[probe]\ntasks = 2\n')
    (FX / "sw_eval_speed.toml").write_text('[[eval]]\nkind = "speed"\ndatasets = ["."]\n')
    (FX / "sw_eval_nods.toml").write_text('[[eval]]\nkind = "collision"\ndatasets = ["nonexistent"]\n')
    (FX / "sw_probe_zero.toml").write_text("[probe]\ntasks = 0\n")
    (FX / "sw_probe_negsleep.toml").write_text("[probe]\ntasks = 2\nsleep_s = -1\n")
    (FX / "sw_name_path.toml").write_text('[sweep]\nname = "../../escaped"\n[probe]\ntasks = 1\nsleep_s = 0\n')
    (FX / "sw_name_empty.toml").write_text('[sweep]\nname = ""\n[probe]\ntasks = 1\nsleep_s = 0\n')
    (FX / "sw_modes_empty.toml").write_text('[sweep]\nmodes = []\n[probe]\ntasks = 1\n')
    (FX / "sw_eval_table.toml").write_text('[eval]\nkind = "collision"\n')
    (FX / "sw_flights_noscen.toml").write_text('[flights]\nruns = 2\n')
    (FX / "sw_ok.toml").write_text("[probe]\ntasks = 2\nsleep_s = 0\n")
    # eval datasets
    (FX / "coll_empty").mkdir()
    seq = FX / "coll_badlabels" / "s0"
    seq.mkdir(parents=True)
    for i in range(5):
        cv2.imwrite(str(seq / f"frame_{i}.pgm"), rng.integers(0, 255, (48, 64), np.uint8))
    (seq / "labels.txt").write_text("0\n0\n1\n")
    seq2 = FX / "coll_label2" / "s0"
    shutil.copytree(seq, seq2)
    (seq2 / "labels.txt").write_text("0\n0\n2\n1\n1\n")
    seq3 = FX / "coll_emptylabels" / "s0"
    shutil.copytree(seq, seq3)
    (seq3 / "labels.txt").write_text("")
    seq4 = FX / "coll_badframe" / "s0"
    shutil.copytree(seq, seq4)
    (seq4 / "labels.txt").write_text("0\n0\n0\n1\n1\n")
    (seq4 / "frame_2.pgm").write_bytes(b"P5\n64 48\n255\n")  # truncated
    seq5 = FX / "coll_sizes" / "s0"
    shutil.copytree(seq, seq5)
    (seq5 / "labels.txt").write_text("0\n0\n0\n1\n1\n")
    cv2.imwrite(str(seq5 / "frame_3.pgm"), rng.integers(0, 255, (96, 128), np.uint8))
    seq6 = FX / "coll_ok" / "s0"
    shutil.copytree(seq, seq6)
    (seq6 / "labels.txt").write_text("0\n0\n0\n1\n1\n")
    mb = FX / "mb_noflo"
    mb.mkdir()
    for n in (10, 11):
        cv2.imwrite(str(mb / f"frame{n}.png"), rng.integers(0, 255, (48, 64), np.uint8))
    shutil.copytree(mb, FX / "mb_badflo")
    (FX / "mb_badflo" / "flow10.flo").write_bytes(b"XXXX" + b"\0" * 100)
    shutil.copytree(mb, FX / "mb_hugeflo")
    (FX / "mb_hugeflo" / "flow10.flo").write_bytes(np.array([202021.25], "<f4").tobytes()
                                                  + np.array([100000, 100000], "<i4").tobytes())
    shutil.copytree(mb, FX / "mb_sizeflo")
    (FX / "mb_sizeflo" / "flow10.flo").write_bytes(np.array([202021.25], "<f4").tobytes()
                                                  + np.array([32, 24], "<i4").tobytes()
                                                  + np.zeros((24, 32, 2), "<f4").tobytes())
    shutil.copytree(mb, FX / "mb_negflo")
    (FX / "mb_negflo" / "flow10.flo").write_bytes(np.array([202021.25], "<f4").tobytes()
                                                 + np.array([-5, 24], "<i4").tobytes())
    cd = FX / "cd_base"
    (cd / "input").mkdir(parents=True)
    (cd / "groundtruth").mkdir()
    for n in range(1, 11):
        cv2.imwrite(str(cd / "input" / f"in{n:06d}.jpg"), rng.integers(0, 255, (48, 64, 3), np.uint8))
        cv2.imwrite(str(cd / "groundtruth" / f"gt{n:06d}.png"), np.zeros((48, 64), np.uint8))
    cv2.imwrite(str(cd / "ROI.bmp"), np.full((48, 64), 255, np.uint8))
    (cd / "temporalROI.txt").write_text("3 10\n")
    for name, troi in [("cd_badtroi", "a b\n"), ("cd_revtroi", "10 3\n"), ("cd_bigtroi", "1 99999\n"),
                       ("cd_emptytroi", ""), ("cd_zerotroi", "0 5\n"), ("cd_onetroi", "5\n")]:
        shutil.copytree(cd, FX / name)
        (FX / name / "temporalROI.txt").write_text(troi)
    shutil.copytree(cd, FX / "cd_noroi")
    (FX / "cd_noroi" / "ROI.bmp").unlink()
    shutil.copytree(cd, FX / "cd_roisize")
    cv2.imwrite(str(FX / "cd_roisize" / "ROI.bmp"), np.full((10, 10), 255, np.uint8))
    # report folders
    (FX / "rep_empty").mkdir()
    (FX / "rep_badjson").mkdir()
    (FX / "rep_badjson" / "summary.json").write_text("{not json")
    (FX / "rep_badjson" / "frames.jsonl").write_text('{"frame": 0}\n{"fra')
    (FX / "rep_listjson").mkdir()
    (FX / "rep_listjson" / "summary.json").write_text("[1, 2, 3]")
    (FX / "rep_results").mkdir()
    (FX / "rep_results" / "results.json").write_text('{"runs": "many"}')
    (FX / "rep_eval").mkdir()
    (FX / "rep_eval" / "collision.json").write_text('{"evaluation": "collision", "overall": null}')
    (FX / "rep_binsummary").mkdir()
    (FX / "rep_binsummary" / "summary.json").write_bytes(bytes(range(256)))
    (FX / "rep_video").mkdir()
    (FX / "rep_video" / "annotated.mp4").write_text("not a video")
    (FX / "rep_video" / "summary.json").write_text('{"processed": 1}')


BASE_SCENARIO = """
name = "signals"
description = "short runs to stop mid-way"
[drone]
start = [0.0, 0.0, 1.0]
speed_mps = 1.0
radius_m = 0.3
goal_x_m = 2.5
max_time_s = 5.0
[camera]
width = 160
height = 120
hfov_deg = 90.0
fps = 15.0
latency_s = 0.0
noise_std = 2.0
[scene]
backdrop_trees = 2
[[obstacles]]
kind = "tree"
position = [6.0, 0.0]
radius_m = 0.3
height_m = 4.5
"""

R, OK, ANY = "refuse", "ok", "any"
S = str(FX)


def cases() -> list[tuple[str, list[str], str]]:
    c: list[tuple[str, list[str], str]] = []
    o = str(RUNS / "{id}")

    def add(cid: str, argv: list[str], want: str) -> None:
        c.append((cid, [a.replace("{out}", o.replace("{id}", cid)) for a in argv], want))

    syn = ["run", "synthetic", "--out", "{out}", "--no-progress", "--no-video", "--max-frames", "5"]
    # global
    add("g-noargs", [], R)
    add("g-bogus", ["bogus"], R)
    add("g-run-noarg", ["run"], R)
    add("g-verbose-only", ["-vvvv"], R)
    # run options
    for v in ("0", "-1", "1e3", "nan", "99999999999999999999", "1.5", ""):
        add(f"run-maxframes-{v or 'empty'}", ["run", "synthetic", "--out", "{out}", "--no-progress", "--max-frames", v], R)
    for v in ("0", "-1", "inf", "nan", "1e9", "abc"):
        add(f"run-fps-{v}", [*syn, "--fps", v], R)
    add("run-mode-bogus", [*syn, "--mode", "bogus"], R)
    add("run-mode-empty", [*syn, "--mode", ""], R)
    add("run-mode-case", [*syn, "--mode", "PROPOSED"], ANY)
    for v in ("foo", "a.b=", "=1", "features.=3", "features.max_corners=1e9",
              "features.max_corners=nan", "features.quality_level=inf", "decision.on_threshold=[1,2]",
              "features.max_corners=true", "features.max_corners=1.5", "features.max_corners=-5",
              "foreground.method=MOG", "foreground.roi=[0,0,1,1,1]", "foreground.roi=[1,1,0,0]",
              "features.max_corners= 100", "features.max_corners=0x10", "features.max_corners=１００",
              "tracking.max_level=100", "safety.stale_after_s=0", "safety.land_after_s=-1",
              "decision.off_threshold=0.9"):
        add(f"run-set-{v}", [*syn, "--set", v], R if v != "features.max_corners= 100" else ANY)
    for f in ("bin.toml", "latin1.toml", "nan.toml", "inf.toml", "hugeint.toml", "list.toml",
              "deep.toml", "dupkey.toml"):
        add(f"run-config-{f}", [*syn, "--config", f"{S}/{f}"], R)
    add("run-config-empty", [*syn, "--config", f"{S}/empty.toml"], OK)
    add("run-config-dir", [*syn, "--config", S], R)
    add("run-config-devnull", [*syn, "--config", "/dev/null"], R)
    add("run-config-missing", [*syn, "--config", f"{S}/nope.toml"], R)
    add("run-config-preset-typo", [*syn, "--config", "thesiss"], R)
    # sources
    add("run-src-empty-mp4", ["run", f"{S}/empty.mp4", "--out", "{out}", "--no-progress"], R)
    add("run-src-text-mp4", ["run", f"{S}/text.mp4", "--out", "{out}", "--no-progress"], R)
    add("run-src-emptydir", ["run", f"{S}/emptydir", "--out", "{out}", "--no-progress"], R)
    add("run-src-junkdir", ["run", f"{S}/junkdir", "--out", "{out}", "--no-progress"], R)
    add("run-src-emptystr", ["run", "", "--out", "{out}", "--no-progress"], R)
    add("run-src-cam-abc", ["run", "cam:abc", "--out", "{out}", "--no-progress"], R)
    add("run-src-cam-neg", ["run", "cam:-1", "--out", "{out}", "--no-progress"], R)
    add("run-src-cam-99", ["run", "cam:99", "--out", "{out}", "--no-progress"], R)
    add("run-src-devnull", ["run", "/dev/null", "--out", "{out}", "--no-progress"], R)
    add("run-src-toml", ["run", f"{S}/nan.toml", "--out", "{out}", "--no-progress"], R)
    add("run-src-url", ["run", "http://127.0.0.1:9/x.mp4", "--out", "{out}", "--no-progress"], R)
    add("run-topic-on-folder", ["run", f"{S}/frames", "--topic", "/cam", "--out", "{out}", "--no-progress"], ANY)
    add("run-frames-ok", ["run", f"{S}/frames", "--out", "{out}", "--no-progress"], OK)
    # outputs
    add("run-out-devnull", ["run", "synthetic", "--out", "/dev/null", "--no-progress", "--max-frames", "3"], R)
    add("run-out-file", ["run", "synthetic", "--out", f"{S}/outfile", "--no-progress", "--max-frames", "3"], R)
    add("run-out-proc", ["run", "synthetic", "--out", "/proc/looming", "--no-progress", "--max-frames", "3"], R)
    add("run-out-longname", ["run", "synthetic", "--out", "/tmp/" + "x" * 300, "--no-progress", "--max-frames", "3"], R)
    add("run-out-source", ["run", f"{S}/frames", "--out", f"{S}/frames", "--no-progress"], ANY)
    add("run-record-nodir", [*syn, "--record", str(RUNS / "new" / "dir" / "x.mcap")], R)
    add("run-record-dir", [*syn, "--record", S], R)
    add("run-record-notmcap", [*syn, "--record", str(RUNS / "x.txt")], ANY)
    for v in ("70000", "-1", "abc", "nan"):
        add(f"run-foxport-{v}", [*syn, "--foxglove", "--foxglove-port", v], R)
    add("run-foxhost-bogus", [*syn, "--foxglove", "--foxglove-host", "999.1.1.1", "--foxglove-port", "0"], R)
    add("run-rerunsave-nodir", [*syn, "--rerun-save", str(RUNS / "new" / "x.rrd")], R)
    # sim
    sim = ["sim", f"{S}/sc_ok.toml", "--out", "{out}", "--no-progress"]
    for v in ("0", "-1", "1e9", "nan", "abc"):
        add(f"sim-runs-{v}", [*sim, "--runs", v], R)
    for v in ("4294967296", "nan", "1.5", "abc"):
        add(f"sim-seed-{v}", [*sim, "--seed", v], R)
    for f in ("sc_rates", "sc_nanspeed", "sc_fault_bad", "sc_fault_kind", "sc_strpos", "sc_height0"):
        add(f"sim-{f}", ["sim", f"{S}/{f}.toml", "--out", "{out}", "--no-progress"], R)
    for f in ("sc_goalbehind", "sc_inside", "sc_noobst", "sc_bom"):
        add(f"sim-{f}", ["sim", f"{S}/{f}.toml", "--out", "{out}", "--no-progress"], ANY)
    add("sim-scen-dir", ["sim", S, "--out", "{out}", "--no-progress"], R)
    add("sim-scen-bin", ["sim", f"{S}/bin.toml", "--out", "{out}", "--no-progress"], R)
    add("sim-scen-typo", ["sim", "single-tre", "--out", "{out}", "--no-progress"], R)
    add("sim-out-file", ["sim", f"{S}/sc_ok.toml", "--out", f"{S}/outfile", "--no-progress"], R)
    add("sim-record-nodir", [*sim, "--record", str(RUNS / "new" / "dir" / "x.mcap")], R)
    # eval
    add("ev-none", ["eval"], R)
    add("ev-bogus", ["eval", "bogus", S], R)
    add("ev-coll-empty", ["eval", "collision", f"{S}/coll_empty", "--out", "{out}"], R)
    add("ev-coll-missing", ["eval", "collision", f"{S}/nope", "--out", "{out}"], R)
    add("ev-coll-file", ["eval", "collision", f"{S}/outfile", "--out", "{out}"], R)
    for d in ("coll_badlabels", "coll_label2", "coll_emptylabels", "coll_badframe", "coll_sizes"):
        add(f"ev-{d}", ["eval", "collision", f"{S}/{d}", "--out", "{out}", "--no-progress"], R if d != "coll_sizes" else ANY)
    for v in ("0", "-1", "nan", "inf", "1e9"):
        add(f"ev-coll-fps-{v}", ["eval", "collision", f"{S}/coll_ok", "--out", "{out}", "--fps", v], R)
    for v in ("-1", "nan", "inf", "1e9"):
        add(f"ev-coll-clear-{v}", ["eval", "collision", f"{S}/coll_ok", "--out", "{out}", "--clear-s", v], R)
    add("ev-coll-gap-bogus", ["eval", "collision", f"{S}/coll_ok", "--out", "{out}", "--gap", "skip"], R)
    add("ev-coll-out-file", ["eval", "collision", f"{S}/coll_ok", "--out", f"{S}/outfile", "--no-progress"], R)
    add("ev-coll-out-empty", ["eval", "collision", f"{S}/coll_ok", "--out", "", "--no-progress"], R)
    add("ev-coll-twice", ["eval", "collision", f"{S}/coll_ok", f"{S}/coll_ok", "--out", "{out}", "--no-progress"], ANY)
    add("ev-coll-ok", ["eval", "collision", f"{S}/coll_ok", "--out", "{out}", "--no-progress"], OK)
    for d in ("mb_noflo", "mb_badflo", "mb_hugeflo", "mb_sizeflo", "mb_negflo"):
        add(f"ev-tr-{d}", ["eval", "tracking", f"{S}/{d}", "--out", "{out}", "--no-progress"], R)
    add("ev-tr-emptydir", ["eval", "tracking", f"{S}/emptydir", "--out", "{out}"], R)
    for v in ("0", "-1", "nan", "inf"):
        add(f"ev-tr-tol-{v}", ["eval", "tracking", f"{S}/mb_sizeflo", "--out", "{out}", "--tolerance", v], R)
    for d in ("cd_badtroi", "cd_revtroi", "cd_bigtroi", "cd_emptytroi", "cd_zerotroi", "cd_onetroi",
              "cd_noroi", "cd_roisize"):
        add(f"ev-fg-{d}", ["eval", "foreground", f"{S}/{d}", "--out", "{out}", "--no-progress"], R)
    for v in ("0", "-5", "nan", "1e99"):
        add(f"ev-fg-limit-{v}", ["eval", "foreground", f"{S}/cd_base", "--out", "{out}", "--limit", v], R)
    add("ev-fg-ok", ["eval", "foreground", f"{S}/cd_base", "--out", "{out}", "--no-progress"], OK)
    sp = ["eval", "speed", "--synthetic", "--out", "{out}", "--no-progress", "--frames", "6"]
    for v in ("0", "", "1,,2", "100000", "-5", "abc", "nan", "100,100"):
        add(f"ev-sp-budgets-{v or 'empty'}", [*sp, "--budgets", v], R if v not in ("", "100,100") else ANY)
    for v in ("2", "0", "nan"):
        add(f"ev-sp-frames-{v}", ["eval", "speed", "--synthetic", "--out", "{out}", "--frames", v], R)
    for v in ("0", "-1", "nan", "2"):
        add(f"ev-sp-quality-{v}", [*sp, "--budgets", "50", "--quality", v], R)
    add("ev-sp-video-missing", ["eval", "speed", "--video", f"{S}/nope.mp4", "--out", "{out}"], R)
    add("ev-sp-video-text", ["eval", "speed", "--video", f"{S}/text.mp4", "--out", "{out}"], R)
    add("ev-sp-video-dir", ["eval", "speed", "--video", f"{S}/frames", "--out", "{out}", "--budgets", "50", "--no-progress"], ANY)
    # experiments
    ex = ["experiments", "--out", "{out}", "--no-progress"]
    for v in ("bogus", "", ",", "proposed,proposed", "proposed,,flow-only"):
        add(f"ex-modes-{v or 'empty'}", [*ex, "--modes", v, "--runs", "1", "--suite", "thesis"], R if v not in ("",) else ANY)
    for v in ("", "x", "-1", "d,x", "1.5", "99999999999"):
        add(f"ex-seeds-{v or 'empty'}", [*ex, "--seeds", v, "--runs", "1", "--modes", "proposed", "--suite", "thesis"], R if v else ANY)
    for v in ("0", "-1", "257", "nan"):
        add(f"ex-workers-{v}", [*ex, "--workers", v], R)
    for v in ("0", "-1", "10001", "nan"):
        add(f"ex-runs-{v}", [*ex, "--runs", v], R)
    add("ex-suite-bogus", [*ex, "--suite", "bogus"], R)
    add("ex-out-file", ["experiments", "--out", f"{S}/outfile", "--runs", "1", "--modes", "proposed"], R)
    add("ex-set-bad", [*ex, "--set", "features.max_corners=nan"], R)
    add("ex-mode-opt", [*ex, "--mode", "proposed"], R)
    # sweep
    for f in ("sw_latin1", "sw_bin", "sw_empty", "sw_grid_empty", "sw_grid_huge", "sw_random_huge",
              "sw_runs_huge", "sw_probe_huge", "sw_seed_huge", "sw_workers_huge", "sw_grid_mixed",
              "sw_grid_scalar", "sw_grid_nan", "sw_zip_uneven", "sw_random_badrange", "sw_random_inf",
              "sw_eval_speed", "sw_eval_nods", "sw_probe_zero", "sw_probe_negsleep", "sw_name_path",
              "sw_modes_empty", "sw_eval_table", "sw_flights_noscen", "sw_name_empty"):
        add(f"sw-{f}", ["sweep", f"{S}/{f}.toml", "--out", "{out}", "--no-progress", "--workers", "1"], R)
    add("sw-missing", ["sweep", f"{S}/nope.toml", "--out", "{out}"], R)
    add("sw-dir", ["sweep", S, "--out", "{out}"], R)
    for v in ("0", "-1", "abc", "100000"):
        add(f"sw-workers-{v}", ["sweep", f"{S}/sw_ok.toml", "--out", "{out}", "--no-progress", "--workers", v], R)
    add("sw-set-bad", ["sweep", f"{S}/sw_ok.toml", "--out", "{out}", "--set", "x"], R)
    add("sw-out-file", ["sweep", f"{S}/sw_ok.toml", "--out", f"{S}/outfile", "--no-progress", "--workers", "1"], R)
    add("sw-out-empty", ["sweep", f"{S}/sw_ok.toml", "--out", "", "--no-progress", "--workers", "1"], R)
    add("sw-ok", ["sweep", f"{S}/sw_ok.toml", "--out", "{out}", "--no-progress", "--workers", "1"], OK)
    add("sw-dry", ["sweep", f"{S}/sw_grid_huge.toml", "--dry-run"], R)
    # bench
    bn = ["bench", "--input", "synthetic", "--frames", "3", "--warmup", "0", "--size", "64x48", "--no-progress"]
    for v in ("0x0", "5000x5000", "abc", "64x", "-64x48", "64X48", "1e2x48"):
        add(f"bn-size-{v}", ["bench", "--input", "synthetic", "--frames", "3", "--size", v], R if v != "64X48" else ANY)
    for opt, v in (("--frames", "0"), ("--threads", "0"), ("--rate", "0"), ("--rounds", "0"),
                   ("--passes", "0"), ("--warmup", "-1"), ("--slow-ms", "nan"), ("--threads", "1000")):
        add(f"bn{opt}-{v}", [*bn, opt, v], R)
    add("bn-input-missing", ["bench", "--input", f"{S}/nope.mp4", "--frames", "3"], R)
    add("bn-input-simbogus", ["bench", "--input", "sim:nope", "--frames", "3"], R)
    add("bn-input-text", ["bench", "--input", f"{S}/text.mp4", "--frames", "3"], R)
    add("bn-input-emptydir", ["bench", "--input", f"{S}/emptydir", "--frames", "3"], R)
    # report
    for d in ("rep_empty", "rep_badjson", "rep_listjson", "rep_results", "rep_eval", "rep_binsummary", "rep_video"):
        add(f"rp-{d}", ["report", f"{S}/{d}", "--out", str(RUNS / f"{d}.html")], ANY)
    add("rp-missing", ["report", f"{S}/nope"], R)
    add("rp-file", ["report", f"{S}/outfile"], R)
    ok = str(RUNS / "run-frames-ok")  # written by the case run-frames-ok above
    for v in ("nan", "inf", "-1", "abc"):
        add(f"rp-maxmb-{v}", ["report", ok, "--max-video-mb", v, "--out", str(RUNS / "m.html")], R)
    add("rp-out-nodir", ["report", ok, "--out", "/nonexistent-looming/dir/r.html"], R)
    add("rp-out-dir", ["report", ok, "--out", S], R)
    add("rp-ok", ["report", ok, "--out", str(RUNS / "ok.html")], OK)
    # config
    add("cf-bogus", ["config", "bogus"], R)
    add("cf-set-bad", ["config", "show", "--set", "features.max_corners"], R)
    add("cf-set-nan", ["config", "show", "--set", "features.quality_level=NaN"], R)
    add("cf-set-unknown", ["config", "show", "--set", "features.max_cornerz=3"], R)
    add("cf-set-stage", ["config", "show", "--set", "featurez.max_corners=3"], R)
    add("cf-show-ok", ["config", "show", "--bare"], OK)
    # fly (dry runs on files only: no network)
    fl = ["fly", "--vehicle", "tello", "--connect", "127.0.0.1", "--source", f"{S}/frames", "--dry-run", "--out", "{out}", "--no-progress"]
    add("fl-vehicle-bogus", ["fly", "--vehicle", "bogus", "--connect", "x", "--dry-run", "--source", f"{S}/frames"], R)
    for v in ("0", "-5", "inf", "1e9", "abc"):
        add(f"fl-duration-{v}", [*fl, "--duration", v], R)
    add("fl-source-missing", ["fly", "--vehicle", "tello", "--connect", "127.0.0.1", "--source", f"{S}/nope.mp4", "--dry-run", "--out", "{out}"], R)
    add("fl-source-text", ["fly", "--vehicle", "tello", "--connect", "127.0.0.1", "--source", f"{S}/text.mp4", "--dry-run", "--out", "{out}"], R)
    add("fl-source-emptydir", ["fly", "--vehicle", "tello", "--connect", "127.0.0.1", "--source", f"{S}/emptydir", "--dry-run", "--out", "{out}", "--no-progress"], R)
    add("fl-out-file", ["fly", "--vehicle", "tello", "--connect", "127.0.0.1", "--source", f"{S}/frames", "--dry-run", "--out", f"{S}/outfile"], R)
    add("fl-mavlink-nosource", ["fly", "--vehicle", "mavlink", "--connect", "udpin:127.0.0.1:14999", "--dry-run", "--out", "{out}"], R)
    add("fl-mavlink-badaddr", ["fly", "--vehicle", "mavlink", "--connect", "garbage:::", "--source", f"{S}/frames", "--out", "{out}", "--no-progress"], R)
    add("fl-set-safety", [*fl, "--set", "safety.command_rate_hz=0"], R)
    add("fl-ok", fl, OK)
    return c


ONE_LINE = re.compile(r"^(looming( [\w-]+)*: error: |usage: |looming: stopped)")


def classify(cid: str, argv: list[str], want: str, rc: int | None, err: str, dt: float) -> tuple[str, str]:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    last = lines[-1] if lines else ""
    if rc is None:
        return "hang", f"no end in {dt:.0f} s"
    if "Traceback" in err:
        exc = [ln for ln in lines if re.match(r"^\w+(\.\w+)*(Error|Exception|Interrupt)\b", ln)]
        return "traceback", (exc[-1] if exc else last)[:300]
    if rc < 0 or rc not in (0, 1, 2, 129, 130, 143, 98):
        return "crash", f"rc={rc} {last[:200]}"
    if want == "refuse" and rc == 0:
        return "accepted", last[:200]
    if rc == 2 and not ONE_LINE.match(last):
        return "unclear", last[:300]
    return "handled", last[:300]


def run_forked(argv: list[str], timeout_s: float = 90.0) -> tuple[int | None, str]:
    """``looming argv`` in a forked child of this process (looming already imported): exit code
    (negative: killed by a signal, None: timed out) and stderr."""
    import resource
    import signal
    import tempfile
    import traceback

    err = tempfile.TemporaryFile()
    pid = os.fork()
    if pid == 0:  # the child
        code = 99
        try:
            os.chdir("/tmp/stress/runs")
            null = os.open(os.devnull, os.O_RDWR)
            os.dup2(null, 0)
            os.dup2(null, 1)
            os.dup2(err.fileno(), 2)
            os.setpriority(os.PRIO_PROCESS, 0, 10)
            resource.setrlimit(resource.RLIMIT_AS, (6_000_000_000, 6_000_000_000))
            for s_ in (signal.SIGINT, signal.SIGTERM):
                signal.signal(s_, signal.SIG_DFL)
            from looming._cli.main import main as cli

            try:
                code = cli(argv)
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
        except BaseException:  # noqa: BLE001
            traceback.print_exc()
            code = 98
        finally:
            try:
                sys.stderr.flush()
            except Exception:  # noqa: BLE001
                pass
            os._exit(code if isinstance(code, int) else 97)
    t0 = time.monotonic()
    status = None
    while time.monotonic() - t0 < timeout_s:
        done, st = os.waitpid(pid, os.WNOHANG)
        if done:
            status = st
            break
        time.sleep(0.02)
    if status is None:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        rc = None
    elif os.WIFSIGNALED(status):
        rc = -os.WTERMSIG(status)
    else:
        rc = os.WEXITSTATUS(status)
    err.seek(0)
    return rc, err.read().decode("utf-8", "replace")


def main() -> None:
    outfile = Path(sys.argv[1])
    fixtures()
    if RUNS.exists():
        shutil.rmtree(RUNS)
    RUNS.mkdir(parents=True)
    only = set(sys.argv[2].split(",")) if len(sys.argv) > 2 and sys.argv[2] else None
    from looming._cli.main import build_parser

    build_parser()  # every subcommand's module imported once, before the forks
    import looming

    print("looming from", looming.__file__, flush=True)
    results = []
    for cid, argv, want in cases():
        if only and cid not in only:
            continue
        t0 = time.monotonic()
        rc, err = run_forked(argv)
        dt = time.monotonic() - t0
        kind, msg = classify(cid, argv, want, rc, err, dt)
        results.append({"id": cid, "argv": argv, "want": want, "rc": rc, "kind": kind, "msg": msg,
                        "s": round(dt, 1)})
        print(f"{kind:10s} {cid:38s} rc={rc} {dt:5.1f}s  {msg[:150]}", flush=True)
    outfile.write_text(json.dumps(results, indent=1))
    counts: dict[str, int] = {}
    for r in results:
        counts[r["kind"]] = counts.get(r["kind"], 0) + 1
    print(len(results), "cases:", counts)


if __name__ == "__main__":
    main()
