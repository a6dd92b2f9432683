"""The Foxglove layout shipped as ``docs/foxglove-layout.json``, built with ``foxglove.layouts``
(the SDK's own layout types) so that it stays valid for the SDK's version.

    python -m looming.record.layout docs/foxglove-layout.json

Panels (:data:`PANELS`, left to right, top to bottom): the camera with the overlay; the 3-D scene
(simulator: world, path, drone, camera frame); the threat per sector with the contact clock's
risk; the velocity command with what was sent to the vehicle; the command, fail-safe and link
states over time; the time per stage; the frame record as raw JSON.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from looming.errors import require

#: ``(title, kind, topics or message paths)`` of the layout's panels, in reading order.
PANELS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("Camera and overlay", "Image", ("/camera/image", "/camera/annotations")),
    ("3-D scene (simulator)", "3D", ("/sim/world", "/sim/drone", "/tf")),
    ("Threat per sector and risk", "Plot", ("/looming/threat.left", "/looming/threat.centre",
                                            "/looming/threat.right", "/looming/risk.risk")),
    ("Velocity: commanded and sent", "Plot", ("/looming/command.vx_mps",
                                              "/looming/command.vy_mps",
                                              "/looming/command.yaw_rate_radps",
                                              "/vehicle/sent.vx_mps", "/vehicle/sent.vy_mps")),
    ("Command, fail-safe, link", "State transitions", ("/looming/command.command",
                                                       "/looming/failsafe.health",
                                                       "/vehicle/state.link_ok")),
    ("Time per stage (ms)", "Plot", ("/looming/timings.total", "/looming/timings.foreground",
                                     "/looming/timings.tracking", "/looming/timings.proximity")),
    ("Frame record", "Raw messages", ("/looming/frame",)),
)

_COLOURS = ("#1f77b4", "#d62728", "#ff7f0e", "#111111", "#2ca02c", "#9467bd", "#8c564b")


def _panel(fl: Any, title: str, kind: str, paths: tuple[str, ...]) -> Any:
    if kind == "Image":
        image, annotations = paths
        return fl.ImagePanel(title=title, config=fl.ImageConfig(image_mode=fl.ImageModeConfig(
            image_topic=image,
            annotations={annotations: fl.ImageAnnotationSettings(visible=True)})))
    if kind == "3D":
        return fl.ThreeDeePanel(title=title, config=fl.ThreeDeeConfig(
            follow_tf="drone", follow_mode="follow-position",
            camera_state=fl.ThreeDeeCameraState(distance=9.0, phi=55.0, perspective=True,
                                                target_offset=(3.0, 0.0, 0.0)),
            topics={t: fl.BaseRendererSceneUpdateTopicSettings(visible=True)
                    for t in paths if t != "/tf"}))
    if kind == "Plot":
        series = [fl.PlotSeries(value=p, label=p.split("/")[-1].replace(".", " "),
                                color=_COLOURS[k % len(_COLOURS)],
                                line_style="dashed" if "sent" in p or "risk." in p else None,
                                timestamp_method="receiveTime")
                  for k, p in enumerate(paths)]
        return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=series, show_legend=True))
    if kind == "State transitions":
        return fl.StateTransitionsPanel(title=title, config=fl.StateTransitionsConfig(paths=[
            fl.StateTransitionsSeries(value=p, label=p.split(".")[-1].replace("_", " "),
                                      timestamp_method="receiveTime") for p in paths]))
    return fl.RawMessagesPanel(title=title, config=fl.RawMessagesConfig(topic_path=paths[0]))


def layout() -> Any:
    """The layout (a ``foxglove.layouts.Layout``)."""
    fl = require("foxglove.layouts", "foxglove-sdk", "foxglove", "The Foxglove layout")
    p = [_panel(fl, *spec) for spec in PANELS]

    def split(direction: str, *items: tuple[float, Any]) -> Any:
        return fl.SplitContainer(direction=direction, items=[
            fl.SplitItem(proportion=w, content=c) for w, c in items])

    left = split("column", (3, p[0]), (2, p[1]))
    right = split("column", (1, p[2]), (1, p[3]), (0.8, p[4]), (1, p[5]))
    return fl.Layout(content=split("row", (1.1, left), (1, right), (0.55, p[6])))


def layout_json() -> str:
    """The layout as Foxglove's JSON (what File > Import layout reads), indented."""
    import json

    return json.dumps(json.loads(layout().to_json()), indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    text = layout_json()
    if args:
        Path(args[0]).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
