"""One plot per parameter axis: the outcome against the parameter's value (matplotlib, Agg).

Flights: obstacles avoided and success with their Wilson intervals, pooled over scenarios and
over the other axes' values, one line per mode. Evaluations: each kind's headline figure
(:data:`~looming.sweep.tables.HEADLINE`), averaged over datasets and the other axes.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from looming.sweep.tables import HEADLINE, wilson


def _numeric(values: list[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def axis_plots(out: Path, df: Any, axes: tuple[str, ...]) -> list[str]:
    """Write ``axis_<key>.png`` for each axis; return the file names."""
    if not axes or not len(df):
        return []
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    names = []
    ok = df[df["status"] == "ok"]
    kinds = [k for k in HEADLINE if k in set(ok["kind"])]
    if not kinds:
        return []
    for axis in axes:
        fig, panels = plt.subplots(1, len(kinds), figsize=(4.6 * len(kinds), 3.6), squeeze=False)
        for ax, kind in zip(panels[0], kinds, strict=True):
            part = ok[ok["kind"] == kind]
            values = sorted(set(part[axis].dropna().tolist()), key=lambda v: (str(type(v)), v))
            numeric = _numeric(values)
            xs = values if numeric else list(range(len(values)))
            for mode, g in part.groupby("mode", sort=False):
                ys, lo, hi, used = [], [], [], []
                for x, v in zip(xs, values, strict=True):
                    sel = g[g[axis] == v]
                    if not len(sel):
                        continue
                    used.append(x)
                    if kind == "flight":
                        n, d = int(sel["obstacles_avoided"].sum()), int(sel["obstacles_total"].sum())
                        a, b = wilson(n, d)
                        ys.append(n / d if d else float("nan"))
                        lo.append(ys[-1] - a)
                        hi.append(b - ys[-1])
                    else:
                        col = HEADLINE[kind][0]
                        ys.append(float(sel[col].mean()) if col in sel else float("nan"))
                        lo.append(0.0)
                        hi.append(0.0)
                style = "o-" if numeric and len(used) <= 12 else "o"
                ax.errorbar(used, ys, yerr=[lo, hi], fmt=style, capsize=3, label=str(mode))
            if not numeric:
                ax.set_xticks(xs, [str(v) for v in values], rotation=30)
            ax.set_xlabel(axis)
            ax.set_ylabel(HEADLINE[kind][1] + (" (95% Wilson CI)" if kind == "flight" else ""))
            ax.set_title(kind if kind == "flight" else f"eval {kind}", fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        name = "axis_" + re.sub(r"[^A-Za-z0-9_.-]", "_", axis) + ".png"
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        names.append(name)
    return names
