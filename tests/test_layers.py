"""Imports go downward only: the import-linter contract in pyproject.toml holds on the source,
and it fails when a module imports a layer above it."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")

pytestmark = pytest.mark.skipif(not LINT.exists(), reason="import-linter is not installed "
                                "(pip install -e '.[test]')")


def _lint(src: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(src))
    return subprocess.run([str(LINT), "--config", str(ROOT / "pyproject.toml"), "--no-cache"],
                          cwd=src, env=env, capture_output=True, text=True, timeout=300)


@pytest.fixture
def copy_of_the_source(tmp_path):
    shutil.copytree(ROOT / "src" / "looming", tmp_path / "looming",
                    ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def test_the_source_keeps_its_layers(copy_of_the_source):
    run = _lint(copy_of_the_source)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "1 kept, 0 broken" in run.stdout


@pytest.mark.parametrize("module,bad_import", [
    ("perception/depth.py", "import looming.control.clock"),
    ("sources/base.py", "from looming.perception import pipeline"),
    ("config.py", "import looming._cli.main"),
    ("config.py", "import looming.vehicles.tello"),
    ("vehicles/ros/ros2.py", "from looming.ros import node"),
], ids=["perception-imports-control", "sources-imports-perception", "config-imports-cli",
        "config-imports-an-adapter", "ros-vehicle-imports-the-node"])
def test_an_import_that_goes_up_breaks_the_contract(copy_of_the_source, module, bad_import):
    path = copy_of_the_source / "looming" / module
    path.write_text(path.read_text() + f"\n{bad_import}  # noqa\n")
    run = _lint(copy_of_the_source)
    assert run.returncode != 0
    assert "BROKEN" in run.stdout
    assert module.replace("/", ".").removesuffix(".py") in run.stdout


def test_every_package_and_module_of_looming_has_a_layer():
    import re
    tomllib = pytest.importorskip("tomllib")

    contract = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    layers = contract["contracts"][0]["layers"]
    named = {m.strip().strip("()") for layer in layers for m in re.split(r"[|:]", layer)}
    here = ROOT / "src" / "looming"
    found = {p.stem for p in here.glob("*.py")} | {p.name for p in here.iterdir()
                                                    if (p / "__init__.py").exists()}
    missing = found - named - {"__init__", "__main__"}
    assert not missing, f"add these to a layer in pyproject.toml: {sorted(missing)}"
