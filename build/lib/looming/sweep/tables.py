"""The sweep's tables: every task (``tasks.parquet``/``.csv``) and the summary per setting
(``summary.parquet``/``.csv``/``.md``), rates with Wilson 95% intervals (scipy's
``binomtest(...).proportion_ci(method="wilson")``).

Failed tasks have their own column and are in no rate: a failure is never a success, nor a miss.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

from looming.errors import require
from looming.sweep.spec import Setting
from looming.sweep.store import write_atomic

#: Flight rates in the summary: (name, numerator column, denominator column).
FLIGHT_RATES = (("success", "successes", "flights"),
                ("avoided", "obstacles_avoided", "obstacles_total"),
                ("collision", "collisions", "flights"))
#: The figure a plot of each kind shows against a parameter.
HEADLINE = {"flight": ("avoided_rate", "obstacles avoided"), "collision": ("f1", "frame F1"),
            "foreground": ("f_measure", "F-measure"), "tracking": ("correct_fraction",
                                                                   "correct fraction")}
CONFIDENCE = 0.95
#: The figures each evaluation's Markdown table shows first (all are in summary.csv/.parquet).
SHOWN = {
    "collision": ("f1", "f1_always_alarm", "auc", "precision", "recall", "accuracy", "events",
                  "warned", "warned_lo", "warned_hi", "lead_s_median", "false_alarm_rate",
                  "false_onsets_per_min", "frames"),
    "foreground": ("f_measure", "precision", "recall", "pixel_error_pct", "pwc"),
    "tracking": ("correct_fraction", "points", "tracked", "correct", "median_epe_px"),
}
MAX_COLUMNS = 16
COUNTS = ("flights", "failed", "pending", "successes", "obstacles_avoided", "obstacles_total",
          "collisions", "timeouts", "evaluations")


def _pd() -> Any:
    return require("pandas", "pandas", "sweep", "the tables of looming sweep")


def wilson(successes: int, trials: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval of a binomial rate (``nan`` for no trials)."""
    if trials <= 0:
        return math.nan, math.nan
    stats = require("scipy.stats", "scipy", "sweep", "the intervals of looming sweep")
    ci = stats.binomtest(int(successes), int(trials)).proportion_ci(confidence, method="wilson")
    return float(ci.low), float(ci.high)


def target_name(target: str | list[str] | None) -> str | None:
    """A scenario's or dataset's short name (a file's or folder's name; pooled: joined by +)."""
    if isinstance(target, list):
        return "+".join(Path(t).name for t in target)
    return Path(target).name if target and "/" in target else target


def task_frame(tasks: list[dict[str, Any]], records: dict[str, dict[str, Any]],
               axes: tuple[str, ...]) -> Any:
    """One row per task of the sweep: its identity, status, error and figures (``status``
    ``pending`` when it has no record yet)."""
    pd = _pd()
    rows = []
    for t in tasks:
        rec = records.get(t["key"], {})
        row: dict[str, Any] = {
            "key": t["key"], "kind": t["kind"], "mode": t.get("mode"),
            "setting": Setting(tuple((k, t["setting"][k]) for k in axes
                                     if k in t["setting"])).label,
            **{k: t["setting"].get(k) for k in axes},
            "target": target_name(t.get("target")),
            "seed": "scenario" if t["kind"] == "flight" and t.get("seed") is None else t.get("seed"),
            "run": t.get("run"), "status": rec.get("status", "pending"),
            "error": rec.get("error"), "wall_s": rec.get("wall_s"), "cpu_s": rec.get("cpu_s"),
            "host": rec.get("host"),
        }
        for k, v in (rec.get("result") or {}).items():
            if k not in row and not isinstance(v, (list, dict)):
                row[k] = v
        rows.append(row)
    df = pd.DataFrame(rows)
    if "seed" in df:
        df["seed"] = df["seed"].astype("string")
    return df


def _flight_rows(df: Any, group: list[str], axes: tuple[str, ...]) -> list[dict[str, Any]]:
    out = []
    for keys, g in df.groupby(group, sort=False, dropna=False):
        ok = g[g["status"] == "ok"]
        row = dict(zip(group, keys if isinstance(keys, tuple) else (keys,), strict=True))
        row.update({
            "flights": len(ok), "failed": int((g["status"] == "failed").sum()),
            "pending": int((g["status"] == "pending").sum()),
            "successes": int(ok["success"].sum()) if len(ok) else 0,
            "obstacles_avoided": int(ok["obstacles_avoided"].sum()) if len(ok) else 0,
            "obstacles_total": int(ok["obstacles_total"].sum()) if len(ok) else 0,
            "collisions": int((ok["end"] == "collision").sum()) if len(ok) else 0,
            "timeouts": int((ok["end"] == "timeout").sum()) if len(ok) else 0,
        })
        for name, num, den in FLIGHT_RATES:
            n, d = row[num], row[den]
            lo, hi = wilson(n, d)
            row[f"{name}_rate"] = n / d if d else math.nan
            row[f"{name}_lo"], row[f"{name}_hi"] = lo, hi
        for col in ("detour_m", "max_offset_m", "min_clearance_m", "avoid_fraction",
                    "first_avoid_s", "time_s", "wall_s"):
            vals = ok[col].dropna() if col in ok else None
            row[f"{col}_mean"] = float(vals.mean()) if vals is not None and len(vals) else math.nan
        out.append(row)
    return out


def summary_frame(df: Any, axes: tuple[str, ...]) -> Any:
    """One row per setting and mode: flights pooled over scenarios (``target`` ``all``) and per
    scenario; one row per evaluated dataset."""
    pd = _pd()
    rows: list[dict[str, Any]] = []
    base = ["setting", *axes, "mode"]
    fl = df[df["kind"] == "flight"]
    if len(fl):
        pooled = _flight_rows(fl, base, axes)
        for r in pooled:
            r["target"] = "all"
        per = _flight_rows(fl, [*base, "target"], axes)
        by_setting: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
        for r in per:
            by_setting.setdefault(tuple(r[k] for k in base), []).append(r)
        for r in pooled:
            rows.append({"kind": "flight", **r})
            rows += [{"kind": "flight", **x} for x in by_setting.get(tuple(r[k] for k in base), [])]
    ev = df[~df["kind"].isin(["flight", "probe"])]
    skip = {"key", "status", "error", "host", "seed", "run", "cpu_s", "wall_s"}
    for keys, g in ev.groupby(["kind", *base, "target"], sort=False, dropna=False):
        row = dict(zip(["kind", *base, "target"], keys, strict=True))
        ok = g[g["status"] == "ok"]
        row.update({"evaluations": len(ok), "failed": int((g["status"] == "failed").sum()),
                    "pending": int((g["status"] == "pending").sum())})
        for col in ok.columns:
            if col in row or col in skip:
                continue
            vals = pd.to_numeric(ok[col], errors="coerce").dropna()
            if len(vals):
                row[col] = float(vals.mean())
        if "events" in row and "warned" in row:
            row["warned_lo"], row["warned_hi"] = wilson(int(row["warned"]), int(row["events"]))
        rows.append(row)
    pr = df[df["kind"] == "probe"]
    if len(pr):
        rows.append({"kind": "probe", "setting": "base", "mode": None, "target": "probe",
                     "evaluations": int((pr["status"] == "ok").sum()),
                     "failed": int((pr["status"] == "failed").sum()),
                     "pending": int((pr["status"] == "pending").sum()),
                     "wall_s_mean": float(pr["wall_s"].dropna().mean())
                     if pr["wall_s"].notna().any() else math.nan})
    frame = pd.DataFrame(rows)
    for col in COUNTS:
        if col in frame:
            frame[col] = frame[col].astype("Int64")
    return frame


def _f(v: Any, digits: int = 3) -> str:
    pd = _pd()
    if v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v)):
        return ""
    if isinstance(v, float):
        return str(int(v)) if v.is_integer() and abs(v) < 1e12 else f"{v:.{digits}f}"
    return str(v)


def _md_table(headers: list[str], rows: list[list[str]]) -> str:
    return "\n".join(["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers),
                      *("| " + " | ".join(r) + " |" for r in rows)])


def markdown(summary: Any, df: Any, title: str, meta: dict[str, Any],
             plots: list[str], axes: tuple[str, ...] = ()) -> str:
    """The summary as Markdown: flights, each evaluation kind, failures with their messages."""
    done = int((df["status"] != "pending").sum())
    lines = [f"# Sweep: {title}", "",
             f"{len(df)} tasks: {int((df['status'] == 'ok').sum())} ok, "
             f"{int((df['status'] == 'failed').sum())} failed, "
             f"{int((df['status'] == 'pending').sum())} not run"
             + ("" if done == len(df) else " (partial: rerun the sweep to finish it)")
             + f". Code {meta.get('code')}, engine {meta.get('engine')}. Rates with Wilson "
             f"{CONFIDENCE:.0%} intervals; failed tasks are in no rate.", ""]
    if not len(summary):
        return "\n".join(lines) + "\n"
    fl = summary[summary["kind"] == "flight"]
    if len(fl):
        lines += ["## Flights", ""]
        headers = ["setting", "mode", "scenario", "flights", "failed", "success [95% CI]",
                   "obstacles avoided [95% CI]", "collisions", "timeouts", "detour m",
                   "max offset m", "min clearance m", "avoid frames"]
        rows = []
        for _, r in fl.iterrows():
            def rate(name: str, num: str, den: str, r: Any = r) -> str:
                if not r[den]:
                    return ""
                return (f"{r[num]}/{r[den]} = {r[f'{name}_rate']:.3f} "
                        f"[{r[f'{name}_lo']:.3f}, {r[f'{name}_hi']:.3f}]")
            bold = r["target"] == "all"
            rows.append([f"**{r['setting']}**" if bold else "", r["mode"] if bold else "",
                         "**all**" if bold else r["target"], str(r["flights"]), str(r["failed"]),
                         rate("success", "successes", "flights"),
                         rate("avoided", "obstacles_avoided", "obstacles_total"),
                         str(r["collisions"]), str(r["timeouts"]), _f(r["detour_m_mean"], 2),
                         _f(r["max_offset_m_mean"], 2), _f(r["min_clearance_m_mean"], 2),
                         _f(r["avoid_fraction_mean"], 3)])
        lines += [_md_table(headers, rows), ""]
    for kind in ("collision", "foreground", "tracking"):
        ev = summary[summary["kind"] == kind]
        if not len(ev):
            continue
        lines += [f"## eval {kind}", ""]
        fixed = ["setting", "mode", "target", "evaluations", "failed"]
        present = [c for c in ev.columns if c not in (*fixed, *axes, "kind", "pending")
                   and ev[c].notna().any()]
        first = [c for c in SHOWN.get(kind, ()) if c in present]
        metric_cols = (first + [c for c in present if c not in first])[:MAX_COLUMNS]
        rows = [[str(r[c]) if c in ("setting", "mode", "target") else _f(r[c])
                 for c in fixed + metric_cols] for _, r in ev.iterrows()]
        lines += [_md_table(fixed + metric_cols, rows),
                  "", f"All {len(present)} figures: summary.csv / summary.parquet.", ""]
    failed = df[df["status"] == "failed"]
    if len(failed):
        lines += ["## Failed tasks", ""]
        rows = [[r["kind"], str(r["setting"]), str(r["mode"]), str(r["target"]), str(r["seed"]),
                 str(r["run"]), str(r["error"]).replace("|", "/")] for _, r in failed.iterrows()]
        lines += [_md_table(["kind", "setting", "mode", "target", "seed", "run", "error"], rows),
                  ""]
    lines += [f"![{p}]({p})" for p in plots]
    return "\n".join(lines) + "\n"


def write_tables(out: Path, df: Any, summary: Any, md: str) -> list[Path]:
    """``tasks``/``summary`` as Parquet and CSV, and ``summary.md``: each file written whole."""
    pa = require("pyarrow", "pyarrow", "sweep", "the Parquet tables of looming sweep")
    del pa
    written = []
    for name, frame in (("tasks", df), ("summary", summary)):
        buf = io.BytesIO()
        frame.to_parquet(buf, index=False)
        write_atomic(out / f"{name}.parquet", buf.getvalue())
        write_atomic(out / f"{name}.csv", frame.to_csv(index=False).encode())
        written += [out / f"{name}.parquet", out / f"{name}.csv"]
    write_atomic(out / "summary.md", md.encode())
    written.append(out / "summary.md")
    return written
