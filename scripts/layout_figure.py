"""Draw docs/images/foxglove-layout.png: the panels of docs/foxglove-layout.json, in its
arrangement, drawn with matplotlib from the channels of a recorded flight (read back with the
``mcap`` reader). It is a picture of what the layout shows, not a screenshot of the Foxglove app.

    looming sim two-trees --out /tmp/sim --record /tmp/sim/flight.mcap
    python scripts/layout_figure.py /tmp/sim/flight.mcap docs/images/foxglove-layout.png
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import cv2
import numpy as np


def read(path: Path) -> dict[str, list[tuple[float, Any]]]:
    """``topic -> [(t_s since the first message, decoded message)]``."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    out: dict[str, list[tuple[float, Any]]] = defaultdict(list)
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        t0 = None
        for _schema, channel, message in reader.iter_messages(log_time_order=True):
            t0 = message.log_time if t0 is None else t0
            t = (message.log_time - t0) / 1e9
            if channel.message_encoding == "json":
                out[channel.topic].append((t, json.loads(message.data)))
        for _schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=["/camera/image", "/camera/annotations", "/sim/world", "/sim/drone"],
                log_time_order=True):
            out[channel.topic].append(((message.log_time - t0) / 1e9, decoded))
    return out


def _at(series: list[tuple[float, Any]], t: float) -> Any:
    best = series[0][1]
    for ts, msg in series:
        if ts > t + 1e-9:
            break
        best = msg
    return best


def _rgba(c: Any) -> tuple[float, float, float, float]:
    return (c.r, c.g, c.b, c.a or 1.0)


def camera_panel(ax: Any, data: dict[str, Any], t: float) -> None:
    img_msg = _at(data["/camera/image"], t)
    img = cv2.imdecode(np.frombuffer(img_msg.data, np.uint8), cv2.IMREAD_COLOR)
    ax.imshow(cv2.cvtColor(img, cv2.COLOR_BGR2RGB), extent=(0, img.shape[1], img.shape[0], 0))
    ann = _at(data["/camera/annotations"], t)
    for p in ann.points:
        xy = np.array([(q.x, q.y) for q in p.points])
        if not len(xy):
            continue
        colour = _rgba(p.outline_color) if p.HasField("outline_color") else (1, 1, 1, 1)
        if p.type == 1:  # points
            cols = [_rgba(c) for c in p.outline_colors] or [colour]
            ax.scatter(xy[:, 0], xy[:, 1], s=9, c=cols, linewidths=0)
        elif p.type == 4:  # line list
            for a, b in zip(xy[0::2], xy[1::2], strict=False):
                ax.plot([a[0], b[0]], [a[1], b[1]], color=colour, lw=0.7)
        else:  # line loop / strip
            loop = np.vstack([xy, xy[:1]]) if p.type == 2 else xy
            ax.plot(loop[:, 0], loop[:, 1], color=colour, lw=max(0.8, p.thickness * 0.8))
    for text in ann.texts:
        ax.text(text.position.x, text.position.y, text.text, fontsize=7,
                color=_rgba(text.text_color), va="bottom",
                bbox={"facecolor": "black", "alpha": 0.6, "pad": 1, "lw": 0})
    ax.set_xlim(0, img.shape[1])
    ax.set_ylim(img.shape[0], 0)
    ax.set_xticks([])
    ax.set_yticks([])


def scene_panel(ax: Any, data: dict[str, Any], t: float) -> None:
    world = _at(data["/sim/world"], t)
    for ent in world.entities:
        for cyl in ent.cylinders:
            p, s = cyl.pose.position, cyl.size
            th = np.linspace(0, 2 * np.pi, 24)
            z = np.array([0.0, s.z])
            X = p.x + s.x / 2 * np.cos(th)[:, None] + 0 * z
            Y = p.y + s.y / 2 * np.sin(th)[:, None] + 0 * z
            ax.plot_surface(X, Y, np.tile(z, (len(th), 1)), color=_rgba(cyl.color)[:3],
                            alpha=0.9, linewidth=0)
        for cube in ent.cubes:
            p, s = cube.pose.position, cube.size
            q = cube.pose.orientation
            yaw = 2 * np.arctan2(q.z, q.w)
            c, si = np.cos(yaw), np.sin(yaw)
            corners = np.array([[sx * s.x / 2, sy * s.y / 2] for sx, sy in
                                ((1, 1), (-1, 1), (-1, -1), (1, -1), (1, 1))]) @ np.array(
                                    [[c, si], [-si, c]])
            for zz in (0.0, s.z):
                ax.plot(p.x + corners[:, 0], p.y + corners[:, 1], zz, color=_rgba(cube.color))
        for line in ent.lines:
            xyz = np.array([(q.x, q.y, q.z) for q in line.points])
            ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], color=_rgba(line.color), lw=2)
    drone = _at(data["/sim/drone"], t)
    for ent in drone.entities:
        if ent.id == "path":
            xyz = np.array([(q.x, q.y, q.z) for q in ent.lines[0].points])
            ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], color=_rgba(ent.lines[0].color), lw=1.5)
            ax.scatter([xyz[-1, 0]], [xyz[-1, 1]], [xyz[-1, 2]], color=(0.2, 0.4, 0.9), s=30)
    ax.set_xlabel("x (m)", fontsize=7)
    ax.set_ylabel("y (m)", fontsize=7)
    ax.tick_params(labelsize=6)
    ax.view_init(elev=35, azim=-150)
    ax.set_box_aspect((3, 1.5, 0.8))


def series(data: dict[str, Any], topic: str, field: str) -> tuple[np.ndarray, np.ndarray]:
    rows = [(t, m.get(field)) for t, m in data.get(topic, []) if m.get(field) is not None]
    if not rows:
        return np.empty(0), np.empty(0)
    t, v = zip(*rows, strict=True)
    return np.asarray(t), np.asarray(v, float)


def plot_panel(ax: Any, data: dict[str, Any], paths: tuple[str, ...], t_now: float) -> None:
    from looming.record.layout import _COLOURS

    for k, path in enumerate(paths):
        topic, field = path.split(".", 1)
        t, v = series(data, topic, field)
        if len(t):
            ax.plot(t, v, lw=1.1, color=_COLOURS[k % len(_COLOURS)], label=path,
                    ls="--" if "sent" in path or "risk." in path else "-")
    ax.axvline(t_now, color="#888", lw=0.8)
    ax.legend(fontsize=6, loc="upper left", ncol=2)
    ax.tick_params(labelsize=6)


def states_panel(ax: Any, data: dict[str, Any], paths: tuple[str, ...], t_now: float) -> None:
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    for row, path in enumerate(paths):
        topic, field = path.split(".", 1)
        rows = [(t, str(m.get(field))) for t, m in data.get(topic, [])]
        if not rows:
            continue
        names = list(dict.fromkeys(v for _, v in rows))
        y = len(paths) - 1 - row
        for i, (t, v) in enumerate(rows):
            t1 = rows[i + 1][0] if i + 1 < len(rows) else t + 0.05
            ax.broken_barh([(t, t1 - t)], (y + 0.1, 0.8), color=cmap(names.index(v)))
        for name in names:
            first = next(t for t, v in rows if v == name)
            ax.text(first, y + 0.5, name, fontsize=6, va="center")
    ax.set_yticks([len(paths) - 1 - k + 0.5 for k in range(len(paths))],
                  [p.split(".")[-1] for p in paths], fontsize=6)
    ax.axvline(t_now, color="#888", lw=0.8)
    ax.tick_params(labelsize=6)


def raw_panel(ax: Any, data: dict[str, Any], t: float) -> None:
    msg = dict(_at(data["/looming/frame"], t))
    msg["obstacles"] = msg.get("obstacles", [])[:1]
    text = json.dumps(msg, indent=1)
    lines = text.splitlines()[:58]
    ax.text(0.01, 0.99, "\n".join(lines), fontsize=5.2, family="monospace", va="top",
            transform=ax.transAxes)
    ax.set_xticks([])
    ax.set_yticks([])


def main() -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from looming.record.layout import PANELS

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mcap", type=Path)
    p.add_argument("out", type=Path)
    p.add_argument("--at", type=float, default=None, help="the playhead, s (default: the "
                   "first frame the command was not forward)")
    args = p.parse_args()
    data = read(args.mcap)
    t_now = args.at
    if t_now is None:
        t_now = next((t for t, m in data["/looming/command"] if m["command"] != "forward"),
                     data["/looming/command"][len(data["/looming/command"]) // 2][0])
    fig = plt.figure(figsize=(16, 9.4), dpi=110)
    gs = fig.add_gridspec(10, 3, width_ratios=[1.1, 1, 0.55], hspace=1.6, wspace=0.12)
    axes = [fig.add_subplot(gs[0:6, 0]), fig.add_subplot(gs[6:10, 0], projection="3d"),
            fig.add_subplot(gs[0:3, 1]), fig.add_subplot(gs[3:5, 1]),
            fig.add_subplot(gs[5:7, 1]), fig.add_subplot(gs[7:10, 1]),
            fig.add_subplot(gs[0:10, 2])]
    for ax, (title, kind, paths) in zip(axes, PANELS, strict=True):
        ax.set_title(f"{title}  [{kind}]", fontsize=8, loc="left")
        if kind == "Image":
            camera_panel(ax, data, t_now)
        elif kind == "3D":
            if "/sim/world" in data:
                scene_panel(ax, data, t_now)
        elif kind == "Plot":
            plot_panel(ax, data, paths, t_now)
        elif kind == "State transitions":
            states_panel(ax, data, paths, t_now)
        else:
            raw_panel(ax, data, t_now)
    fig.suptitle(f"docs/foxglove-layout.json, drawn from {args.mcap.name} at t = {t_now:.2f} s "
                 "(matplotlib, from the recorded channels; not a screenshot of Foxglove)",
                 fontsize=9, x=0.01, ha="left")
    fig.savefig(args.out, bbox_inches="tight")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
