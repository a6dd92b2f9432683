"""Foxglove: an MCAP file (``--record FILE.mcap``) and the live WebSocket server (``--foxglove``),
through the ``foxglove-sdk`` package (extra ``foxglove``).

One :class:`FoxgloveRecorder` holds a ``foxglove.Context`` with its channels, an MCAP writer
and/or a WebSocket server: each message is encoded once and goes to both. The channels
(:data:`TOPICS`) use Foxglove's well-known schemas where one fits (protobuf) and JSON with a JSON
Schema for looming's own numbers, so that every field can be plotted:

=========================  =====================================  ================================
topic                      schema                                 what
=========================  =====================================  ================================
``/camera/image``          ``foxglove.CompressedImage`` (JPEG)    the frame the pipeline saw
``/camera/annotations``    ``foxglove.ImageAnnotations``          tracked points and their flow,
                                                                  the foreground outline, obstacle
                                                                  boxes with time to contact and
                                                                  scale, the sector lines
``/looming/frame``         JSON (``looming.Frame``)               the ``frames.jsonl`` record
``/looming/threat``        JSON (``looming.Threat``)              threat per sector, [0, 1]
``/looming/command``       JSON (``looming.Command``)             the command and its velocity
``/looming/risk``          JSON (``looming.Risk``)                the contact clock's risk
``/looming/timings``       JSON (``looming.Timings``)             time per stage, ms
``/looming/failsafe``      JSON (``looming.FailSafe``)            health and reason (flights)
``/vehicle/sent``          JSON (``looming.Sent``)                what was sent to the vehicle
``/vehicle/state``         JSON (``looming.VehicleState``)        what the vehicle reports
``/tf``                    ``foxglove.FrameTransforms``           world -> drone -> camera (sim)
``/sim/world``             ``foxglove.SceneUpdate``               obstacles and the goal line
``/sim/drone``             ``foxglove.SceneUpdate``               the drone, its path, its command
=========================  =====================================  ================================

Times: a message's log time and stamp are the recording's start (wall clock) plus the frame's
time since the first frame, so the timeline follows the frames. Image coordinates follow
Foxglove's convention (0, 0 is the top-left corner of the top-left pixel): point positions are
OpenCV's plus half a pixel; box corners are the ``bbox`` of ``frames.jsonl`` as they are.
"""

from __future__ import annotations

import json
import logging
import math
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from looming.errors import LoomingError, require
from looming.record.frame import FrameRecord, Pose, Recorder, Scene
from looming.types import Command

log = logging.getLogger(__name__)

#: JPEG quality of ``/camera/image`` (OpenCV's scale, 0-100).
JPEG_QUALITY = 90
#: the largest foreground contours drawn as outlines, per frame.
MAX_OUTLINES = 12
#: the path kept in ``/sim/drone``, points.
MAX_PATH_POINTS = 4000
#: the default port of the live server (Foxglove's own default).
DEFAULT_PORT = 8765

#: plottable codes of the command and the fail-safe health (the strings are in the messages too).
COMMAND_CODES = {c.value: i for i, c in enumerate(Command)}
HEALTH_CODES = {"ok": 0, "stale": 1, "perception-error": 2, "link-lost": 3, "landing": 4}

_NUM = {"type": "number"}
_STR = {"type": "string"}


def _schema(title: str, properties: dict[str, Any]) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": properties}


#: JSON Schemas of looming's own channels.
JSON_SCHEMAS: dict[str, dict[str, Any]] = {
    "/looming/frame": _schema("looming.Frame", {
        "frame": {"type": "integer"}, "t_s": _NUM, "command": _STR,
        "obstacles": {"type": "array"}, "n_features": {"type": "integer"},
        "n_tracked": {"type": "integer"}, "timings_ms": {"type": "object"}}),
    "/looming/threat": _schema("looming.Threat", {
        "frame": {"type": "integer"}, "left": _NUM, "centre": _NUM, "right": _NUM, "max": _NUM}),
    "/looming/command": _schema("looming.Command", {
        "frame": {"type": "integer"}, "command": _STR, "code": {"type": "integer"},
        "vx_mps": _NUM, "vy_mps": _NUM, "vz_mps": _NUM, "yaw_rate_radps": _NUM}),
    "/looming/risk": _schema("looming.Risk", {"frame": {"type": "integer"}, "risk": _NUM,
                                              "min_ttc_s": _NUM}),
    "/looming/timings": _schema("looming.Timings", {"frame": {"type": "integer"},
                                                    "total": _NUM}),
    "/looming/failsafe": _schema("looming.FailSafe", {
        "frame": {"type": "integer"}, "health": _STR, "code": {"type": "integer"},
        "reason": _STR}),
    "/vehicle/sent": _schema("looming.Sent", {
        "frame": {"type": "integer"}, "command": _STR, "code": {"type": "integer"},
        "vx_mps": _NUM, "vy_mps": _NUM, "vz_mps": _NUM, "yaw_rate_radps": _NUM,
        "health": _STR, "reason": _STR}),
    "/vehicle/state": _schema("looming.VehicleState", {
        "frame": {"type": "integer"}, "link_ok": {"type": "boolean"},
        "flying": {"type": "boolean"}, "armed": {"type": "boolean"},
        "battery_pct": {"type": ["number", "null"]}, "mode": _STR}),
}

#: every topic and its schema name.
TOPICS: dict[str, str] = {
    "/camera/image": "foxglove.CompressedImage",
    "/camera/annotations": "foxglove.ImageAnnotations",
    **{t: s["title"] for t, s in JSON_SCHEMAS.items()},
    "/tf": "foxglove.FrameTransforms",
    "/sim/world": "foxglove.SceneUpdate",
    "/sim/drone": "foxglove.SceneUpdate",
}


def _foxglove(purpose: str) -> Any:
    return require("foxglove", "foxglove-sdk", "foxglove", purpose)


def _velocity(v: list[float]) -> dict[str, float]:
    return {"vx_mps": v[0], "vy_mps": v[1], "vz_mps": v[2], "yaw_rate_radps": v[3]}


def _quaternion(yaw: float, pitch: float = 0.0, roll: float = 0.0) -> tuple[float, ...]:
    """``(x, y, z, w)`` of the rotation roll about x, then pitch about y, then yaw about z."""
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


class FoxgloveRecorder(Recorder):
    """Writes the channels to an MCAP file, serves them live, or both.

    Args:
        mcap_path: the ``.mcap`` file to write (``None``: no file).
        serve: start the live WebSocket server.
        host: the server's address (``127.0.0.1``: this computer only).
        port: the server's port (0: any free one; :attr:`port` tells which).
        name: the server's name shown in Foxglove.
        allow_overwrite: replace an existing file.
        metadata: written to the file as the MCAP metadata record ``looming`` (the command,
            the configuration as TOML, the mode, the source).
    """

    def __init__(self, mcap_path: str | Path | None = None, serve: bool = False,
                 host: str = "127.0.0.1", port: int = DEFAULT_PORT, name: str = "looming",
                 allow_overwrite: bool = True, metadata: dict[str, str] | None = None) -> None:
        if mcap_path is None and not serve:
            raise ValueError("a Foxglove recorder needs a file, the server, or both")
        fg = _foxglove("--record FILE.mcap and --foxglove")
        from foxglove import channels as fc
        from foxglove import messages as fm

        self._fm, self._fc = fm, fc
        self.name = "foxglove" if mcap_path is None else "mcap"
        self.path = Path(mcap_path) if mcap_path is not None else None
        self.context = fg.Context()
        self._mcap: Any = None
        self.server: Any = None
        if self.path is not None:
            if self.path.suffix.lower() != ".mcap":
                raise LoomingError(f"--record {self.path}: the file name must end in .mcap")
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self._mcap = fg.open_mcap(self.path, allow_overwrite=allow_overwrite,
                                          context=self.context)
            except (OSError, RuntimeError) as exc:  # the SDK raises either for a bad path
                raise LoomingError(f"cannot write {self.path}: {exc}") from None
            if metadata:
                self._mcap.write_metadata("looming", {k: str(v) for k, v in metadata.items()})
        if serve:
            self.name = "mcap+foxglove" if self.path is not None else "foxglove"
            try:
                self.server = fg.start_server(name=name, host=host, port=port,
                                              context=self.context)
            except Exception as exc:  # the SDK raises RuntimeError for a busy or bad address
                self._close_mcap()
                raise LoomingError(f"cannot start the Foxglove server on {host}:{port}: "
                                   f"{exc}") from None
        self.host = host
        self._channels: dict[str, Any] = {}
        self._start_ns = time.time_ns()
        self._t0: float | None = None
        self._path: list[tuple[float, float, float]] = []
        self._closed = False
        self.frames = 0

    @property
    def port(self) -> int | None:
        """The live server's port, or ``None`` without a server."""
        return int(self.server.port) if self.server is not None else None

    # -- channels ------------------------------------------------------------------------------
    def _channel(self, topic: str) -> Any:
        ch = self._channels.get(topic)
        if ch is None:
            if topic in JSON_SCHEMAS:
                import foxglove

                ch = foxglove.Channel(topic, schema=JSON_SCHEMAS[topic], context=self.context)
            else:
                kind = TOPICS[topic].split(".", 1)[1]
                ch = getattr(self._fc, f"{kind}Channel")(topic, context=self.context)
            self._channels[topic] = ch
        return ch

    def _log(self, topic: str, message: Any, log_ns: int) -> None:
        self._channel(topic).log(message, log_time=log_ns)

    def _time(self, t_s: float) -> tuple[int, Any]:
        if self._t0 is None:
            self._t0 = t_s
        ns = self._start_ns + max(0, round((t_s - self._t0) * 1e9))
        return ns, self._fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)

    # -- the static world ----------------------------------------------------------------------
    def scene(self, scene: Scene) -> None:
        fm = self._fm
        entities = []
        for k, ob in enumerate(scene.objects):
            length, width, height = ob.size_m
            pose = _pose_orientation(fm, ob.yaw_rad, ob.position_m, height)
            size = fm.Vector3(x=length, y=width, z=height)
            if ob.kind == "tree":
                colour = fm.Color(r=0.25, g=0.55, b=0.2, a=0.9)
                prim = {"cylinders": [fm.CylinderPrimitive(pose=pose, size=size, bottom_scale=1.0,
                                                           top_scale=1.0, color=colour)]}
            else:
                colour = fm.Color(r=0.6, g=0.6, b=0.65, a=0.9)
                prim = {"cubes": [fm.CubePrimitive(pose=pose, size=size, color=colour)]}
            label = fm.TextPrimitive(
                pose=fm.Pose(position=fm.Vector3(x=ob.position_m[0], y=ob.position_m[1],
                                                 z=height + 0.3)),
                billboard=True, font_size=14.0, scale_invariant=True,
                color=fm.Color(r=1, g=1, b=1, a=1), text=ob.name)
            entities.append(fm.SceneEntity(frame_id="world", id=f"obstacle {k}",
                                           metadata=[fm.KeyValuePair(key="kind", value=ob.kind)],
                                           texts=[label], **prim))
        if scene.goal_x_m is not None:
            g = scene.goal_x_m
            entities.append(fm.SceneEntity(frame_id="world", id="goal", lines=[fm.LinePrimitive(
                type=fm.LinePrimitiveLineType.LineStrip, thickness=3.0, scale_invariant=True,
                points=[fm.Point3(x=g, y=-10.0, z=0.0), fm.Point3(x=g, y=10.0, z=0.0)],
                color=fm.Color(r=0.1, g=0.9, b=0.1, a=1.0))]))
        ns, _ = self._time(self._t0 if self._t0 is not None else 0.0)
        self._log("/sim/world", fm.SceneUpdate(entities=entities), ns)

    # -- one frame -----------------------------------------------------------------------------
    def write(self, record: FrameRecord) -> None:
        if self._closed:
            return
        r = record.result
        ns, stamp = self._time(r.t_s)
        fm = self._fm
        if record.image is not None:
            ok, jpeg = cv2.imencode(".jpg", record.image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            if ok:
                self._log("/camera/image", fm.CompressedImage(timestamp=stamp, frame_id="camera",
                                                              data=jpeg.tobytes(), format="jpeg"),
                          ns)
        width = int(record.image.shape[1]) if record.image is not None else 0
        height = int(record.image.shape[0]) if record.image is not None else 0
        self._log("/camera/annotations", image_annotations(fm, record, stamp, width, height), ns)
        doc = r.to_json()
        if record.risk is not None:
            doc["risk"] = round(record.risk, 4)
        if record.sent is not None:
            doc["sent"] = record.sent
        self._log("/looming/frame", doc, ns)
        frame = r.frame
        t = r.threat
        self._log("/looming/threat", {"frame": frame, "left": t.left, "centre": t.centre,
                                      "right": t.right, "max": t.max}, ns)
        cmd = r.control.command.value
        self._log("/looming/command", {"frame": frame, "command": cmd, "code": COMMAND_CODES[cmd],
                                       **_velocity(r.control.velocity.as_list())}, ns)
        ttcs = [o.ttc_s for o in r.obstacles if o.approaching and math.isfinite(o.ttc_s)]
        risk: dict[str, Any] = {"frame": frame, "risk": record.risk}
        if ttcs:
            risk["min_ttc_s"] = min(ttcs)
        self._log("/looming/risk", risk, ns)
        self._log("/looming/timings", {"frame": frame, **r.timings_ms}, ns)
        if record.sent is not None:
            s = record.sent
            health = str(s.get("health", ""))
            self._log("/looming/failsafe", {"frame": frame, "health": health,
                                            "code": HEALTH_CODES.get(health, -1),
                                            "reason": s.get("reason", "")}, ns)
            self._log("/vehicle/sent", {"frame": frame, "command": s["command"],
                                        "code": COMMAND_CODES.get(s["command"], -1),
                                        **_velocity(list(s["velocity"])), "health": health,
                                        "reason": s.get("reason", "")}, ns)
        if record.vehicle is not None:
            self._log("/vehicle/state", {"frame": frame, **record.vehicle}, ns)
        if record.pose is not None:
            self._drone(record.pose, record, stamp, ns)
        self.frames += 1

    def _drone(self, pose: Pose, record: FrameRecord, stamp: Any, ns: int) -> None:
        fm = self._fm
        q = _quaternion(pose.yaw_rad, pose.pitch_rad, pose.roll_rad)
        body = fm.FrameTransform(timestamp=stamp, parent_frame_id="world", child_frame_id="drone",
                                 translation=fm.Vector3(x=pose.x_m, y=pose.y_m, z=pose.z_m),
                                 rotation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
        # the camera's optical frame (z forward, x right, y down) on the drone's nose
        cam = fm.FrameTransform(timestamp=stamp, parent_frame_id="drone",
                                child_frame_id="camera",
                                translation=fm.Vector3(x=0.1, y=0.0, z=0.0),
                                rotation=fm.Quaternion(x=-0.5, y=0.5, z=-0.5, w=0.5))
        self._log("/tf", fm.FrameTransforms(transforms=[body, cam]), ns)
        self._path.append((pose.x_m, pose.y_m, pose.z_m))
        if len(self._path) > MAX_PATH_POINTS:
            del self._path[: len(self._path) - MAX_PATH_POINTS]
        v = record.result.control.velocity
        speed = math.hypot(v.vx_mps, v.vy_mps)
        heading = math.atan2(v.vy_mps, v.vx_mps)
        aq = _quaternion(heading)
        colour = (fm.Color(r=0.1, g=0.8, b=0.1, a=1.0)
                  if record.result.control.command is Command.FORWARD
                  else fm.Color(r=0.95, g=0.2, b=0.1, a=1.0))
        drone = fm.SceneEntity(
            timestamp=stamp, frame_id="drone", id="drone", frame_locked=True,
            cubes=[fm.CubePrimitive(size=fm.Vector3(x=0.3, y=0.3, z=0.08),
                                    color=fm.Color(r=0.2, g=0.4, b=0.9, a=1.0))],
            arrows=[fm.ArrowPrimitive(
                pose=fm.Pose(orientation=fm.Quaternion(x=aq[0], y=aq[1], z=aq[2], w=aq[3])),
                shaft_length=max(0.05, speed), shaft_diameter=0.04, head_length=0.15,
                head_diameter=0.1, color=colour)] if speed > 0 else [])
        path = fm.SceneEntity(
            timestamp=stamp, frame_id="world", id="path",
            lines=[fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, thickness=2.0,
                                    scale_invariant=True,
                                    points=[fm.Point3(x=x, y=y, z=z) for x, y, z in self._path],
                                    color=fm.Color(r=0.2, g=0.6, b=1.0, a=1.0))])
        self._log("/sim/drone", fm.SceneUpdate(entities=[drone, path]), ns)

    # -- the end -------------------------------------------------------------------------------
    def _close_mcap(self) -> None:
        if self._mcap is not None:
            self._mcap.close()
            self._mcap = None

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._close_mcap()
        if self.server is not None:
            self.server.stop()

    def describe(self) -> str:
        parts = []
        if self.path is not None:
            parts.append(f"recording {self.path} ({self.frames} frames)")
        if self.server is not None:
            parts.append(f"Foxglove server ws://{self.host}:{self.port}")
        return ", ".join(parts)


def _pose_orientation(fm: Any, yaw: float, position: tuple[float, float], height: float) -> Any:
    q = _quaternion(yaw)
    return fm.Pose(position=fm.Vector3(x=position[0], y=position[1], z=height / 2),
                   orientation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))


# RGBA in [0, 1] of the overlay's colours (those of looming.viz.overlay, BGR there).
_RED = (1.0, 0.0, 0.0, 1.0)
_GREEN = (0.0, 0.8, 0.0, 1.0)
_BLUE = (0.0, 0.3, 1.0, 1.0)
_CYAN = (0.0, 1.0, 1.0, 1.0)
_YELLOW = (1.0, 0.86, 0.0, 1.0)
_GREY = (0.63, 0.63, 0.63, 1.0)
_WHITE = (1.0, 1.0, 1.0, 1.0)


def image_annotations(fm: Any, record: FrameRecord, stamp: Any, width: int, height: int) -> Any:
    """The overlay of :func:`looming.viz.overlay.draw` as ``foxglove.ImageAnnotations``:

    * ``points[0]``: the flow, a line list from each point's previous to its current position;
    * ``points[1]``: the tracked points, red when near, green when far;
    * then one line loop per obstacle box (metadata: ``frame``, ``obstacle``, ``ttc_s``,
      ``scale``, ``threat``), red when approaching, yellow when near, grey otherwise;
    * then the foreground outline (the largest contours of the mask, cyan) and the two sector
      lines (white);
    * ``texts``: one label per obstacle (``ttc 1.8s x1.12``, ``near 60%`` or its threat).
    """
    r = record.result

    def colour(c: tuple[float, ...]) -> Any:
        return fm.Color(r=c[0], g=c[1], b=c[2], a=c[3])

    def pts(a: np.ndarray) -> list[Any]:
        return [fm.Point2(x=x, y=y) for x, y in a.tolist()]

    frame_kv = fm.KeyValuePair(key="frame", value=str(r.frame))
    points: list[Any] = []
    cur = r.points.astype(np.float64) + 0.5
    prev = r.prev_points.astype(np.float64) + 0.5
    flow = np.empty((2 * len(cur), 2)) if len(cur) else np.empty((0, 2))
    flow[0::2], flow[1::2] = prev, cur
    points.append(fm.PointsAnnotation(timestamp=stamp, type=fm.PointsAnnotationType.LineList,
                                      points=pts(flow), outline_color=colour(_BLUE),
                                      thickness=1.0, metadata=[frame_kv]))
    near = r.near.astype(bool).tolist()
    red, green = colour(_RED), colour(_GREEN)
    points.append(fm.PointsAnnotation(timestamp=stamp, type=fm.PointsAnnotationType.Points,
                                      points=pts(cur), outline_colors=[red if n else green
                                                                       for n in near],
                                      thickness=4.0, metadata=[frame_kv]))
    texts = []
    for k, ob in enumerate(r.obstacles):
        x, y, w, h = ob.bbox_px
        c = _RED if ob.approaching else (_YELLOW if ob.near else _GREY)
        meta = [frame_kv, fm.KeyValuePair(key="obstacle", value=str(k)),
                fm.KeyValuePair(key="ttc_s", value=json.dumps(
                    round(ob.ttc_s, 3) if math.isfinite(ob.ttc_s) else None)),
                fm.KeyValuePair(key="scale", value=json.dumps(
                    round(ob.scale, 4) if math.isfinite(ob.scale) else None)),
                fm.KeyValuePair(key="threat", value=str(round(ob.threat, 4)))]
        points.append(fm.PointsAnnotation(
            timestamp=stamp, type=fm.PointsAnnotationType.LineLoop,
            points=[fm.Point2(x=float(px), y=float(py))
                    for px, py in ((x, y), (x + w, y), (x + w, y + h), (x, y + h))],
            outline_color=colour(c), thickness=2.0 if ob.threat >= 0.5 else 1.0, metadata=meta))
        label = f"{ob.threat:.2f}"
        if ob.approaching and math.isfinite(ob.ttc_s):
            label = f"ttc {ob.ttc_s:.1f}s x{ob.scale:.2f}"
        elif ob.near:
            label = f"near {ob.near_fraction:.0%}"
        texts.append(fm.TextAnnotation(timestamp=stamp, position=fm.Point2(x=float(x),
                                                                           y=max(12.0, y - 4.0)),
                                       text=label, font_size=12.0, text_color=colour(c),
                                       background_color=fm.Color(r=0, g=0, b=0, a=0.6),
                                       metadata=meta))
    if r.mask is not None and r.mask.ndim == 2:
        contours, _ = cv2.findContours(r.mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        largest = sorted(contours, key=len, reverse=True)[:MAX_OUTLINES]
        for cnt in largest:
            if len(cnt) >= 3:
                points.append(fm.PointsAnnotation(
                    timestamp=stamp, type=fm.PointsAnnotationType.LineLoop,
                    points=pts(cnt.reshape(-1, 2).astype(np.float64) + 0.5),
                    outline_color=colour(_CYAN), thickness=1.0,
                    metadata=[frame_kv, fm.KeyValuePair(key="outline", value="foreground")]))
    if width:
        c0 = width * (1 - record.centre_width) / 2
        c1 = width - c0
        points.append(fm.PointsAnnotation(
            timestamp=stamp, type=fm.PointsAnnotationType.LineList,
            points=[fm.Point2(x=c0, y=0.0), fm.Point2(x=c0, y=float(height)),
                    fm.Point2(x=c1, y=0.0), fm.Point2(x=c1, y=float(height))],
            outline_color=colour(_WHITE), thickness=1.0,
            metadata=[frame_kv, fm.KeyValuePair(key="sectors", value="left|centre|right")]))
    return fm.ImageAnnotations(timestamp=stamp, points=points, texts=texts)
