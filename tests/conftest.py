"""Shared fixtures. Real third-party data lives in ../shared/data (outside the repository); tests
that need it skip with the reason when it is absent."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"


def data_path(*parts: str) -> Path:
    """A path under ../shared/data, or skip the test saying what is missing."""
    p = DATA.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"needs the shared data set {p} (not present outside the looming workplace)")
    return p


def pytest_configure(config: pytest.Config) -> None:
    """The commands the tests start get the stop signals a terminal's foreground job gets: a
    suite started as a shell's background job (SIGINT ignored) or under ``nohup`` (SIGHUP
    ignored) would hand the ignoring on, and looming keeps an ignored signal ignored."""
    import signal

    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if hasattr(signal, "SIGHUP") and signal.getsignal(signal.SIGHUP) is signal.SIG_IGN:
        signal.signal(signal.SIGHUP, signal.SIG_DFL)


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--run-slow", action="store_true", help="run the slow experiments too")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--run-slow"):
        return
    skip = pytest.mark.skip(reason="slow experiment: pass --run-slow to run it")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def attitudes_given(monkeypatch: pytest.MonkeyPatch) -> list[object]:
    """The ``attitude`` each :meth:`Pipeline.process` call of the test got, in order."""
    from looming.perception.pipeline import Pipeline

    given: list[object] = []
    process = Pipeline.process

    def spy(self, image, t_s, frame=None, attitude=None):  # type: ignore[no-untyped-def]
        given.append(attitude)
        return process(self, image, t_s, frame, attitude)

    monkeypatch.setattr(Pipeline, "process", spy)
    return given
