"""Procedural textures for the simulator, made with numpy (no image files needed).

Each function returns a ``(H, W, 3) uint8`` **BGR** image; ``seed`` varies the pattern (texture
variation between runs), ``tone`` the colour. :func:`get` builds a texture by name and caches it;
a name ending in ``.png``/``.jpg`` is read from that file instead.

Names: ``bark``, ``bark-light``, ``bark-dark``, ``canopy``, ``grass``, ``asphalt``, ``paint-red``,
``paint-blue``, ``paint-white``, ``paint-grey``, ``paint-green``, ``glass``, ``tyre``, ``crate``,
``brick``, ``backdrop``, ``sky``, ``facade``, ``facade-grey``, ``facade-red``, ``hedge``,
``plaster``, ``metal``, ``sign``, ``paving``, ``clothes``, ``marking``, ``shadow``.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache, partial

import cv2
import numpy as np

from looming.sim.scenario import ScenarioError


def noise(shape: tuple[int, int], cells: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """``shape`` float32 smooth noise in about [-1, 1]: a ``cells`` random grid, upsampled (cubic),
    wrapping at the borders so the texture tiles."""
    ch, cw = max(1, cells[0]), max(1, cells[1])
    g = rng.standard_normal((ch, cw)).astype(np.float32)
    g = np.pad(g, ((2, 2), (2, 2)), mode="wrap")
    h, w = shape
    big = cv2.resize(g, (int(w * (cw + 4) / cw), int(h * (ch + 4) / ch)),
                     interpolation=cv2.INTER_CUBIC)
    oy, ox = (big.shape[0] - h) // 2, (big.shape[1] - w) // 2
    return big[oy : oy + h, ox : ox + w]


def fractal(shape: tuple[int, int], base: tuple[int, int], octaves: int, rng: np.random.Generator,
            gain: float = 0.55) -> np.ndarray:
    """Sum of ``octaves`` noises, each twice as fine; normalised to unit std."""
    out = np.zeros(shape, np.float32)
    amp = 1.0
    for o in range(octaves):
        out += amp * noise(shape, (base[0] * 2**o, base[1] * 2**o), rng)
        amp *= gain
    return out / (out.std() + 1e-6)


def _colour(grey: np.ndarray, bgr_dark: tuple[float, float, float],
            bgr_light: tuple[float, float, float]) -> np.ndarray:
    """Map ``grey`` in [0, 1] onto a colour ramp, ``(H, W, 3) uint8`` BGR."""
    g = np.clip(grey, 0.0, 1.0)[..., None]
    img = np.asarray(bgr_dark, np.float32) * (1 - g) + np.asarray(bgr_light, np.float32) * g
    return np.clip(img, 0, 255).astype(np.uint8)


def bark(seed: int, tone: str = "") -> np.ndarray:
    """Bark: vertical ridges and furrows with knots (tiles vertically and around)."""
    rng = np.random.default_rng(seed)
    h, w = 512, 256
    ridges = fractal((h, w), (3, 24), 4, rng)  # stretched: long vertical furrows
    detail = fractal((h, w), (48, 32), 3, rng)
    furrow = np.clip(0.5 + 0.3 * ridges + 0.2 * detail, 0, 1)
    furrow = np.where(ridges < -0.7, furrow * 0.45, furrow)  # deep dark cracks
    ramps = {"": ((22, 34, 52), (120, 150, 175)), "light": ((60, 80, 100), (175, 195, 210)),
             "dark": ((12, 18, 28), (80, 100, 120))}
    img = _colour(furrow, *ramps.get(tone, ramps[""]))
    for _ in range(int(rng.integers(8, 14))):  # knots, lichen and moss patches
        cx, cy = int(rng.integers(0, w)), int(rng.integers(0, h))
        rx, ry = int(rng.integers(5, 14)), int(rng.integers(8, 22))
        col = ((20, 30, 40), (40, 110, 70), (150, 175, 170))[int(rng.integers(0, 3))]
        cv2.ellipse(img, (cx, cy), (rx, ry), 0, 0, 360, col, -1, cv2.LINE_AA)
    return img


def canopy(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = fractal((256, 256), (8, 8), 4, rng, gain=0.7)
    return _colour(0.5 + 0.3 * n, (15, 45, 20), (60, 160, 90))


def grass(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    big = fractal((512, 512), (4, 4), 2, rng)
    fine = fractal((512, 512), (96, 96), 2, rng)
    img = _colour(0.5 + 0.16 * big + 0.22 * fine, (25, 80, 45), (70, 165, 120))
    return img


def asphalt(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    big = fractal((512, 512), (4, 4), 2, rng)
    fine = cv2.GaussianBlur(rng.standard_normal((512, 512)).astype(np.float32), (0, 0), 0.8)
    g = np.clip(0.45 + 0.08 * big + 0.10 * fine / (fine.std() + 1e-6), 0, 1)
    return _colour(g, (60, 60, 62), (150, 150, 155))


PAINTS = {"red": (40, 40, 170), "blue": (150, 70, 30), "white": (215, 215, 215),
          "grey": (125, 120, 118), "green": (60, 110, 40), "black": (35, 35, 35),
          "yellow": (40, 180, 210)}


def paint(seed: int, colour: str) -> np.ndarray:
    """Car body side: paint with a sheen, door seams and handles, a chrome strip, dark wheel
    arches, a dirty sill and lights at the ends (the details a camera picks corners on)."""
    rng = np.random.default_rng(seed)
    h, w = 128, 512
    base = np.asarray(PAINTS.get(colour, PAINTS["red"]), np.float32)
    sheen = 0.8 + 0.4 * np.linspace(1, 0, h, dtype=np.float32)[:, None] ** 2
    n = 0.06 * fractal((h, w), (4, 16), 2, rng)
    img = np.clip(base[None, None, :] * (sheen + n)[..., None], 0, 255).astype(np.uint8)
    dark = tuple(int(v * 0.3) for v in base)
    light = tuple(int(min(255, v * 1.6 + 60)) for v in base)
    cv2.rectangle(img, (0, 50), (w, 56), (205, 205, 210), -1)  # chrome strip
    for fx in (0.30, 0.52, 0.74):  # door seams
        x = int(fx * w + rng.integers(-6, 7))
        cv2.line(img, (x, 4), (x, h - 22), dark, 3, cv2.LINE_AA)
        cv2.line(img, (x + 3, 4), (x + 3, h - 22), light, 1, cv2.LINE_AA)
    for fx in (0.40, 0.63):  # handles
        x = int(fx * w)
        cv2.rectangle(img, (x, 30), (x + 26, 40), (40, 40, 40), -1)
        cv2.rectangle(img, (x + 2, 31), (x + 24, 34), (210, 210, 210), -1)
    for fx in (0.17, 0.83):  # wheel arches
        cv2.ellipse(img, (int(fx * w), h + 8), (52, 62), 0, 180, 360, (18, 18, 18), -1,
                    cv2.LINE_AA)
    dirt = np.clip(fractal((h, w), (2, 32), 2, rng), 0, None)[..., None]
    ramp = np.linspace(0, 1, h, dtype=np.float32)[:, None, None] ** 4
    img = np.clip(img * (1 - 0.5 * ramp * (0.5 + 0.5 * dirt)), 0, 255).astype(np.uint8)
    # glossy paint mirrors the surroundings: a sharp-edged tree line and bright sky patches
    line = 0.45 + 0.25 * noise((1, w), (1, 40), rng)[0] + 0.12 * noise((1, w), (1, 160), rng)[0]
    rows = np.linspace(0, 1, h, dtype=np.float32)[:, None]
    sky_part = (rows < line[None, :] * 0.6) & (rows > 0.03)
    img = np.where(sky_part[..., None], np.clip(img.astype(np.float32) * 1.0 + 70, 0, 255),
                   img).astype(np.uint8)
    for _ in range(40):  # specks of reflected light and small stone chips
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h - 30))
        cv2.circle(img, (x, y), int(rng.integers(1, 3)), light, -1)
    cv2.rectangle(img, (0, 16), (26, 44), (60, 200, 235), -1)  # indicator and lights
    cv2.rectangle(img, (w - 26, 16), (w, 44), (40, 40, 210), -1)
    return img


def glass(seed: int) -> np.ndarray:
    """Cabin: windows reflecting sky and trees, between dark pillars."""
    rng = np.random.default_rng(seed)
    h, w = 128, 512
    t = np.linspace(0, 1, h, dtype=np.float32)[:, None]
    sky_refl = 0.75 - 0.45 * t + 0.12 * fractal((h, w), (2, 8), 3, rng)
    trees = fractal((h, w), (6, 48), 4, rng, gain=0.75) > 0.3  # dark reflected crowns
    g = np.where(trees & (t > 0.3), 0.15, sky_refl)
    img = _colour(g, (40, 35, 30), (235, 215, 195))
    for _ in range(14):  # reflected trunks and branches
        x = int(rng.integers(0, w))
        y0 = int(rng.integers(30, 80))
        cv2.line(img, (x, y0), (x + int(rng.integers(-6, 7)), h), (35, 35, 35), int(rng.integers(2, 5)))
        cv2.line(img, (x, y0 + 10), (x + int(rng.integers(-30, 31)), y0 - 10), (35, 35, 35), 2)
    for fx in (0.02, 0.34, 0.64, 0.97):  # pillars
        x = int(fx * w)
        cv2.rectangle(img, (x - 9, 0), (x + 9, h), (28, 28, 28), -1)
    cv2.rectangle(img, (0, 0), (w, 12), (28, 28, 28), -1)
    cv2.rectangle(img, (0, h - 8), (w, h), (28, 28, 28), -1)
    return img


def tyre(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = _colour(0.2 + 0.08 * fractal((64, 256), (4, 32), 2, rng), (10, 10, 10), (90, 90, 90))
    img[:, ::16] = (60, 60, 60)
    return img


def crate(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    g = fractal((256, 256), (2, 16), 3, rng)
    img = _colour(0.55 + 0.2 * g, (30, 70, 110), (110, 170, 210))
    for y in range(0, 256, 64):
        cv2.line(img, (0, y), (255, y), (20, 40, 60), 3)
    cv2.line(img, (0, 0), (255, 255), (20, 40, 60), 6)
    return img


def brick(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.full((256, 256, 3), (170, 175, 180), np.uint8)
    for row in range(8):
        off = 16 if row % 2 else 0
        for col in range(-1, 8):
            x0, y0 = col * 32 + off + 2, row * 32 + 2
            c = np.array((40, 60, 140)) * rng.uniform(0.7, 1.2)
            cv2.rectangle(img, (x0, y0), (x0 + 28, y0 + 28), tuple(int(v) for v in c), -1)
    return img


def sky(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    h, w = 256, 1024
    t = np.linspace(0, 1, h, dtype=np.float32)[:, None]
    base = np.asarray((235, 200, 160), np.float32) * (1 - t) + np.asarray((250, 235, 215), np.float32) * t
    clouds = np.clip(fractal((h, w), (3, 12), 4, rng) - 0.4, 0, None)[..., None]
    img = base[:, None, :] * (1 - 0.5 * np.minimum(clouds, 1)) + 255 * 0.5 * np.minimum(clouds, 1)
    return np.clip(np.broadcast_to(img, (h, w, 3)), 0, 255).astype(np.uint8)


def backdrop(seed: int) -> np.ndarray:
    """A panorama strip: sky above a tree line with trunks (wraps around horizontally)."""
    rng = np.random.default_rng(seed)
    h, w = 512, 2048
    img = sky(seed)
    img = cv2.resize(img, (w, h), interpolation=cv2.INTER_LINEAR)
    top = 0.45 + 0.12 * noise((1, w), (1, 24), rng)[0] + 0.08 * noise((1, w), (1, 96), rng)[0]
    rows = np.arange(h, dtype=np.float32)[:, None] / h
    leaf = fractal((h, w), (16, 64), 3, rng, gain=0.7)
    foliage = _colour(0.45 + 0.25 * leaf, (20, 55, 25), (70, 150, 95))
    inside = rows >= top[None, :]
    img = np.where(inside[..., None], foliage, img)
    for _ in range(60):  # trunks under the crowns
        x = int(rng.integers(0, w))
        cv2.rectangle(img, (x, int(h * 0.75)), (x + int(rng.integers(3, 9)), h),
                      (30, 45, 60), -1)
    return img


def facade(seed: int, tone: str = "") -> np.ndarray:
    """A house front, one storey of 3 m tiled: rendered wall with a window per 2 m (frame, sill,
    dark glass reflecting the street), a downpipe, and grime running down."""
    rng = np.random.default_rng(seed)
    h, w = 512, 256  # 3 m x 2 m (stretched on the wall)
    wall = {"": (150, 180, 205), "grey": (150, 150, 150), "red": (60, 80, 150)}.get(
        tone, (150, 180, 205))
    g = fractal((h, w), (6, 4), 3, rng)
    img = np.clip(np.asarray(wall, np.float32)[None, None, :] * (1.0 + 0.07 * g[..., None]),
                  0, 255).astype(np.uint8)
    x0, x1, y0, y1 = 60, 196, 120, 387
    cv2.rectangle(img, (x0 - 8, y0 - 8), (x1 + 8, y1 + 8), (225, 225, 225), -1)  # frame
    t = np.linspace(0, 1, y1 - y0, dtype=np.float32)[:, None]
    refl = 0.55 - 0.35 * t + 0.15 * fractal((y1 - y0, x1 - x0), (4, 8), 2, rng)
    img[y0:y1, x0:x1] = _colour(refl, (40, 35, 30), (200, 185, 170))
    cv2.line(img, ((x0 + x1) // 2, y0), ((x0 + x1) // 2, y1), (225, 225, 225), 5)
    cv2.rectangle(img, (x0 - 14, y1 + 8), (x1 + 14, y1 + 18), (190, 190, 195), -1)  # sill
    grime = np.clip(fractal((h, w), (2, 24), 2, rng), 0, None)
    img = np.clip(img * (1 - 0.12 * grime[..., None]), 0, 255).astype(np.uint8)
    cv2.line(img, (8, 0), (8, h), (90, 95, 100), 6)  # downpipe
    return img


def hedge(seed: int) -> np.ndarray:
    """A clipped hedge: dense small leaves, darker in the gaps (low contrast at a distance)."""
    rng = np.random.default_rng(seed)
    n = fractal((256, 256), (24, 24), 3, rng, gain=0.6)
    return _colour(0.45 + 0.2 * n, (20, 55, 25), (55, 120, 65))


def plaster(seed: int) -> np.ndarray:
    """A plain white rendered wall: almost no texture."""
    rng = np.random.default_rng(seed)
    n = fractal((256, 256), (3, 3), 2, rng)
    return _colour(0.9 + 0.015 * n, (200, 200, 200), (245, 245, 245))


def metal(seed: int) -> np.ndarray:
    """A galvanised pole: grey with faint vertical streaks."""
    rng = np.random.default_rng(seed)
    n = fractal((256, 64), (2, 16), 2, rng)
    return _colour(0.55 + 0.1 * n, (90, 90, 95), (200, 200, 205))


def sign(seed: int) -> np.ndarray:
    """A road sign: a red ring on white (its face), grey on the back half."""
    img = np.full((128, 256, 3), (170, 170, 175), np.uint8)
    cv2.circle(img, (64, 64), 58, (30, 30, 200), -1, cv2.LINE_AA)
    cv2.circle(img, (64, 64), 42, (240, 240, 240), -1, cv2.LINE_AA)
    cv2.putText(img, str(30 + 10 * (seed % 4)), (34, 80), cv2.FONT_HERSHEY_SIMPLEX, 1.2,
                (20, 20, 20), 3, cv2.LINE_AA)
    return img


def clothes(seed: int) -> np.ndarray:
    """A person seen around: a coat above trousers, with folds, skin at the top."""
    rng = np.random.default_rng(seed)
    h, w = 256, 128
    coat = np.asarray(((120, 60, 30), (40, 40, 150), (50, 110, 60), (90, 90, 90))[seed % 4],
                      np.float32)
    folds = 1.0 + 0.15 * fractal((h, w), (6, 3), 2, rng)
    img = np.clip(coat[None, None, :] * folds[..., None], 0, 255).astype(np.uint8)
    img[int(0.55 * h):] = np.clip(np.asarray((60, 45, 40), np.float32) * folds[int(0.55 * h):, :,
                                  None], 0, 255).astype(np.uint8)
    img[: int(0.1 * h)] = (120, 150, 200)  # face and neck
    return img


def paving(seed: int) -> np.ndarray:
    """Pavement: grey concrete slabs of 0.5 m (the tile is 2 m) with dark joints."""
    rng = np.random.default_rng(seed)
    g = fractal((256, 256), (8, 8), 2, rng)
    img = _colour(0.6 + 0.06 * g, (110, 110, 112), (200, 200, 205))
    for k in range(0, 256, 64):
        cv2.line(img, (k, 0), (k, 255), (80, 80, 82), 2)
        cv2.line(img, (0, k), (255, k), (80, 80, 82), 2)
    return img


def solid(grey: int) -> np.ndarray:
    return np.full((8, 8, 3), grey, np.uint8)


_BUILDERS: dict[str, Callable[[int], np.ndarray]] = {
    "facade": lambda s: facade(s), "facade-grey": lambda s: facade(s, "grey"),
    "facade-red": lambda s: facade(s, "red"), "hedge": hedge, "plaster": plaster,
    "metal": metal, "sign": sign, "paving": paving, "clothes": clothes, "marking": lambda s: solid(235),
    "shadow": lambda s: solid(0),
    "bark": lambda s: bark(s), "bark-light": lambda s: bark(s, "light"),
    "bark-dark": lambda s: bark(s, "dark"), "canopy": canopy, "grass": grass, "asphalt": asphalt,
    "glass": glass, "tyre": tyre, "crate": crate, "brick": brick, "sky": sky, "backdrop": backdrop,
}
for _c in PAINTS:
    _BUILDERS[f"paint-{_c}"] = partial(lambda s, colour: paint(s, colour), colour=_c)

NAMES = tuple(_BUILDERS)


@lru_cache(maxsize=256)
def get(name: str, seed: int = 0) -> np.ndarray:
    """The texture ``name`` (``(H, W, 3) uint8`` BGR), varied by ``seed``; cached."""
    if name.lower().endswith((".png", ".jpg", ".jpeg")):
        try:
            img = cv2.imread(name, cv2.IMREAD_COLOR)
        except cv2.error:  # a header claiming a size OpenCV refuses to allocate
            img = None
        if img is None:
            raise ScenarioError(f"texture file {name} cannot be read")
        return img
    if name not in _BUILDERS:
        raise ScenarioError(f"unknown texture '{name}': choose one of {', '.join(NAMES)} "
                            "or give a .png file")
    img = _BUILDERS[name](seed)
    img.setflags(write=False)
    return img
