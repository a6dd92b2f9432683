"""``looming report DIR``: one self-contained HTML page for an output folder, that opens offline.

It recognises what the folder holds and shows each:

* a run (``looming run``, ``looming fly``: ``summary.json`` + ``frames.jsonl``): the summary, the
  time per stage, the figures of :func:`looming.record.plots.run_figures`, the annotated video;
* a simulator output (``looming sim``: ``results.json``): the totals, one row per flight, the
  path plot, the onboard videos;
* evaluations (``looming eval``: ``<name>.json`` with ``overall``): the headline metrics, a table
  per sequence, the plots.

Images are PNG and videos WebM (VP8, re-encoded with PyAV so that any browser plays them; OpenCV's
``mp4v`` does not play in browsers), both inlined as ``data:`` URIs: the page is one file. A video
larger than ``max_video_mb`` is written beside the page instead and linked.
"""

from __future__ import annotations

import base64
import datetime
import html
import json
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from looming.errors import LoomingError, require

log = logging.getLogger(__name__)

#: the widest video in the page, px (wider ones are scaled down).
VIDEO_MAX_WIDTH_PX = 640
#: the default size above which a video is linked rather than inlined, MB.
DEFAULT_MAX_VIDEO_MB = 40.0
REPORT_NAME = "report.html"


@dataclass
class Section:
    """A part of the page: a heading and its HTML."""

    title: str
    body: list[str] = field(default_factory=list)


def _e(value: Any) -> str:
    return html.escape(str(value))


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if not math.isfinite(value):
            return "-"
        return f"{value:.3f}".rstrip("0").rstrip(".") if abs(value) < 1e4 else f"{value:.0f}"
    if isinstance(value, dict):
        return ", ".join(f"{k} {_fmt(v)}" for k, v in value.items())
    if isinstance(value, list):
        return ", ".join(_fmt(v) for v in value)
    return str(value)


def table(headers: Sequence[str], rows: Sequence[Sequence[Any]], cls: str = "") -> str:
    """An HTML table; numbers are right-aligned."""
    head = "".join(f"<th>{_e(h)}</th>" for h in headers)
    body = []
    for row in rows:
        cells = "".join(
            f"<td class=\"num\">{_e(_fmt(v))}</td>" if isinstance(v, (int, float))
            and not isinstance(v, bool) else f"<td>{_e(_fmt(v))}</td>" for v in row)
        body.append(f"<tr>{cells}</tr>")
    return (f"<table class=\"{cls}\"><thead><tr>{head}</tr></thead>"
            f"<tbody>{''.join(body)}</tbody></table>")


def key_values(doc: dict[str, Any], skip: Sequence[str] = ()) -> str:
    """A two-column table of the scalar (and short) entries of ``doc``."""
    rows = [(k.replace("_", " "), v) for k, v in doc.items()
            if k not in skip and not (isinstance(v, (dict, list)) and len(json.dumps(v)) > 160)]
    return table(["", ""], rows, cls="kv")


def image(data: bytes, caption: str, mime: str = "image/png") -> str:
    uri = f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"
    return (f"<figure><img src=\"{uri}\" alt=\"{_e(caption)}\">"
            f"<figcaption>{_e(caption)}</figcaption></figure>")


def webm(path: Path, max_width_px: int = VIDEO_MAX_WIDTH_PX) -> bytes:
    """``path`` re-encoded as WebM (VP8) bytes, scaled to at most ``max_width_px`` wide."""
    import io

    av = require("av", "av", "report", "looming report (its videos)")
    buf = io.BytesIO()
    try:
        with av.open(str(path)) as src, av.open(buf, mode="w", format="webm") as dst:
            vin = src.streams.video[0]
            rate = vin.average_rate or 15
            width, height = vin.codec_context.width, vin.codec_context.height
            if width > max_width_px:
                width, height = max_width_px, round(height * max_width_px / width)
            out = dst.add_stream("libvpx", rate=rate)
            out.width, out.height = width - width % 2, height - height % 2
            out.pix_fmt = "yuv420p"
            out.options = {"deadline": "realtime", "cpu-used": "8", "b": "1500k"}
            for frame in src.decode(vin):
                frame = frame.reformat(width=out.width, height=out.height, format="yuv420p")
                for packet in out.encode(frame):
                    dst.mux(packet)
            for packet in out.encode(None):
                dst.mux(packet)
    except av.error.FFmpegError as exc:
        raise LoomingError(f"cannot read the video {path}: {exc}") from None
    return buf.getvalue()


class Page:
    """The report being built: sections, and where videos too large to inline go."""

    def __init__(self, folder: Path, max_video_mb: float) -> None:
        self.folder = folder
        self.max_video_mb = max_video_mb
        self.sections: list[Section] = []
        self.linked: list[Path] = []

    def video(self, path: Path, caption: str) -> str:
        data = webm(path)
        if len(data) <= self.max_video_mb * 2**20:
            uri = f"data:video/webm;base64,{base64.b64encode(data).decode('ascii')}"
        else:
            side = path.with_name(path.stem + ".report.webm")
            side.write_bytes(data)
            self.linked.append(side)
            uri = side.name
            caption += f" (linked: {side.name}, {len(data) / 2**20:.0f} MB, keep it beside the page)"
        return (f"<figure><video controls muted preload=\"auto\" src=\"{uri}\"></video>"
                f"<figcaption>{_e(caption)}</figcaption></figure>")


# -- a run -----------------------------------------------------------------------------------
def _records(path: Path) -> list[dict[str, Any]]:
    out = []
    with path.open(encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line:
                continue
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                log.warning("%s line %d is not JSON: skipped", path, n)
    return out


def run_section(page: Page, folder: Path) -> Section:
    from looming.record.plots import run_figures

    summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    records = _records(folder / "frames.jsonl")
    flight = summary.get("flight")
    sec = Section("Flight" if flight else "Run")
    overview = {k: summary.get(k) for k in ("source", "mode", "frames", "processed",
                                            "skipped_frames", "resets", "fps", "wall_s")}
    overview["commands"] = summary.get("commands")
    sec.body.append("<div class=\"cols\"><div>" + key_values(overview) + "</div><div>")
    fa, av = summary.get("first_approaching"), summary.get("first_avoid")
    events = []
    if fa:
        events.append(("first approaching obstacle", fa["frame"], fa["t_s"],
                       f"time to contact {_fmt(fa.get('ttc_s'))} s, scale {_fmt(fa.get('scale'))}"))
    if av:
        events.append(("first avoidance", av["frame"], av["t_s"], av["command"]))
    if flight and flight.get("first_fault"):
        ff = flight["first_fault"]
        events.append(("first fail-safe action", ff.get("after_frame"), ff.get("t_s"),
                       f"{ff.get('health')}: {ff.get('reason')}"))
    if events:
        sec.body.append(table(["event", "frame", "t (s)", "what"], events))
    if flight:
        sec.body.append(key_values({k: v for k, v in flight.items() if k != "first_fault"}))
    if summary.get("record"):
        r = summary["record"]
        sec.body.append(key_values({"recorded with": ", ".join(r.get("recorders", [])),
                                    "frames recorded": r.get("written"),
                                    "frames dropped by the recorders": r.get("dropped")}))
    sec.body.append("</div></div>")
    timings = summary.get("timings_ms", {})
    sec.body.append("<div class=\"cols\">")
    video = folder / "annotated.mp4"
    if video.exists():
        sec.body.append("<div>" + page.video(
            video, "annotated.mp4: the frames with the overlay (tracked points and flow, "
            "foreground outline, obstacle boxes with their time to contact, threat bars, "
            "command).") + "</div>")
    if timings:
        rows = [(stage, t.get("median"), t.get("p99")) for stage, t in timings.items()]
        sec.body.append("<div><h3>Time per stage</h3>"
                        + table(["stage", "median (ms)", "p99 (ms)"], rows) + "</div>")
    sec.body.append("</div>")
    if video.exists():
        sec.body.append(moments(video, records, fa, av))
    for caption, data in run_figures(records):
        sec.body.append(image(data, caption))
    return sec


def moments(video: Path, records: list[dict[str, Any]], first_approaching: dict[str, Any] | None,
            first_avoid: dict[str, Any] | None) -> str:
    """Frames of the annotated video at the run's moments: the first approaching obstacle, the
    first avoidance, the highest risk (JPEG, side by side)."""
    import cv2

    wanted: list[tuple[str, int]] = []
    if first_approaching:
        wanted.append(("first approaching obstacle", int(first_approaching["frame"])))
    if first_avoid:
        wanted.append((f"first avoidance ({first_avoid['command']})", int(first_avoid["frame"])))
    risky = [r for r in records if r.get("risk") is not None and "frame" in r]
    if risky:
        top = max(risky, key=lambda r: r["risk"])
        if top["risk"] > 0:
            wanted.append((f"highest risk ({top['risk']:.2f})", int(top["frame"])))
    merged: dict[int, list[str]] = {}
    for label, frame in wanted:  # one picture per frame, its labels joined
        merged.setdefault(frame, []).append(label)
    wanted = [(" and ".join(labels), frame) for frame, labels in merged.items()]
    # the video holds the processed frames in order: a frame's position is its record's
    position = {r["frame"]: k for k, r in enumerate(r for r in records if "threat" in r)}
    cells = []
    cap = cv2.VideoCapture(str(video))
    try:
        for label, frame in wanted:
            if frame not in position:
                continue
            cap.set(cv2.CAP_PROP_POS_FRAMES, position[frame])
            ok, img = cap.read()
            if not ok:
                continue
            if img.shape[1] > 420:
                img = cv2.resize(img, (420, round(img.shape[0] * 420 / img.shape[1])),
                                 interpolation=cv2.INTER_AREA)
            ok, jpeg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 85])
            if ok:
                cells.append("<div>" + image(jpeg.tobytes(), f"{label}: frame {frame}",
                                             mime="image/jpeg") + "</div>")
    finally:
        cap.release()
    return ("<h3>Moments</h3><div class=\"cols moments\">" + "".join(cells) + "</div>"
            if cells else "")


# -- a simulator output -----------------------------------------------------------------------
def sim_section(page: Page, folder: Path) -> Section:
    doc = json.loads((folder / "results.json").read_text(encoding="utf-8"))
    s = doc.get("summary", {})
    sec = Section(f"Simulator: {doc.get('scenario', '')} ({doc.get('mode', '')})")
    sec.body.append(key_values({"scenario": doc.get("scenario"), "mode": doc.get("mode"),
                                "seed": doc.get("seed"), **s}))
    rows = []
    for r in doc.get("runs", []):
        rows.append((r.get("run"), r.get("end"), r.get("collided_with"), r.get("time_s"),
                     f"{r.get('obstacles_avoided')}/{r.get('obstacles_total')}",
                     r.get("min_clearance_m"), r.get("frames")))
    sec.body.append("<h3>Flights</h3>" + table(
        ["run", "end", "hit", "time (s)", "avoided", "min clearance (m)", "frames"], rows))
    paths = folder / "paths.png"
    if paths.exists():
        sec.body.append(image(paths.read_bytes(), "The flights seen from above: the drone's "
                              "path per run, the obstacles, the goal line."))
    for video in sorted(folder.glob("run_*.mp4"), key=lambda p: p.stem)[:4]:
        sec.body.append(page.video(video, f"{video.name}: the onboard camera with the overlay."))
    return sec


# -- evaluations --------------------------------------------------------------------------------
def _flat(d: Any) -> bool:
    return isinstance(d, dict) and bool(d) and all(
        not isinstance(v, (dict, list)) or (isinstance(v, list) and len(v) <= 4)
        for v in d.values())


def eval_section(page: Page, path: Path) -> Section:
    doc = json.loads(path.read_text(encoding="utf-8"))
    name = doc.get("evaluation", path.stem)
    sec = Section(f"Evaluation: {name}")
    settings = {k: v for k, v in doc.items()
                if k not in ("evaluation", "overall") and not isinstance(v, (dict, list))}
    sec.body.append("<div class=\"cols\"><div><h3>Overall</h3>" + key_values(doc["overall"])
                    + "</div><div><h3>Settings</h3>" + key_values(settings) + "</div></div>")
    for key, value in doc.items():
        # a table per sequence: a mapping of names to flat records of numbers
        if key == "overall" or not isinstance(value, dict) or not value:
            continue
        if all(_flat(v) for v in value.values()):
            cols: list[str] = []
            for v in value.values():
                cols += [c for c in v if c not in cols]
            rows = [[n, *(v.get(c) for c in cols)] for n, v in value.items()]
            sec.body.append(f"<h3>{_e(key.replace('_', ' '))}</h3>"
                            + table([key.rstrip("s") or key, *[c.replace("_", " ") for c in cols]],
                                    rows, cls="wide"))
    for png_path in sorted(path.parent.glob(f"{name}*.png")):
        sec.body.append(image(png_path.read_bytes(), png_path.name))
    return sec


# -- the page -----------------------------------------------------------------------------------
CSS = """
body{font:14px/1.45 system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;margin:0;color:#1d1d1f;
background:#f5f5f7}
header{background:#1d2733;color:#fff;padding:14px 28px}header h1{margin:0;font-size:20px}
header p{margin:2px 0 0;color:#b8c4d0;font-size:12px}
main{max-width:1180px;margin:0 auto;padding:8px 28px 40px}
section{background:#fff;border-radius:8px;padding:6px 20px 18px;margin:18px 0;
box-shadow:0 1px 3px rgba(0,0,0,.08)}
h2{font-size:17px;border-bottom:1px solid #e5e5ea;padding-bottom:6px}h3{font-size:14px;margin:14px 0 6px}
table{border-collapse:collapse;margin:6px 0;font-size:13px}
td,th{padding:3px 10px;border-bottom:1px solid #eee;text-align:left;vertical-align:top}
th{background:#f0f2f5;font-weight:600}td.num{text-align:right;font-variant-numeric:tabular-nums}
table.kv th{display:none}table.kv td:first-child{color:#555}
table.wide{display:block;overflow-x:auto;max-width:100%}
.cols{display:flex;gap:28px;flex-wrap:wrap}.cols>div{flex:1 1 320px}
.moments{gap:14px}.moments>div{flex:0 1 auto}.moments img{max-height:300px}
figure{margin:14px 0}figure img,figure video{max-width:100%;border:1px solid #ddd;border-radius:4px}
figcaption{color:#555;font-size:12px;margin-top:3px}
"""


def _kind_sections(page: Page, folder: Path,
                   progress: Callable[[str], None] | None) -> list[Section]:
    sections: list[Section] = []
    if (folder / "summary.json").exists() and (folder / "frames.jsonl").exists():
        if progress:
            progress("run")
        sections.append(_read(lambda: run_section(page, folder), folder / "summary.json",
                              folder / "frames.jsonl"))
    if (folder / "results.json").exists():
        if progress:
            progress("simulator")
        sections.append(_read(lambda: sim_section(page, folder), folder / "results.json"))
    for path in sorted(folder.glob("*.json")):
        if path.name in ("summary.json", "results.json"):
            continue
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError):
            continue
        if isinstance(doc, dict) and "evaluation" in doc and isinstance(doc.get("overall"), dict):
            if progress:
                progress(f"evaluation {doc['evaluation']}")
            sections.append(_read(lambda: eval_section(page, path), path))  # noqa: B023
    return sections


def _read(make: Callable[[], Section], *files: Path) -> Section:
    """``make()``, or one sentence naming ``files`` when one of them is not what looming
    writes (damaged, cut short, edited, or another program's file of that name)."""
    try:
        return make()
    except (ValueError, KeyError, TypeError, AttributeError, IndexError) as exc:
        # ValueError: JSON that does not parse, text that is not UTF-8; the others: JSON of
        # another shape than looming's
        names = " or ".join(str(f) for f in files)
        raise LoomingError(f"looming report: {names} is damaged or not looming's output "
                           f"({type(exc).__name__}: {exc})") from None


def build(folder: str | Path, out: str | Path | None = None,
          max_video_mb: float = DEFAULT_MAX_VIDEO_MB,
          progress: Callable[[str], None] | None = None) -> Path:
    """Write the report of ``folder`` (``folder/report.html`` unless ``out``); return its path.

    Raises:
        LoomingError: the folder does not exist or holds no looming output.
    """
    root = Path(folder)
    if not root.is_dir():
        raise LoomingError(f"looming report: {root} is not a folder")
    page = Page(root, max_video_mb)
    try:
        sections = _kind_sections(page, root, progress)
    except (json.JSONDecodeError, KeyError) as exc:
        raise LoomingError(f"looming report: {root} holds a damaged output file: {exc}") from None
    if not sections:
        raise LoomingError(f"looming report: {root} holds no looming output (summary.json and "
                           "frames.jsonl of a run or flight, results.json of looming sim, or "
                           "<evaluation>.json of looming eval)")
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    body = "".join(f"<section><h2>{_e(s.title)}</h2>{''.join(s.body)}</section>"
                   for s in sections)
    doc = (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
           f"<meta name=\"viewport\" content=\"width=device-width,initial-scale=1\">"
           f"<title>looming report: {_e(root.resolve().name)}</title><style>{CSS}</style></head>"
           f"<body><header><h1>looming report: {_e(root.resolve().name)}</h1>"
           f"<p>{_e(root.resolve())} &middot; made {now} by looming report</p></header>"
           f"<main>{body}</main></body></html>\n")
    path = Path(out) if out is not None else root / REPORT_NAME
    try:
        path.write_text(doc, encoding="utf-8")
    except OSError as exc:
        raise LoomingError(f"cannot write {path}: {exc.strerror}") from None
    return path
