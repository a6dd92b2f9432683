"""docs/images/sim_worlds.jpg: the first view of every built-in world (run 0), three to a row.

    .venv/bin/python scripts/sim_worlds_sheet.py
"""

from __future__ import annotations

import cv2
import numpy as np

from looming.sim.experiments import WORLDS
from looming.sim.render import Renderer
from looming.sim.scenario import load, randomize

AT = {"crossing": (2.0, 4.4), "pulling-out": (2.0, 5.0)}  # x m, t s: the movers in view
tiles = []
for n in WORLDS:
    sc = load(n)
    s = randomize(sc, 0)
    x, t = AT.get(n, (1.5, 0.0))
    with Renderer(sc.camera, sc.scene, s.obstacles, s.texture_seed, s.light_azimuth_deg) as r:
        img = r.render(x, s.start[1], s.start[2], 0.0, t_s=t)
    img = cv2.resize(img, (320, 180), interpolation=cv2.INTER_AREA)
    cv2.rectangle(img, (0, 0), (130, 22), (0, 0, 0), -1)
    cv2.putText(img, n, (5, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    tiles.append(img)
rows = [np.hstack(tiles[i:i + 3]) for i in range(0, 9, 3)]
cv2.imwrite("docs/images/sim_worlds.jpg", np.vstack(rows), [cv2.IMWRITE_JPEG_QUALITY, 85])
