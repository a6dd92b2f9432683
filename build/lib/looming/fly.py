"""``looming fly`` as a library call: open the vehicle and the source, fly, close.

>>> fly("tello", "192.168.10.1", out_dir="flight")            # doctest: +SKIP
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from looming.config import Config, Mode
from looming.control.failsafe import SafeOutput
from looming.errors import LoomingError
from looming.flight.loop import FlightLoop
from looming.perception.pipeline import Pipeline
from looming.sources.files import open_source
from looming.types import FrameResult
from looming.vehicles.registry import make_vehicle

log = logging.getLogger(__name__)


def fly(vehicle: str, address: str, source: str | None = None, out_dir: str | Path = "flight",
        config: Config | None = None, mode: Mode | str = Mode.PROPOSED, dry_run: bool = False,
        duration_s: float | None = None, handle_signals: bool = True,
        on_frame: Callable[[FrameResult, SafeOutput], None] | None = None,
        observers: Sequence[Callable[[Any], None]] = ()) -> dict[str, Any]:
    """Fly ``vehicle`` (a registry name) at ``address`` on frames from ``source`` (a video file,
    an image folder, ``cam:N``; ``None``: the vehicle's own camera) and write ``out_dir``.

    A dry run with a ``source`` does not connect to the vehicle at all; a dry run without one
    connects only to read the vehicle's video and link health, and sends nothing.

    ``observers`` are the flight loop's output sinks (recorders); one with an ``attach(vehicle)``
    method is given the connected vehicle (``None`` in a dry run on a source) first.

    Returns the summary (``summary.json``).
    """
    cfg = (config or Config()).validate()
    pipeline = Pipeline(cfg, mode)
    adapter = make_vehicle(vehicle, address, cfg)
    if source is None and not adapter.has_camera:
        raise LoomingError(f"the {vehicle} vehicle has no camera of its own: give --source "
                           "(a stream URL, a video file or cam:N)")
    with ExitStack() as stack:
        connected = None
        if not (dry_run and source is not None):
            adapter.connect()
            stack.callback(adapter.close)
            connected = adapter
        if source is not None:
            src = open_source(source)
        else:
            own = adapter.video_source()
            if own is None:
                raise LoomingError(f"the {vehicle} vehicle's video did not open")
            src = own
        stack.callback(src.close)
        for observer in observers:
            attach = getattr(observer, "attach", None)
            if attach is not None:
                attach(connected)
        loop = FlightLoop(pipeline, src, connected, cfg, out_dir, dry_run=dry_run,
                          duration_s=duration_s, handle_signals=handle_signals,
                          on_frame=on_frame, observers=list(observers))
        return loop.run()
