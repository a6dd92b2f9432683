"""SIGINT, SIGTERM and SIGHUP sent mid-way, from another process, to the commands that work over
many sequences or in a pool of workers: ``looming eval``, ``looming experiments`` and ``looming
sweep``. Each must stop promptly (a busy pool too), write what finished marked with how it
ended, and exit with 128 + the signal's number and one line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tests.cli.test_signals import EXIT, SIGNALS, start, wait_for
from tests.eval.conftest import _write_sequence


def children(pid: int) -> set[int]:
    """The worker processes of ``pid`` (Linux /proc: its children but multiprocessing's resource
    tracker, which ends with it), empty where that is not readable."""
    try:
        kids = {int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()}
    except OSError:
        return set()
    workers = set()
    for kid in kids:
        try:
            if b"resource_tracker" not in Path(f"/proc/{kid}/cmdline").read_bytes():
                workers.add(kid)
        except OSError:
            pass
    return workers


def gone_after(workers: set[int], limit_s: float = 5.0) -> float:
    """Seconds until every process of ``workers`` has ended (at most ``limit_s``)."""
    t0 = time.monotonic()
    while [w for w in workers if alive(w)] and time.monotonic() - t0 < limit_s:
        time.sleep(0.02)
    return time.monotonic() - t0


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


class StderrReader:
    """Reads a process's stderr in a thread (tqdm's progress: ``12/240``)."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.text = ""
        self._thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._thread.start()

    def _read(self, proc: subprocess.Popen) -> None:
        assert proc.stderr is not None
        while True:
            chunk = proc.stderr.read(1)
            if not chunk:
                return
            self.text += chunk

    def progress(self) -> int:
        import re

        found = re.findall(r"(\d+)/\d+ \[", self.text)
        return int(found[-1]) if found else 0

    def finish(self) -> str:
        self._thread.join(10)
        return self.text


# -- looming eval ---------------------------------------------------------------------------------

N_SEQ, N_FRAMES = 8, 60


@pytest.fixture(scope="module")
def collision_data(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("collision")
    for k in range(N_SEQ):
        _write_sequence(root / f"seq{k}", list(range(N_FRAMES)),
                        [0] * (N_FRAMES - 15) + [1] * 15, seed=k)
    return root


@pytest.mark.parametrize("signame", SIGNALS)
def test_eval_collision_stopped_mid_way_writes_the_finished_sequences(collision_data, tmp_path,
                                                                      signame):
    out = tmp_path / "eval"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "looming", "eval", "collision",
                             str(collision_data), "--out", str(out), "--no-onsets"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    err = StderrReader(proc)
    try:
        wait_for(proc, lambda: err.progress() >= 2 * N_FRAMES + 5)  # into the third sequence
        proc.send_signal(getattr(signal, signame))
        proc.wait(timeout=60)
    finally:
        proc.kill()
    text = err.finish()
    assert proc.returncode == EXIT[signame], text
    assert "Traceback" not in text
    last = text.strip().splitlines()[-1]
    assert last.startswith(f"looming: stopped by {signame}; kept the ") and "collision.json" in last
    doc = json.loads((out / "collision.json").read_text())
    assert doc["ended"] == signame
    done = doc["done"]["sequences"]
    assert 2 <= done < N_SEQ and doc["done"]["planned"] == N_SEQ
    assert len(doc["sequences"]) == done  # the report is over the finished ones
    assert doc["overall"]["frames"] == done * N_FRAMES
    assert f"Stopped by {signame} after {done} of {N_SEQ} sequences" in \
        (out / "collision.md").read_text()


# -- looming experiments ---------------------------------------------------------------------------

@pytest.mark.parametrize("signame", ["SIGTERM", "SIGINT"])
def test_experiments_with_a_busy_pool_stop_at_once(tmp_path, signame):
    pytest.importorskip("panda3d.core", reason="the simulator needs panda3d (looming[sim])")
    out = tmp_path / "exp"
    result = out / "experiments.json"

    def runs_done() -> int:
        try:
            return int(json.loads(result.read_text())["runs_done"])
        except (OSError, ValueError, KeyError):
            return 0

    proc = start(["experiments", "--suite", "thesis", "--modes", "proposed", "--runs", "3",
                  "--workers", "2", "--out", str(out), "--no-progress"])
    workers: set[int] = set()
    try:
        wait_for(proc, lambda: runs_done() >= 1, 300.0)
        workers = children(proc.pid)
        proc.send_signal(getattr(signal, signame))
        stop_s = gone_after(workers)  # the pool, before the tables are written
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
        for w in workers:
            if alive(w):
                os.kill(w, signal.SIGKILL)
    assert proc.returncode == EXIT[signame], err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith(f"looming: stopped by {signame}; kept the ")
    # a flight takes several seconds: the pool did not fly its other runs first
    assert len(workers) == 2 and stop_s < 5.0, f"the workers took {stop_s:.1f} s to stop"
    doc = json.loads(result.read_text())
    assert doc["ended"] == signame and doc["runs_planned"] == 9
    assert 1 <= doc["runs_done"] < 9
    assert sum(row["runs"] for row in doc["table"]) == doc["runs_done"]
    assert (out / "experiments.md").exists()
    # no --config: the flights' base, and the tables say so
    assert (doc["strategy"], doc["space"]) == ("gaps", True)
    assert "Controller: `gaps` (decision.strategy), the space stage on." in (
        out / "experiments.md").read_text()


# -- looming sweep ---------------------------------------------------------------------------------

@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP"])
def test_sweep_with_a_busy_pool_stops_at_once_and_says_how(tmp_path, signame):
    spec = tmp_path / "probe.toml"
    # tasks long beside the signal's latency on a loaded machine: only those under way can end
    spec.write_text("[probe]\ntasks = 60\nsleep_s = 1.5\n")
    out = tmp_path / "out"
    results = out / "results.jsonl"

    def stored() -> int:
        return len(results.read_bytes().splitlines()) if results.exists() else 0

    proc = start(["sweep", str(spec), "--out", str(out), "--workers", "2", "--no-progress"])
    workers: set[int] = set()
    try:
        wait_for(proc, lambda: stored() >= 3)
        # the two workers' tasks end in pairs: a moment later both are inside their next
        # 1.5 s tasks, so no result is being written between the count and the signal
        time.sleep(0.4)
        workers = children(proc.pid)
        at_signal = stored()
        proc.send_signal(getattr(signal, signame))
        stop_s = gone_after(workers)  # the pool, before the tables are written
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
        for w in workers:
            if alive(w):
                os.kill(w, signal.SIGKILL)
    assert proc.returncode == EXIT[signame], err
    assert "Traceback" not in err
    assert f"stopped by {signame}" in err.strip().splitlines()[-1]
    assert len(workers) >= 2 and stop_s < 5.0, f"the workers took {stop_s:.1f} s to stop"
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["ended"] == signame and meta["interrupted"] is True
    # at most the tasks under way when the signal came finished after it
    assert at_signal <= meta["ran"] <= at_signal + 2 and stored() == meta["ran"]


def test_the_workers_die_with_a_killed_sweep(tmp_path):
    """kill -9 cannot be handled: the workers go with the driver (Linux), not on with its
    tasks."""
    if not sys.platform.startswith("linux"):
        pytest.skip("the workers follow their driver on Linux (PR_SET_PDEATHSIG)")
    spec = tmp_path / "probe.toml"
    spec.write_text("[probe]\ntasks = 4\nsleep_s = 60\n")  # tasks far longer than the test
    out = tmp_path / "out"
    proc = start(["sweep", str(spec), "--out", str(out), "--workers", "2", "--no-progress"])
    workers: set[int] = set()
    try:
        wait_for(proc, lambda: len(children(proc.pid)) >= 2)
        time.sleep(1.0)  # in their tasks
        workers = children(proc.pid)
        proc.kill()
        proc.wait(timeout=10)
        gone_after(workers, 15.0)  # a worker still loading goes when it gets to its tasks
    finally:
        proc.kill()
        left = [w for w in workers if alive(w)]
        for w in left:
            os.kill(w, signal.SIGKILL)
    assert len(workers) >= 2
    assert not left, "worker processes outlived their driver"
