"""The figures of ``looming report`` (matplotlib, Agg backend, PNG bytes).

A run's figures come from its ``frames.jsonl`` records: the threat per sector and the contact
clock's risk, the command and its velocity (and, in flights, what was sent and the fail-safe's
health), the time per stage, and the points tracked.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import Any

import numpy as np

#: colours of the commands and fail-safe states in the timelines.
COMMAND_COLOURS = {"forward": "#2ca02c", "left": "#1f77b4", "right": "#ff7f0e", "stop": "#d62728",
                   "hover": "#9467bd", "land": "#8c564b"}
HEALTH_COLOURS = {"ok": "#2ca02c", "stale": "#ff7f0e", "perception-error": "#d62728",
                  "link-lost": "#9467bd", "landing": "#8c564b"}


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def png(fig: Any, dpi: int = 100) -> bytes:
    """The figure as PNG bytes (the figure is closed)."""
    plt = _plt()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _bands(ax: Any, t: np.ndarray, labels: Sequence[str], colours: dict[str, str],
           y0: float, height: float) -> None:
    """Coloured spans of ``labels`` along ``t`` on ``ax`` between ``y0`` and ``y0 + height``."""
    if len(t) == 0:
        return
    edges = np.append(t, t[-1] + (t[-1] - t[-2] if len(t) > 1 else 0.1))
    start = 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            ax.broken_barh([(edges[start], edges[i] - edges[start])], (y0, height),
                           facecolors=colours.get(labels[start], "#7f7f7f"))
            start = i


def run_figures(records: list[dict[str, Any]]) -> list[tuple[str, bytes]]:
    """``(caption, png)`` of a run's figures from its ``frames.jsonl`` records."""
    plt = _plt()
    recs = [r for r in records if "threat" in r]
    if not recs:
        return []
    t = np.array([r["t_s"] for r in recs], float)
    out: list[tuple[str, bytes]] = []

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 4.6), sharex=True,
                                   gridspec_kw={"height_ratios": [3, 1]})
    for sector, colour in (("left", "#1f77b4"), ("centre", "#d62728"), ("right", "#ff7f0e")):
        ax1.plot(t, [r["threat"][sector] for r in recs], lw=1.2, color=colour,
                 label=f"threat {sector}")
    if any("risk" in r for r in recs):
        ax1.plot(t, [r.get("risk", np.nan) for r in recs], lw=1.6, color="k", ls="--",
                 label="contact-clock risk")
    ax1.set_ylim(-0.03, 1.03)
    ax1.set_ylabel("[0, 1]")
    ax1.legend(fontsize=8, loc="upper left", ncol=4)
    ax1.set_title("Threat per sector and risk")
    commands = [r["command"] for r in recs]
    _bands(ax2, t, commands, COMMAND_COLOURS, 0.5, 0.9)
    sent = [r["sent"]["health"] for r in recs if "sent" in r]
    ticks, names = [1.0], ["command"]
    if len(sent) == len(recs):
        _bands(ax2, t, sent, HEALTH_COLOURS, -0.6, 0.9)
        ticks, names = [1.0, -0.15], ["command", "fail-safe"]
    ax2.set_yticks(ticks, names)
    ax2.set_xlabel("time (s)")
    seen = dict.fromkeys(commands + sent)
    handles = [plt.Rectangle((0, 0), 1, 1, color={**COMMAND_COLOURS, **HEALTH_COLOURS}.get(k, "#7f7f7f"))
               for k in seen]
    ax2.legend(handles, list(seen), fontsize=7, loc="upper left", ncol=len(seen),
               bbox_to_anchor=(0, -0.45))
    fig.tight_layout()
    out.append(("Threat per sector (0: nothing there, 1: contact imminent) and the contact "
                "clock's risk; below, the command of every frame" +
                (" and the fail-safe's state" if len(sent) == len(recs) else "") + ".", png(fig)))

    fig, ax = plt.subplots(figsize=(9, 2.6))
    v = np.array([r["velocity"] for r in recs], float)
    ax.plot(t, v[:, 0], label="vx forward (m/s)", lw=1.2)
    ax.plot(t, v[:, 1], label="vy left (m/s)", lw=1.2)
    ax.plot(t, v[:, 3], label="yaw rate (rad/s)", lw=1.0, alpha=0.7)
    if len(sent) == len(recs):
        sv = np.array([r["sent"]["velocity"] for r in recs], float)
        ax.plot(t, sv[:, 0], "k:", lw=1.0, label="sent vx")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8, ncol=4, loc="upper left")
    ax.set_title("Velocity command")
    fig.tight_layout()
    out.append(("The controller's body velocity (FLU) per frame" +
                (", and the forward speed actually sent" if len(sent) == len(recs) else "") + ".",
                png(fig)))

    stages = [k for k in recs[0].get("timings_ms", {}) if k != "total"]
    if stages:
        fig, ax = plt.subplots(figsize=(9, 2.8))
        values = np.array([[r["timings_ms"].get(s, 0.0) for s in stages] for r in recs], float)
        ax.stackplot(t, values.T, labels=stages, alpha=0.85)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("ms")
        ax.legend(fontsize=7, ncol=len(stages), loc="upper left")
        ax.set_title("Time per stage")
        fig.tight_layout()
        out.append(("Pipeline time per stage and frame, stacked (the top is the frame's total).",
                    png(fig)))

    fig, ax = plt.subplots(figsize=(9, 2.4))
    ax.plot(t, [r.get("n_features", 0) for r in recs], lw=1.0, label="corners")
    ax.plot(t, [r.get("n_tracked", 0) for r in recs], lw=1.0, label="tracked")
    ax.plot(t, [r.get("n_near", 0) for r in recs], lw=1.0, label="near")
    ax.plot(t, [len(r.get("obstacles", [])) * 10 for r in recs], lw=1.0,
            label="obstacles x10")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8, ncol=4, loc="upper left")
    ax.set_title("Points and obstacles")
    fig.tight_layout()
    out.append(("Shi-Tomasi corners, tracked points, points in the near depth bin, and "
                "candidate obstacles (times 10) per frame.", png(fig)))
    return out
