"""Many flights and evaluations from one sweep file: local processes by default, Ray past one
machine (docs/sweep.md).

    from looming.sweep import load, run_sweep
    result = run_sweep(load("sweeps/closed-loop.toml"), "out/closed-loop")
"""

from __future__ import annotations

from looming.sweep.engines import ProcessEngine, RayEngine, SerialEngine, make
from looming.sweep.run import SweepResult, run_sweep
from looming.sweep.spec import Spec, SpecError, load, parse
from looming.sweep.tasks import code_version, plan, run_task

__all__ = ["ProcessEngine", "RayEngine", "SerialEngine", "Spec", "SpecError", "SweepResult",
           "code_version", "load", "make", "parse", "plan", "run_sweep", "run_task"]
