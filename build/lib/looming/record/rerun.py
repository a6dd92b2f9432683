"""Rerun: the same content as the Foxglove channels, for Rerun users (``--rerun`` spawns a viewer,
``--rerun-save FILE.rrd`` writes a file), through ``rerun-sdk`` (extra ``rerun``).

Entity paths (:data:`ENTITIES`), on two timelines: ``frame`` (the frame index) and ``time``
(the frame's time since the first frame, s):

* ``camera/image``: the frame (JPEG, :class:`rerun.EncodedImage`);
* ``camera/image/points``, ``camera/image/flow``, ``camera/image/obstacles``,
  ``camera/image/outline``: tracked points (red near, green far), their flow, obstacle boxes with
  their time to contact and scale as labels, the foreground outline;
* ``threat/left``, ``threat/centre``, ``threat/right``, ``risk``, ``command/vx_mps``,
  ``command/vy_mps``, ``command/yaw_rate_radps``, ``timings/<stage>``: scalars to plot;
  ``command/name`` and, in flights, ``failsafe``: text;
* ``world/obstacles``, ``world/drone``, ``world/path``: the simulator's 3-D scene.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from looming.errors import LoomingError, require
from looming.record.foxglove import JPEG_QUALITY, MAX_OUTLINES, MAX_PATH_POINTS
from looming.record.frame import FrameRecord, Recorder, Scene

#: the entity paths written for every frame (more in flights and in the simulator).
ENTITIES = ("camera/image", "camera/image/points", "camera/image/flow",
            "camera/image/obstacles", "threat/left", "threat/centre", "threat/right",
            "command/vx_mps", "command/vy_mps", "command/yaw_rate_radps", "command/name",
            "timings/total")

_RED, _GREEN, _BLUE = (255, 0, 0), (0, 200, 0), (0, 80, 255)
_YELLOW, _GREY, _CYAN = (255, 220, 0), (160, 160, 160), (0, 255, 255)


class RerunRecorder(Recorder):
    """Logs to a Rerun recording: a spawned viewer (``spawn``), a ``.rrd`` file (``save``), or both.

    Args:
        save: the ``.rrd`` file to write (``None``: none).
        spawn: start a Rerun viewer and stream to it.
        application_id: the recording's application name in the viewer.
    """

    name = "rerun"

    def __init__(self, save: str | Path | None = None, spawn: bool = False,
                 application_id: str = "looming") -> None:
        if save is None and not spawn:
            raise ValueError("a Rerun recorder needs a file, a viewer, or both")
        rr = require("rerun", "rerun-sdk", "rerun", "--rerun and --rerun-save")
        self.rr = rr
        self.path = Path(save) if save is not None else None
        self.stream = rr.RecordingStream(application_id)
        sinks: list[Any] = []
        if self.path is not None:
            if self.path.suffix.lower() != ".rrd":
                raise LoomingError(f"--rerun-save {self.path}: the file name must end in .rrd")
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise LoomingError(f"cannot write {self.path}: {exc.strerror}") from None
            sinks.append(rr.FileSink(str(self.path)))
        if spawn:
            try:
                rr.spawn(port=9876, connect=False, recording=self.stream)
            except Exception as exc:
                raise LoomingError(f"--rerun: cannot start the Rerun viewer: {exc} (is the "
                                   "'rerun' command on the PATH? it comes with rerun-sdk)") from None
            sinks.append(rr.GrpcSink())
        self.stream.set_sinks(*sinks)
        self._t0: float | None = None
        self._path: list[tuple[float, float, float]] = []
        self._closed = False
        self.frames = 0

    def scene(self, scene: Scene) -> None:
        rr = self.rr
        self.stream.set_time("frame", sequence=0)
        centres, halves, labels, colours = [], [], [], []
        for ob in scene.objects:
            length, width, height = ob.size_m
            centres.append((ob.position_m[0], ob.position_m[1], height / 2))
            halves.append((length / 2, width / 2, height / 2))
            labels.append(ob.name)
            colours.append((60, 140, 50) if ob.kind == "tree" else (150, 150, 165))
        if centres:
            rotations = [rr.RotationAxisAngle(axis=(0, 0, 1), radians=ob.yaw_rad)
                         for ob in scene.objects]
            self.stream.log("world/obstacles", rr.Boxes3D(
                centers=centres, half_sizes=halves, labels=labels, colors=colours,
                rotation_axis_angles=rotations, fill_mode="solid"), static=True)
        if scene.goal_x_m is not None:
            g = scene.goal_x_m
            self.stream.log("world/goal", rr.LineStrips3D([[(g, -10.0, 0.0), (g, 10.0, 0.0)]],
                                                          colors=[(30, 230, 30)]), static=True)

    def write(self, record: FrameRecord) -> None:
        if self._closed:
            return
        rr, s = self.rr, self.stream
        r = record.result
        if self._t0 is None:
            self._t0 = r.t_s
        s.set_time("frame", sequence=r.frame)
        s.set_time("time", duration=max(0.0, r.t_s - self._t0))
        if record.image is not None:
            ok, jpeg = cv2.imencode(".jpg", record.image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            if ok:
                s.log("camera/image", rr.EncodedImage(contents=jpeg.tobytes(),
                                                      media_type="image/jpeg"))
        near = r.near.astype(bool)
        cur = r.points.astype(np.float32) + 0.5
        prev = r.prev_points.astype(np.float32) + 0.5
        colours = np.where(near[:, None], np.array(_RED, np.uint8), np.array(_GREEN, np.uint8))
        s.log("camera/image/points", rr.Points2D(cur, colors=colours, radii=2.0))
        s.log("camera/image/flow", rr.LineStrips2D(np.stack([prev, cur], axis=1),
                                                   colors=[_BLUE], radii=0.5))
        boxes = [o.bbox_px for o in r.obstacles]
        labels, box_colours = [], []
        for ob in r.obstacles:
            if ob.approaching and math.isfinite(ob.ttc_s):
                labels.append(f"ttc {ob.ttc_s:.1f}s x{ob.scale:.2f}")
            elif ob.near:
                labels.append(f"near {ob.near_fraction:.0%}")
            else:
                labels.append(f"{ob.threat:.2f}")
            box_colours.append(_RED if ob.approaching else (_YELLOW if ob.near else _GREY))
        s.log("camera/image/obstacles", rr.Boxes2D(array=np.asarray(boxes, np.float32).reshape(-1, 4),
                                                   array_format=rr.Box2DFormat.XYWH,
                                                   labels=labels, colors=box_colours))
        if r.mask is not None and r.mask.ndim == 2:
            contours, _ = cv2.findContours(r.mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            largest = sorted(contours, key=len, reverse=True)[:MAX_OUTLINES]
            strips = [np.vstack([c.reshape(-1, 2), c.reshape(-1, 2)[:1]]).astype(np.float32) + 0.5
                      for c in largest if len(c) >= 3]
            s.log("camera/image/outline", rr.LineStrips2D(strips, colors=[_CYAN], radii=0.5))
        t = r.threat
        for name, value in (("left", t.left), ("centre", t.centre), ("right", t.right)):
            s.log(f"threat/{name}", rr.Scalars(value))
        v = r.control.velocity
        s.log("command/vx_mps", rr.Scalars(v.vx_mps))
        s.log("command/vy_mps", rr.Scalars(v.vy_mps))
        s.log("command/yaw_rate_radps", rr.Scalars(v.yaw_rate_radps))
        s.log("command/name", rr.TextLog(r.control.command.value))
        if record.risk is not None:
            s.log("risk", rr.Scalars(record.risk))
        for stage, ms in r.timings_ms.items():
            s.log(f"timings/{stage}", rr.Scalars(ms))
        if record.sent is not None:
            sent = record.sent
            s.log("failsafe", rr.TextLog(f"{sent.get('health', '')}: {sent['command']}"
                                         + (f" ({sent['reason']})" if sent.get("reason") else "")))
            s.log("sent/vx_mps", rr.Scalars(float(sent["velocity"][0])))
            s.log("sent/vy_mps", rr.Scalars(float(sent["velocity"][1])))
        if record.vehicle is not None:
            s.log("vehicle/link_ok", rr.Scalars(float(bool(record.vehicle.get("link_ok")))))
            battery = record.vehicle.get("battery_pct")
            if battery is not None:
                s.log("vehicle/battery_pct", rr.Scalars(float(battery)))
        if record.pose is not None:
            p = record.pose
            s.log("world/drone", rr.Transform3D(
                translation=(p.x_m, p.y_m, p.z_m),
                rotation=rr.RotationAxisAngle(axis=(0, 0, 1), radians=p.yaw_rad)))
            s.log("world/drone/body", rr.Boxes3D(half_sizes=[(0.15, 0.15, 0.04)],
                                                 colors=[(50, 100, 230)]))
            self._path.append((p.x_m, p.y_m, p.z_m))
            if len(self._path) > MAX_PATH_POINTS:
                del self._path[: len(self._path) - MAX_PATH_POINTS]
            s.log("world/path", rr.LineStrips3D([self._path], colors=[(50, 150, 255)]))
        self.frames += 1

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self.stream.flush()
        self.stream.disconnect()

    def describe(self) -> str:
        where = [f"Rerun recording {self.path} ({self.frames} frames)"] if self.path else []
        return ", ".join(where or ["Rerun viewer"])
