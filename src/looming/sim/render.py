"""Offscreen rendering of a scenario with Panda3D's software renderer (p3tinydisplay).

No GPU and no GL libraries are needed. Scenario axes (x forward, y left, z up) map to Panda3D's
(X right, Y forward, Z up) as ``(X, Y, Z) = (-y, x, z)``; a yaw from x toward y is Panda3D's
heading. :meth:`Renderer.render` returns ``(H, W, 3) uint8`` **BGR** frames.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from looming.errors import require
from looming.sim import textures
from looming.sim.scenario import CameraSpec, ObstacleSpec, SceneSpec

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


def box(lx: float, wy: float, z0: float, z1: float, uv_per_m: float | None = None) -> _Mesh:
    """A box centred on the origin in x/y (scenario axes: ``lx`` along x, ``wy`` along y),
    from height ``z0`` to ``z1``. Each face gets the texture once (``uv_per_m`` None) or tiled."""
    m = _Mesh()
    hx, hy = lx / 2, wy / 2

    def uv(w: float, h: float) -> list[tuple[float, float]]:
        su, sv = (1.0, 1.0) if uv_per_m is None else (w * uv_per_m, h * uv_per_m)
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
             heading_deg: float = 0.0, seed_offset: int = 0, lit: bool = True):  # type: ignore[no-untyped-def]
        np_ = self.root.attachNewNode(mesh.node(texture))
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
        self._add(g, scene.ground)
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
        for i, ob in enumerate(obstacles):
            x, y = ob.position
            if ob.kind == "tree":
                self._tree(x, y, ob.radius_m, ob.height_m, ob.texture or "bark", seed_offset=i,
                           canopy_m=max(1.2, 6 * ob.radius_m))
            elif ob.kind == "car":
                self._car(ob, i)
            else:
                lx, wy, h = ob.size_m
                tex = ob.texture or ("brick" if ob.kind == "wall" else "crate")
                self._add(box(lx, wy, 0.0, h, uv_per_m=1.0), tex, (x, y, 0), ob.yaw_deg, i)

    def _tree(self, x: float, y: float, radius: float, height: float, texture: str,
              seed_offset: int, canopy_m: float) -> None:
        circumference = 2 * math.pi * radius
        self._add(cylinder(radius, 0.0, height, 20, u_repeat=max(1.0, round(circumference / 0.8)),
                           v_per_m=0.6), texture, (x, y, 0), 0.0, seed_offset)
        self._add(sphere(canopy_m, squash=0.8), "canopy", (x, y, height + 0.5 * canopy_m), 0.0,
                  seed_offset)

    def _car(self, ob: ObstacleSpec, i: int) -> None:
        x, y = ob.position
        lx, wy, h = ob.size_m
        paint_name = ob.texture or f"paint-{('red', 'blue', 'white', 'grey', 'green')[i % 5]}"
        wheel_r = min(0.33, 0.22 * h)
        body_top = 0.6 * h
        self._add(box(lx, wy, wheel_r * 0.8, body_top), paint_name, (x, y, 0), ob.yaw_deg, i)
        cab = self._add(box(0.55 * lx, 0.9 * wy, body_top, h), "glass", (x, y, 0), ob.yaw_deg, i)
        cab.setPos(cab, *_p(-0.08 * lx, 0, 0))
        for sx in (-0.32, 0.32):
            for sy in (-0.5, 0.5):
                wm = cylinder(wheel_r, -0.11, 0.11, 14, u_repeat=2.0, v_per_m=1.0)
                w = self._add(wm, "tyre", (x, y, 0), ob.yaw_deg, i)
                w.setPos(w, *_p(sx * lx, sy * (wy - 0.1), wheel_r))
                w.setR(w, 90)  # axle along the car's width

    # -- frames -----------------------------------------------------------------------------

    def render(self, x: float, y: float, z: float, yaw_rad: float, pitch_rad: float = 0.0,
               roll_rad: float = 0.0) -> np.ndarray:
        """The camera's view from ``(x, y, z)`` m with yaw ``yaw_rad`` (and the body's pitch,
        nose up, and roll, left side up): ``(H, W, 3) uint8`` BGR."""
        self.cam.setPos(*_p(x, y, z))
        self.cam.setHpr(math.degrees(yaw_rad), self.camera_spec.pitch_deg
                        + math.degrees(pitch_rad), math.degrees(roll_rad))
        self.engine.renderFrame()
        data = self.tex.getRamImageAs("BGR")
        h, w = self.tex.getYSize(), self.tex.getXSize()
        img = np.frombuffer(memoryview(data), np.uint8).reshape(h, w, 3)
        return np.ascontiguousarray(img[::-1])

    def close(self) -> None:
        if self.buffer is not None:
            self.engine.removeWindow(self.buffer)
            self.buffer = None
            self.root.removeNode()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
