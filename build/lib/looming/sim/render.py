"""Offscreen rendering of a scenario with Panda3D's software renderer (p3tinydisplay).

No GPU and no GL libraries are needed. Scenario axes (x forward, y left, z up) map to Panda3D's
(X right, Y forward, Z up) as ``(X, Y, Z) = (-y, x, z)``; a yaw from x toward y is Panda3D's
heading. :meth:`Renderer.render` returns ``(H, W, 3) uint8`` **BGR** frames.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import cv2
import numpy as np

from looming.errors import require
from looming.sim import textures
from looming.sim.scenario import CameraSpec, ObstacleSpec, SceneSpec
from looming.sim.world import Body

log = logging.getLogger(__name__)

_PRC = """
load-display p3tinydisplay
window-type offscreen
audio-library-name null
sync-video false
framebuffer-multisample 0
notify-level-x11display fatal
notify-level-device fatal
notify-level-display error
notify-level-gobj error
texture-minfilter linear-mipmap-linear
"""

_loaded = False
_warm = False


def _core():  # type: ignore[no-untyped-def]
    global _loaded
    core = require("panda3d.core", "panda3d", "sim", "The simulator")
    if not _loaded:
        core.loadPrcFileData("looming-sim", _PRC)
        _loaded = True
    return core


def _p(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Scenario (x fwd, y left, z up) -> Panda3D (X right, Y fwd, Z up)."""
    return (-y, x, z)


class _Mesh:
    """Collects triangles with normals and texture coordinates, then makes a Panda3D node."""

    def __init__(self) -> None:
        self.v: list[tuple[float, ...]] = []  # x y z nx ny nz u v (Panda3D axes)
        self.tris: list[tuple[int, int, int]] = []

    def quad(self, corners: list[tuple[float, float, float]], normal: tuple[float, float, float],
             uv: list[tuple[float, float]]) -> None:
        i = len(self.v)
        for c, t in zip(corners, uv, strict=True):
            self.v.append((*c, *normal, *t))
        self.tris += [(i, i + 1, i + 2), (i, i + 2, i + 3)]

    def node(self, name: str):  # type: ignore[no-untyped-def]
        core = _core()
        fmt = core.GeomVertexFormat.getV3n3t2()
        data = core.GeomVertexData(name, fmt, core.Geom.UHStatic)
        data.setNumRows(len(self.v))
        arr = np.asarray(self.v, np.float32)
        vw, nw, tw = (core.GeomVertexWriter(data, c) for c in ("vertex", "normal", "texcoord"))
        for row in arr:
            vw.addData3(float(row[0]), float(row[1]), float(row[2]))
            nw.addData3(float(row[3]), float(row[4]), float(row[5]))
            tw.addData2(float(row[6]), float(row[7]))
        prim = core.GeomTriangles(core.Geom.UHStatic)
        for a, b, c in self.tris:
            prim.addVertices(a, b, c)
        geom = core.Geom(data)
        geom.addPrimitive(prim)
        node = core.GeomNode(name)
        node.addGeom(geom)
        return node


def cylinder(radius: float, z0: float, z1: float, segments: int = 24, u_repeat: float = 1.0,
             v_per_m: float = 0.5, inward: bool = False) -> _Mesh:
    """A vertical cylinder's side around the origin (Panda3D axes)."""
    m = _Mesh()
    for k in range(segments):
        a0, a1 = 2 * math.pi * k / segments, 2 * math.pi * (k + 1) / segments
        p0 = (radius * math.cos(a0), radius * math.sin(a0))
        p1 = (radius * math.cos(a1), radius * math.sin(a1))
        am = (a0 + a1) / 2
        n = (math.cos(am), math.sin(am), 0.0)
        u0, u1 = u_repeat * k / segments, u_repeat * (k + 1) / segments
        v0, v1 = z0 * v_per_m, z1 * v_per_m
        quad = [(p0[0], p0[1], z0), (p1[0], p1[1], z0), (p1[0], p1[1], z1), (p0[0], p0[1], z1)]
        uv = [(u0, v0), (u1, v0), (u1, v1), (u0, v1)]
        if inward:
            quad, uv, n = quad[::-1], uv[::-1], (-n[0], -n[1], 0.0)
        m.quad(quad, n, uv)
    return m


def sphere(radius: float, rings: int = 8, segments: int = 16, squash: float = 1.0) -> _Mesh:
    m = _Mesh()
    for r in range(rings):
        t0, t1 = math.pi * r / rings - math.pi / 2, math.pi * (r + 1) / rings - math.pi / 2
        for k in range(segments):
            a0, a1 = 2 * math.pi * k / segments, 2 * math.pi * (k + 1) / segments

            def pt(t: float, a: float) -> tuple[float, float, float]:
                return (radius * math.cos(t) * math.cos(a), radius * math.cos(t) * math.sin(a),
                        squash * radius * math.sin(t))
            tm, am = (t0 + t1) / 2, (a0 + a1) / 2
            n = (math.cos(tm) * math.cos(am), math.cos(tm) * math.sin(am), math.sin(tm))
            m.quad([pt(t0, a0), pt(t0, a1), pt(t1, a1), pt(t1, a0)], n,
                   [(2 * k / segments, r / rings), (2 * (k + 1) / segments, r / rings),
                    (2 * (k + 1) / segments, (r + 1) / rings), (2 * k / segments, (r + 1) / rings)])
    return m


def box(lx: float, wy: float, z0: float, z1: float, uv_per_m: float | None = None,
        v_per_m: float | None = None) -> _Mesh:
    """A box centred on the origin in x/y (scenario axes: ``lx`` along x, ``wy`` along y),
    from height ``z0`` to ``z1``. Each face gets the texture once (``uv_per_m`` None) or tiled
    (``v_per_m``: another tiling upward)."""
    m = _Mesh()
    hx, hy = lx / 2, wy / 2

    def uv(w: float, h: float) -> list[tuple[float, float]]:
        su, sv = (1.0, 1.0) if uv_per_m is None else (
            w * uv_per_m, h * (uv_per_m if v_per_m is None else v_per_m))
        return [(0, 0), (su, 0), (su, sv), (0, sv)]
    h = z1 - z0
    # faces in scenario axes, converted with _p; counter-clockwise seen from outside
    faces = [
        ([(hx, -hy), (hx, hy)], (1, 0), 2 * hy),    # front (+x)
        ([(-hx, hy), (-hx, -hy)], (-1, 0), 2 * hy),  # back
        ([(hx, hy), (-hx, hy)], (0, 1), 2 * hx),    # left (+y)
        ([(-hx, -hy), (hx, -hy)], (0, -1), 2 * hx),  # right
    ]
    for (a, b), (nx, ny), w in faces:
        quad = [_p(a[0], a[1], z0), _p(b[0], b[1], z0), _p(b[0], b[1], z1), _p(a[0], a[1], z1)]
        m.quad(quad, _p(nx, ny, 0), uv(w, h))
    top = [_p(-hx, -hy, z1), _p(hx, -hy, z1), _p(hx, hy, z1), _p(-hx, hy, z1)]
    m.quad(top, (0, 0, 1), uv(2 * hx, 2 * hy))
    return m


def _ccw(tri: list[np.ndarray]) -> bool:
    (ax, ay), (bx, by), (cx, cy) = tri
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) > 0


class Renderer:
    """One scene in an offscreen buffer; ``render(x, y, z, yaw_rad)`` -> BGR frame.

    Args:
        camera: resolution, field of view and pitch.
        scene: ground, backdrop and light.
        obstacles: the run's obstacles (after randomisation).
        texture_seed: varies every texture (0 = the canonical ones).
        light_azimuth_deg: direction the sunlight comes from (from x toward y).
    """

    def __init__(self, camera: CameraSpec, scene: SceneSpec, obstacles: tuple[ObstacleSpec, ...],
                 texture_seed: int = 0, light_azimuth_deg: float | None = None) -> None:
        global _warm
        if not _warm:
            # The first offscreen buffer of a process renders a few pixels differently from the
            # later ones; a throwaway buffer first makes every run's frames identical (same seed,
            # same run), whatever ran before it in the process.
            _warm = True
            Renderer(camera, SceneSpec(backdrop_trees=0), ()).close()
        core = _core()
        self.core = core
        self.camera_spec = camera
        self._seed = texture_seed
        self._tex_cache: dict[tuple[str, int], object] = {}
        self.engine = core.GraphicsEngine.getGlobalPtr()
        pipe = core.GraphicsPipeSelection.getGlobalPtr().makeModulePipe("p3tinydisplay")
        if pipe is None:
            raise RuntimeError("Panda3D's p3tinydisplay software renderer is not available")
        self.pipe = pipe
        fb = core.FrameBufferProperties()
        fb.setRgbColor(True)
        fb.setDepthBits(16)
        wp = core.WindowProperties.size(camera.width, camera.height)
        flags = core.GraphicsPipe.BFRefuseWindow
        self.buffer = self.engine.makeOutput(pipe, "looming-sim", 0, fb, wp, flags)
        if self.buffer is None:
            raise RuntimeError("Panda3D could not open an offscreen buffer")
        self.tex = core.Texture()
        self.buffer.addRenderTexture(self.tex, core.GraphicsOutput.RTMCopyRam)
        self.buffer.setClearColor(core.LColor(0.62, 0.75, 0.9, 1))
        self.root = core.NodePath("scene")
        lens = core.PerspectiveLens()
        vfov = 2 * math.degrees(math.atan(math.tan(math.radians(camera.hfov_deg / 2))
                                          * camera.height / camera.width))
        lens.setFov(camera.hfov_deg, vfov)
        lens.setNearFar(0.05, 400.0)
        cam_node = core.Camera("cam", lens)
        self.cam = self.root.attachNewNode(cam_node)
        dr = self.buffer.makeDisplayRegion()
        dr.setCamera(self.cam)
        self._build(scene, obstacles,
                    scene.light_azimuth_deg if light_azimuth_deg is None else light_azimuth_deg)

    # -- scene ------------------------------------------------------------------------------

    def _texture(self, name: str, seed_offset: int = 0):  # type: ignore[no-untyped-def]
        key = (name, seed_offset)
        if key not in self._tex_cache:
            core = self.core
            img = textures.get(name, (self._seed + seed_offset) % (2**31))
            h, w = img.shape[:2]
            t = core.Texture(name)
            t.setup2dTexture(w, h, core.Texture.T_unsigned_byte, core.Texture.F_rgb)
            t.setRamImage(np.ascontiguousarray(img[::-1]).tobytes())  # Panda3D: bottom row first
            t.setWrapU(core.SamplerState.WM_repeat)
            t.setWrapV(core.SamplerState.WM_repeat)
            t.setMinfilter(core.SamplerState.FT_linear_mipmap_linear)
            t.setMagfilter(core.SamplerState.FT_linear)
            self._tex_cache[key] = t
        return self._tex_cache[key]

    def _add(self, mesh: _Mesh, texture: str, at: tuple[float, float, float] = (0, 0, 0),
             heading_deg: float = 0.0, seed_offset: int = 0, lit: bool = True,
             parent=None):  # type: ignore[no-untyped-def]
        np_ = (self.root if parent is None else parent).attachNewNode(mesh.node(texture))
        np_.setPos(*_p(*at))
        np_.setH(heading_deg)
        np_.setTexture(self._texture(texture, seed_offset))
        if not lit:
            np_.setLightOff()
        return np_

    def _build(self, scene: SceneSpec, obstacles: tuple[ObstacleSpec, ...],
               light_az_deg: float) -> None:
        core = self.core
        rng = np.random.default_rng(self._seed)
        # light: sun + sky
        sun = core.DirectionalLight("sun")
        sun.setColor(core.LColor(scene.light, scene.light, scene.light * 0.95, 1))
        sun_np = self.root.attachNewNode(sun)
        az, el = math.radians(light_az_deg), math.radians(scene.light_elevation_deg)
        d = (-math.cos(el) * math.cos(az), -math.cos(el) * math.sin(az), -math.sin(el))
        sun_np.lookAt(core.LPoint3(*_p(*d)))
        amb = core.AmbientLight("sky")
        amb.setColor(core.LColor(scene.ambient, scene.ambient, scene.ambient * 1.05, 1))
        self.root.setLight(sun_np)
        self.root.setLight(self.root.attachNewNode(amb))
        # ground: tiles of 4 m
        g = _Mesh()
        half, tile = 150.0, 4.0 if scene.ground != "asphalt" else 3.0
        g.quad([(-half, -half, 0), (half, -half, 0), (half, half, 0), (-half, half, 0)],
               (0, 0, 1), [(0, 0), (2 * half / tile, 0), (2 * half / tile, 2 * half / tile),
                           (0, 2 * half / tile)])
        ground = self._add(g, scene.ground)
        if scene.shadows or scene.road_width_m > 0:  # drawn first, the overlays over it
            ground.setBin("background", 0)
        # backdrop panorama and scattered far trees
        self._add(cylinder(90.0, -1.0, 40.0, 48, u_repeat=3.0, v_per_m=1 / 41.0, inward=True),
                  "backdrop", lit=False)
        r0, r1 = scene.backdrop_radius_m
        for i in range(scene.backdrop_trees):
            ang = rng.uniform(-math.pi, math.pi)
            dist = rng.uniform(r0, r1)
            x, y = 6.0 + dist * math.cos(ang), dist * math.sin(ang)
            self._tree(x, y, rng.uniform(0.15, 0.35), rng.uniform(5, 9), f"bark-{'dark' if i % 2 else 'light'}"
                       if i % 3 else "bark", seed_offset=100 + i, canopy_m=rng.uniform(1.5, 3.0))
        if scene.road_width_m > 0:
            self._road(scene)
        self._moving: list[tuple[ObstacleSpec, object]] = []
        for i, ob in enumerate(obstacles):
            # a moving obstacle's meshes hang from a node that moves; a still one's are placed
            # in the scene directly (as they always were: the same pixels)
            if ob.moving:
                holder = self.root.attachNewNode(ob.name or f"obstacle {i}")
                holder.setPos(*_p(ob.position[0], ob.position[1], 0.0))
                self._moving.append((ob, holder))
                origin = (0.0, 0.0)
            else:
                holder, origin = self.root, ob.position
            self._obstacle(ob, i, holder, origin)
            if scene.shadows:
                self._shadow(ob, holder, origin, light_az_deg, scene.light_elevation_deg, i)

    def _obstacle(self, ob: ObstacleSpec, i: int, at,  # type: ignore[no-untyped-def]
                  origin: tuple[float, float]) -> None:
        """One obstacle's meshes under the node ``at``, its footprint centred on ``origin``."""
        o = (origin[0], origin[1], 0.0)
        if ob.kind == "tree":
            self._tree(origin[0], origin[1], ob.radius_m, ob.height_m, ob.texture or "bark", seed_offset=i,
                       canopy_m=max(1.2, 6 * ob.radius_m), parent=at)
        elif ob.kind in ("pole", "sign"):
            r, h = ob.radius_m, ob.height_m
            self._add(cylinder(r, 0.0, h, 12, u_repeat=1.0, v_per_m=0.5), ob.texture or "metal",
                      o, 0.0, i, parent=at)
            if ob.kind == "sign":  # a 0.6 m plate at the top, its face toward -x
                side = 0.6
                self._add(box(0.04, side, h - side, h), "sign", (o[0] - r - 0.03, o[1], 0.0),
                          0.0, i, parent=at)
        elif ob.kind == "person":
            r, h = ob.radius_m, ob.height_m
            self._add(cylinder(r, 0.0, 0.86 * h, 14, u_repeat=1.0, v_per_m=1 / (0.86 * h)),
                      ob.texture or "clothes", o, 0.0, i, parent=at)
            self._add(sphere(0.07 * h, 6, 10), "clothes", (o[0], o[1], 0.93 * h), 0.0, i,
                      parent=at)
        elif ob.kind == "car":
            self._car(ob, i, at, origin)
        else:
            lx, wy, h = ob.size_m
            tex = ob.texture or {"wall": "brick", "building": "facade", "hedge": "hedge"}.get(
                ob.kind, "crate")
            if tex.startswith("facade"):  # a storey of 3 m, a window every 2 m
                mesh = box(lx, wy, 0.0, h, uv_per_m=0.5, v_per_m=1 / 3.0)
            else:
                mesh = box(lx, wy, 0.0, h, uv_per_m=1.0)
            self._add(mesh, tex, o, ob.yaw_deg, i, parent=at)

    def _road(self, scene: SceneSpec) -> None:
        """An asphalt strip along x centred on y = 0, with edge lines and a dashed centre line."""
        w = scene.road_width_m
        x0, x1 = -30.0, 80.0  # inside the backdrop (90 m)
        m = _Mesh()
        m.quad([_p(x0, w / 2, 0.004), _p(x0, -w / 2, 0.004), _p(x1, -w / 2, 0.004),
                _p(x1, w / 2, 0.004)], (0, 0, 1),
               [(0, w / 3), (0, 0), ((x1 - x0) / 3, 0), ((x1 - x0) / 3, w / 3)])
        self._overlay(self._add(m, "asphalt", seed_offset=50), 0)
        if not scene.road_markings:
            return
        lines = _Mesh()
        z, half = 0.008, 0.06

        def strip(xa: float, xb: float, yc: float) -> None:
            lines.quad([_p(xa, yc + half, z), _p(xa, yc - half, z), _p(xb, yc - half, z),
                        _p(xb, yc + half, z)], (0, 0, 1), [(0, 0), (1, 0), (1, 1), (0, 1)])
        for yc in (w / 2 - 0.3, -w / 2 + 0.3):
            strip(x0, x1, yc)
        for xa in np.arange(x0, x1, 9.0):
            strip(float(xa), float(xa) + 3.0, 0.0)
        self._overlay(self._add(lines, "marking"), 1)

    def _overlay(self, node, order: int) -> None:  # type: ignore[no-untyped-def]
        """Draw ``node`` (flat on the ground) after the ground, before everything standing on
        it, without depth test: a 16-bit depth buffer cannot tell millimetres apart at 10 m."""
        core = self.core
        mgr = core.CullBinManager.getGlobalPtr()
        if mgr.findBin("ground-overlay") < 0:
            mgr.addBin("ground-overlay", core.CullBinEnums.BT_fixed, 15)
        node.setBin("ground-overlay", order)
        node.setDepthTest(False)
        node.setDepthWrite(False)

    def _shadow(self, ob: ObstacleSpec, at, origin: tuple[float, float],  # type: ignore[no-untyped-def]
                az_deg: float, el_deg: float, i: int) -> None:
        """A cast shadow on the ground: the footprint swept away from the sun by its height
        (the software renderer has no shadow maps), half-transparent black."""
        core = self.core
        body = Body.of(dataclasses.replace(ob, position=origin))
        az, el = math.radians(az_deg), math.radians(max(5.0, el_deg))
        reach = 1.0 / math.tan(el)
        away = np.array([-math.cos(az), -math.sin(az)]) * reach
        if body.radius_m > 0:
            k = np.linspace(0, 2 * math.pi, 16, endpoint=False)
            foot = np.stack([body.radius_m * np.cos(k), body.radius_m * np.sin(k)], 1) + origin
        else:
            foot = body.corners()
        tops = [(foot, min(ob.height_m if body.radius_m > 0 else ob.size_m[2], 12.0))]
        if ob.kind == "tree":  # the canopy's shadow: a disc around its centre's projection
            c = max(1.2, 6 * ob.radius_m)
            k = np.linspace(0, 2 * math.pi, 20, endpoint=False)
            disc = np.stack([c * np.cos(k), 0.8 * c * np.sin(k)], 1) + origin
            tops.append((disc, ob.height_m + 0.5 * c))
        for n, (pts, h) in enumerate(tops):
            swept = np.concatenate([pts, pts + away * h]) if n == 0 else pts + away * h
            hull = cv2.convexHull(swept.astype(np.float32))[:, 0, :]
            m = _Mesh()
            z = 0.012 + 0.0005 * (i % 10)
            for a in range(1, len(hull) - 1):
                tri = [hull[0], hull[a], hull[a + 1]]
                i0 = len(m.v)
                for px, py in tri:
                    m.v.append((*_p(float(px), float(py), z), 0.0, 0.0, 1.0, 0.0, 0.0))
                m.tris.append((i0, i0 + 1, i0 + 2) if _ccw(tri) else (i0, i0 + 2, i0 + 1))
            node = self._add(m, "shadow", lit=False, parent=at)
            node.setTransparency(core.TransparencyAttrib.M_alpha)
            node.setColorScale(1, 1, 1, 0.42)
            self._overlay(node, 2)

    def _tree(self, x: float, y: float, radius: float, height: float, texture: str,
              seed_offset: int, canopy_m: float, parent=None) -> None:  # type: ignore[no-untyped-def]
        circumference = 2 * math.pi * radius
        self._add(cylinder(radius, 0.0, height, 20, u_repeat=max(1.0, round(circumference / 0.8)),
                           v_per_m=0.6), texture, (x, y, 0), 0.0, seed_offset, parent=parent)
        self._add(sphere(canopy_m, squash=0.8), "canopy", (x, y, height + 0.5 * canopy_m), 0.0,
                  seed_offset, parent=parent)

    def _car(self, ob: ObstacleSpec, i: int, at,  # type: ignore[no-untyped-def]
             origin: tuple[float, float]) -> None:
        x, y = origin
        lx, wy, h = ob.size_m
        paint_name = ob.texture or f"paint-{('red', 'blue', 'white', 'grey', 'green')[i % 5]}"
        wheel_r = min(0.33, 0.22 * h)
        body_top = 0.6 * h
        self._add(box(lx, wy, wheel_r * 0.8, body_top), paint_name, (x, y, 0), ob.yaw_deg, i,
                  parent=at)
        cab = self._add(box(0.55 * lx, 0.9 * wy, body_top, h), "glass", (x, y, 0), ob.yaw_deg, i,
                        parent=at)
        cab.setPos(cab, *_p(-0.08 * lx, 0, 0))
        for sx in (-0.32, 0.32):
            for sy in (-0.5, 0.5):
                wm = cylinder(wheel_r, -0.11, 0.11, 14, u_repeat=2.0, v_per_m=1.0)
                w = self._add(wm, "tyre", (x, y, 0), ob.yaw_deg, i, parent=at)
                w.setPos(w, *_p(sx * lx, sy * (wy - 0.1), wheel_r))
                w.setR(w, 90)  # axle along the car's width

    # -- frames -----------------------------------------------------------------------------

    def render(self, x: float, y: float, z: float, yaw_rad: float, pitch_rad: float = 0.0,
               roll_rad: float = 0.0, t_s: float = 0.0) -> np.ndarray:
        """The camera's view from ``(x, y, z)`` m with yaw ``yaw_rad`` (and the body's pitch,
        nose up, and roll, left side up) ``t_s`` into the flight (moving obstacles):
        ``(H, W, 3) uint8`` BGR."""
        for ob, holder in self._moving:
            px, py = ob.position_at(t_s)
            holder.setPos(*_p(px, py, 0.0))  # type: ignore[attr-defined]
        self.cam.setPos(*_p(x, y, z))
        self.cam.setHpr(math.degrees(yaw_rad), self.camera_spec.pitch_deg
                        + math.degrees(pitch_rad), math.degrees(roll_rad))
        self.engine.renderFrame()
        data = self.tex.getRamImageAs("BGR")
        h, w = self.tex.getYSize(), self.tex.getXSize()
        img = np.frombuffer(memoryview(data), np.uint8).reshape(h, w, 3)
        return np.ascontiguousarray(img[::-1])

    def render_pose(self, pose: tuple[float, ...], t_s: float) -> np.ndarray:
        """:meth:`render` from ``(x, y, z, yaw, pitch, roll)`` at ``t_s``."""
        x, y, z, yaw, pitch, roll = pose
        return self.render(x, y, z, yaw, pitch, roll, t_s=t_s)

    def close(self) -> None:
        if self.buffer is not None:
            self.engine.removeWindow(self.buffer)
            self.buffer = None
            self.root.removeNode()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
