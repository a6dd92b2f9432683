"""The one configuration schema of looming.

Every parameter is a dataclass field with a type, a unit, a range and a one-line description in its
metadata. This module is the single source of defaults for the library, for TOML files
(``--config``) and for command-line overrides (``--set stage.key=value``); ``looming config show``
prints it. Unknown keys fail with the closest valid name.

The stages' tables are :class:`Config`'s fields here; each vehicle adapter's table is defined beside
its adapter and registered through :func:`add_sections`, so that a new adapter is one module and
this one imports nothing above it (the layers in ``pyproject.toml``).

Where the thesis fixes a value the description says so ("thesis 4.1"); where it does not, the
description says what was chosen and why.
"""

from __future__ import annotations

import dataclasses
import enum
import sys
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, get_type_hints

from looming.bounds import check_field, param, suggest
from looming.errors import ConfigError, read_user_text

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


#: the smallest working width ``image.width_px`` may ask for, px.
MIN_WORK_WIDTH_PX = 64


@dataclass
class ImageConfig:
    """The frames the pipeline works on (perception/pipeline.py)."""

    width_px: int = param(
        320, "frames are resized to this width, aspect kept, so sizes in px mean the same at "
        "every resolution (0 = as given)", unit="px", lo=0, hi=4096,
    )
    gain_max: float = param(
        4.0, "an under-exposed frame is brightened to a 99th percentile of 200 grey levels, by "
        "at most this (1 = off)", unit="x", lo=1.0, hi=16.0,
    )


@dataclass
class ForegroundConfig:
    """Background/foreground classification and contour filtering (thesis 4.1, Algorithm 1)."""

    enabled: bool = param(True, "classify foreground; off = features from the whole frame")
    method: str = param(
        "mog", "background model: mog (KaewTraKulPong-Bowden, thesis) or mog2 (Zivkovic)",
        choices=("mog", "mog2"),
    )
    learning_rate: float = param(0.1, "background learning rate alpha (thesis 4.1, Fig. 4.4)",
                                 lo=0.0, hi=1.0)
    history: int = param(200, "frames of history of the background model (OpenCV default)",
                         unit="frames", lo=1, hi=100000)
    mixtures: int = param(5, "Gaussians per pixel (OpenCV default for MOG)", lo=1, hi=10)
    noise_sigma: float = param(
        8.0, "MOG: initial standard deviation of a new Gaussian (OpenCV: 15; docs/pipeline.md)",
        unit="grey levels", lo=0.5, hi=100.0,
    )
    var_threshold: float = param(16.0, "MOG2: squared Mahalanobis distance to the background "
                                 "(OpenCV default)", lo=1.0, hi=1000.0)
    close_px: int = param(
        9, "close gaps in the raw mask with an ellipse of this side before the contour filter "
        "(thesis Alg. 1 fills gaps; 0 = off)", unit="px", lo=0, hi=101,
    )
    roi: list[float] = param(
        [0.0, 0.0, 1.0, 1.0],
        "region of interest [x, y, w, h] as fractions of the frame (thesis Alg. 1)",
        unit="fraction", lo=0.0, hi=1.0,
    )
    min_contour_area: float = param(
        0.01, "contours smaller than this fraction of the ROI area are dropped (thesis 4.1: 1%)",
        unit="fraction", lo=0.0, hi=1.0,
    )
    fill: bool = param(True, "fill the kept contours (thesis Alg. 1: fill gaps uniformly)")
    downscale: float = param(
        1.0, "run the background model on the frame shrunk by this factor (area average; "
        "speed; 1 = off, then model_width_px applies)", lo=1.0, hi=8.0,
    )
    model_sampling: str = param(
        "checkerboard", "pixels that feed the background model in wide frames; each lends its "
        "label to its unsampled neighbour (docs/performance.md)",
        choices=("all", "checkerboard", "rows", "columns", "grid"),
    )
    model_width_px: int = param(
        320, "frames at least twice this wide feed the background model per model_sampling "
        "(0 = always all pixels)", unit="px", lo=0, hi=100000,
    )


@dataclass
class FeaturesConfig:
    """Shi-Tomasi corners inside the foreground (thesis 4.2)."""

    max_corners: int = param(
        600, "corner budget per frame; the thesis's frame rate collapses above 1200 (Fig. 5.8)",
        unit="points", lo=1, hi=20000,
    )
    quality_level: float = param(0.1, "Shi-Tomasi quality level (thesis 4.2, Fig. 4.5)",
                                 lo=1e-4, hi=1.0)
    min_distance_px: float = param(5.0, "minimum distance between corners", unit="px",
                                   lo=0.0, hi=200.0)
    block_size: int = param(3, "window of the corner score (OpenCV default)", unit="px",
                            lo=2, hi=31)


@dataclass
class ClusteringConfig:
    """Neighbour-chain clustering (thesis 4.3, Algorithm 2)."""

    enabled: bool = param(True, "cluster and drop isolated points (thesis Alg. 2)")
    d_theta_px: float = param(
        30.0, "neighbours closer than this chain into one cluster (d_theta)",
        unit="px", lo=0.0, hi=1000.0,
    )
    n_theta: int = param(3, "keep chains with more than this many points (n_theta)",
                         unit="points", lo=0, hi=1000)


@dataclass
class TrackingConfig:
    """Pyramidal Lucas-Kanade tracking (thesis 4.2, Bouguet)."""

    max_level: int = param(3, "pyramid levels above the base (thesis Table 4.1: 3)",
                           lo=0, hi=8)
    window_px: int = param(21, "LK window side (OpenCV default)", unit="px", lo=3, hi=101)
    max_iterations: int = param(30, "LK iterations per level", lo=1, hi=200)
    epsilon: float = param(0.01, "LK convergence threshold", unit="px", lo=1e-6, hi=1.0)
    persist: bool = param(
        True, "keep tracking points after they leave the foreground mask (thesis 6); off = "
        "re-detect every frame",
    )
    gain_compensation: bool = param(
        True, "scale the previous frame to the current one's mean brightness before LK (exposure "
        "changes; docs/pipeline.md)",
    )
    fb_max_px: float = param(
        1.0, "forward-backward check: drop points that do not return within this distance",
        unit="px", lo=0.0, hi=100.0,
    )


@dataclass
class DepthConfig:
    """Depth segmentation by flow magnitude (thesis 4.4)."""

    enabled: bool = param(True, "class tracked points near (fast) or far (slow)")
    near_ratio: float = param(
        2.0, "near bin: flow at least this many times the frame's median flow",
        lo=1.0, hi=100.0,
    )
    reference_percentile: float = param(
        50.0, "the frame's reference (far) flow is this percentile of the tracked points' flow "
        "(50 = the median)", unit="%", lo=0.0, hi=100.0,
    )
    min_flow_px_s: float = param(
        20.0, "near bin: flow of at least this many px per second (ignores jitter)",
        unit="px/s", lo=0.0, hi=100000.0,
    )
    near_fraction: float = param(
        0.5, "an obstacle is near when this fraction of its points is in the near bin",
        unit="fraction", lo=0.0, hi=1.0,
    )


@dataclass
class ProximityConfig:
    """Multi-scale template matching for approaching obstacles (thesis 4.5, Algorithm 3)."""

    enabled: bool = param(True, "estimate expansion by multi-scale template matching")
    method: str = param(
        "fused", "expansion strategy: template (Alg. 3), tracks (point constellation) or fused "
        "(tracks, else template)", choices=("template", "tracks", "fused"),
    )
    min_track_pairs: int = param(6, "tracks: point pairs needed for a constellation scale",
                                 lo=1, hi=100000)
    min_pair_px: float = param(8.0, "tracks: ignore point pairs closer than this at the baseline",
                               unit="px", lo=1.0, hi=1000.0)
    min_inliers: float = param(
        0.0, "tracks: use a constellation scale only when this fraction of the points follow "
        "one similarity (0 = off; docs/eval.md)", unit="fraction", lo=0.0, hi=1.0,
    )
    inlier_tol_px: float = param(2.0, "tracks: a point follows the similarity when it lies "
                                 "within this distance of it (min_inliers)", unit="px",
                                 lo=0.1, hi=100.0)
    rotation: str = param("auto", "auto: growth the camera's rotation alone gives (from the "
                          "vehicle's attitude, when known) is divided out; off: as measured",
                          choices=("auto", "off"))
    scale_min: float = param(1.1, "smallest template scale (thesis Alg. 3)", lo=1.0, hi=4.0)
    scale_max: float = param(1.9, "largest template scale (thesis Alg. 3)", lo=1.0, hi=4.0)
    n_scales: int = param(9, "number of scales from scale_min to scale_max (thesis: 9)",
                          lo=1, hi=100)
    include_unit_scale: bool = param(
        True, "also try scale 1.0, so a static object is not always seen expanding by 1.1",
    )
    s_theta: float = param(1.1, "approaching when the best scale is at least this (s_theta)",
                           lo=1.0, hi=4.0)
    min_score: float = param(0.5, "ignore matches scoring below this (TM_CCOEFF_NORMED)",
                             lo=-1.0, hi=1.0)
    baseline_s: float = param(
        0.3, "compare against the frame this long ago; consecutive frames differ too little "
        "at 1 m/s (DESIGN.md)", unit="s", lo=0.0, hi=5.0,
    )
    template_margin: float = param(
        0.25, "template = obstacle box grown by this fraction on each side", unit="fraction",
        lo=0.0, hi=2.0,
    )
    min_template_px: int = param(24, "smallest template side", unit="px", lo=8, hi=1000)
    max_template_px: int = param(160, "templates are shrunk to at most this side (speed)",
                                 unit="px", lo=16, hi=4000)
    scale_search: str = param(
        "coarse", "score every scale (all), or every other one and then the best one's "
        "neighbours (coarse; docs/performance.md)", choices=("all", "coarse"),
    )
    crop_at_edges: bool = param(
        False, "score a scale whose baseline region runs off the frame on the part both frames "
        "show (docs/eval.md)")
    scale_check: str = param(
        "off", "template, when scale 1.0 falls off the frame: off = best larger scale, peak = no "
        "match if that beat none, unit = no match (docs/eval.md)",
        choices=("off", "peak", "unit"),
    )
    search_px: int = param(8, "search margin for the match at the template's scale",
                           unit="px", lo=0, hi=200)
    max_obstacles: int = param(6, "at most this many obstacles are matched per frame",
                               lo=1, hi=100)


@dataclass
class DecisionConfig:
    """Threat per sector, the command and its velocity (thesis 5.3)."""

    strategy: str = param(
        "sectors", "controller: sectors (thesis 5.3, sideways until the centre clears) or gaps "
        "(free columns, hover and turn; docs/simulator.md)", choices=("sectors", "gaps"),
    )
    hfov_deg: float = param(90.0, "horizontal field of view of the camera (gaps: column bearings)",
                            unit="deg", lo=10.0, hi=170.0)
    footprint_m: float = param(
        0.6, "gaps: the half-width the vehicle needs to pass, its radius and a margin", unit="m",
        lo=0.05, hi=10.0)
    pass_depth_m: float = param(
        2.0, "gaps: return to the course this far beyond where the avoided obstacle stood",
        unit="m", lo=0.0, hi=50.0)
    return_lateral_mps: float = param(0.4, "gaps: sideways speed back to the course", unit="m/s",
                                      lo=0.0, hi=20.0)
    settle_s: float = param(0.3, "gaps: the way ahead stays clear this long at the target offset "
                            "before going on", unit="s", lo=0.0, hi=10.0)
    max_detour_m: float = param(8.0, "gaps: stop and look around beyond this offset from the course",
                                unit="m", lo=0.5, hi=100.0)
    stop_hover_s: float = param(0.5, "gaps: hover this long when everything ahead is blocked, "
                                "then turn", unit="s", lo=0.0, hi=30.0)
    scan_yaw_rate_radps: float = param(0.5, "gaps: yaw rate while looking for a way", unit="rad/s",
                                       lo=0.05, hi=10.0)
    scan_max_deg: float = param(75.0, "gaps: turn at most this far from the course each way",
                                unit="deg", lo=5.0, hi=180.0)

    centre_width: float = param(
        0.4, "width of the centre sector as a fraction of the frame", unit="fraction",
        lo=0.05, hi=1.0,
    )
    group_px: float = param(
        24.0, "points are drawn as squares of this side and merged into obstacles (Fig. 4.9)",
        unit="px", lo=1.0, hi=500.0,
    )
    group_by_depth: bool = param(
        True, "group near and far points (the depth bins, thesis 4.4) into separate obstacles "
        "(docs/pipeline.md)")
    min_obstacle_points: int = param(4, "obstacles need at least this many points",
                                     unit="points", lo=1, hi=1000)
    ttc_threat_s: float = param(
        3.5, "an approaching obstacle with this time to contact or less is a full threat (clock: "
        "a contact this far away is risk 0.5; docs/pipeline.md)",
        unit="s", lo=0.1, hi=60.0,
    )
    flow_points_full: int = param(
        20, "a near obstacle with this many points is a full threat (flow cue)",
        unit="points", lo=1, hi=10000,
    )
    lost_full: float = param(
        2.0, "lost-track cue: a sector's threat is its fraction of points that fail to track "
        "over this (0 = off; docs/eval.md)", unit="fraction", lo=0.0, hi=4.0,
    )
    lost_min_points: int = param(
        8, "lost-track cue: a sector needs at least this many points from the previous frame",
        unit="points", lo=1, hi=10000,
    )
    on_threshold: float = param(0.5, "start avoiding when the centre threat reaches this",
                                lo=0.0, hi=1.0)
    confirm_frames: int = param(
        1, "start avoiding only when the centre threat reached on_threshold on this many of the "
        "last confirm_window frames (docs/eval.md)", unit="frames", lo=1, hi=100,
    )
    confirm_window: int = param(
        1, "frames over which confirm_frames are counted", unit="frames", lo=1, hi=100,
    )
    off_threshold: float = param(0.25, "hysteresis: stop avoiding below this", lo=0.0, hi=1.0)
    hold_s: float = param(
        3.0, "keep avoiding at least this long after the threat goes (the obstacle's edge must "
        "clear the drone)", unit="s", lo=0.0, hi=30.0,
    )
    side_memory_s: float = param(
        4.0, "after an avoidance, new ones keep its side this long: what it passed is beside the "
        "drone (0 = off)", unit="s", lo=0.0, hi=60.0,
    )
    trigger: str = param(
        "clock", "centre threat the controller uses: frame = this frame's (thesis); clock = the "
        "predicted contact's risk (needs the expansion cue)",
        choices=("frame", "clock"),
    )
    hold_on_view: bool = param(True, "clock: an avoidance also lasts while a group of points in "
                               "the centre is a threat by this frame's cues, on the course or not")
    clock_window_s: float = param(1.0, "clock: the predicted contact is the median of the "
                                  "predictions of this long", unit="s", lo=0.0, hi=10.0)
    ground_row: float = param(
        0.6, "obstacles whose top edge is below this fraction of the height are ground, no threat, "
        "nor are tracks lost there (thesis 5.3; 1 = off)", unit="fraction", lo=0.0, hi=1.0,
    )
    stop_threshold: float = param(0.9, "stop when every sector is at least this threatening",
                                  lo=0.0, hi=1.0)
    cruise_mps: float = param(1.0, "forward speed when the way is clear (thesis 5.3: ~1 m/s)",
                              unit="m/s", lo=0.0, hi=20.0)
    avoid_forward_mps: float = param(
        0.0, "forward speed while avoiding (thesis 5.3: sideways only; creeping forward meets "
        "wide obstacles)", unit="m/s", lo=0.0, hi=20.0,
    )
    avoid_lateral_mps: float = param(1.0, "sideways speed while avoiding", unit="m/s",
                                     lo=0.0, hi=20.0)
    max_speed_mps: float = param(2.0, "limit on the horizontal speed sent", unit="m/s",
                                 lo=0.0, hi=30.0)
    max_vz_mps: float = param(1.0, "limit on the vertical speed sent", unit="m/s", lo=0.0, hi=10.0)
    max_yaw_rate_radps: float = param(1.0, "limit on the yaw rate sent", unit="rad/s",
                                      lo=0.0, hi=10.0)


@dataclass
class CourseConfig:
    """The collision course: the FOE, on-course obstacles and the window ahead (perception/course.py)."""

    enabled: bool = param(True, "keep only obstacles on the collision course and measure the "
                          "window ahead (off = every obstacle counts, as in --config thesis)")
    window_fraction: float = param(0.25, "side of the window ahead, as a fraction of the frame's",
                                   unit="fraction", lo=0.05, hi=1.0)
    baseline_s: float = param(0.5, "the window ahead is matched against the frame this long ago",
                              unit="s", lo=0.05, hi=5.0)
    min_score: float = param(0.5, "the window ahead's match must score at least this "
                             "(TM_CCOEFF_NORMED)", lo=-1.0, hi=1.0)
    margin_deg: float = param(0.0, "an obstacle is on the course when its box grown by this "
                              "angle contains the FOE", unit="deg", lo=0.0, hi=45.0)
    hfov_deg: float = param(90.0, "the camera's horizontal field of view (turns margin_deg into "
                            "pixels)", unit="deg", lo=10.0, hi=170.0)
    footprint_m: float = param(0.0, "an approaching obstacle's box is also grown by this at its "
                               "depth (time to contact x decision.cruise_mps): the vehicle's width",
                               unit="m", lo=0.0, hi=10.0)
    foe: str = param("online", "where the FOE is: centre = the image centre; online = the median "
                     "of the travel directions measured over foe_window_s", choices=("centre", "online"))
    foe_window_s: float = param(10.0, "online FOE: the median of the directions measured over this long",
                                unit="s", lo=1.0, hi=600.0)
    ground_ratio: float = param(2.0, "the window ahead is ground when its lower half's time to "
                                "contact is this many times shorter than its upper half's (0 = off)",
                                unit="ratio", lo=0.0, hi=10.0)
    ground_clear_m: float = param(0.0, "the window's lower half is ground only when the surface "
                                  "its growth implies at decision.cruise_mps is this far below "
                                  "(0 = any)", unit="m", lo=0.0, hi=10.0)
    rotation: str = param("auto", "the window's rotation: auto = the attitude's shift when "
                          "frames carry one, else the points'; homography = its whole turn; "
                          "image = the points'", choices=("auto", "homography", "image"))


@dataclass
class SpaceConfig:
    """The free space ahead per column: expansion of image strips (perception/space.py)."""

    enabled: bool = param(False, "measure the expansion of vertical image strips and add them to "
                          "the obstacles (free space per column; docs/simulator.md)")
    columns: int = param(16, "strips across the frame", lo=2, hi=128)
    rows: int = param(2, "cells in each strip, each measured on its own", lo=1, hi=32)
    bottom: float = param(0.55, "the strips run from the frame's top to this fraction of its "
                          "height (the ground below expands too)", unit="fraction", lo=0.1, hi=1.0)
    baseline_s: float = param(0.5, "each strip is matched against the frame this long ago",
                              unit="s", lo=0.05, hi=5.0)
    min_score: float = param(0.6, "a strip's match must score at least this (TM_CCOEFF_NORMED)",
                             lo=-1.0, hi=1.0)
    rotation: str = param("auto", "the camera's rotation: auto = the attitude's whole turn "
                          "when frames carry one, else from the image; image = always from the "
                          "image", choices=("auto", "image"))


@dataclass
class RiskConfig:
    """The contact clock: a per-frame collision risk for evaluation (control/clock.py)."""

    window_s: float = param(
        1.0, "the predicted contact time is the median of the predictions of this long",
        unit="s", lo=0.0, hi=30.0,
    )
    memory_s: float = param(
        2.0, "forget the prediction after this long without an approach ahead on trackable "
        "texture (docs/eval.md)", unit="s", lo=0.0, hi=60.0,
    )
    min_points: int = param(
        8, "tracked points in the centre sector that count as trackable texture", unit="points",
        lo=1, hi=10000,
    )
    centre_fraction: float = param(
        0.5, "an obstacle predicts contact when at least this fraction of it lies in the "
        "centre sector", unit="fraction", lo=0.0, hi=1.0,
    )


@dataclass
class SafetyConfig:
    """Fail-safe rules for live vehicles (never fly blind)."""

    stale_after_s: float = param(0.3, "hover when the newest frame is older than this",
                                 unit="s", lo=0.01, hi=10.0)
    land_after_s: float = param(3.0, "land when a fault (stale, error, link) lasts this long",
                                unit="s", lo=0.0, hi=120.0)
    command_rate_hz: float = param(20.0, "rate at which set-points are re-sent to the vehicle",
                                   unit="Hz", lo=1.0, hi=200.0)


@dataclass(eq=False)
class Config:
    """The whole configuration, one table per stage; each vehicle adapter's table (``tello``,
    ``mavlink``, ...) is registered beside its adapter (:func:`add_sections`) and read the same way
    (``cfg.tello``)."""

    image: ImageConfig = field(default_factory=ImageConfig)
    foreground: ForegroundConfig = field(default_factory=ForegroundConfig)
    features: FeaturesConfig = field(default_factory=FeaturesConfig)
    clustering: ClusteringConfig = field(default_factory=ClusteringConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    depth: DepthConfig = field(default_factory=DepthConfig)
    proximity: ProximityConfig = field(default_factory=ProximityConfig)
    decision: DecisionConfig = field(default_factory=DecisionConfig)
    course: CourseConfig = field(default_factory=CourseConfig)
    space: SpaceConfig = field(default_factory=SpaceConfig)
    risk: RiskConfig = field(default_factory=RiskConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)

    def __post_init__(self) -> None:
        for name, cls in registered_sections().items():
            self.__dict__.setdefault(name, cls())

    def __getattr__(self, name: str) -> Any:
        """A registered table (``cfg.tello``): only called for one this object does not hold yet
        (its provider came later)."""
        if name.startswith("_"):  # copy, pickle and friends probing an object being made
            raise AttributeError(name)
        registered = registered_sections()
        if name not in registered:
            tables = [f.name for f in dataclasses.fields(self)] + list(registered)
            raise AttributeError(f"the configuration has no table '{name}'{suggest(name, tables)}")
        self.__dict__[name] = section = registered[name]()
        return section

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Config):
            return NotImplemented
        return _sections(self) == _sections(other)

    def __repr__(self) -> str:
        return f"Config({', '.join(f'{n}={s!r}' for n, s in _sections(self))})"

    def validate(self) -> Config:
        """Check every value against its schema; raise :class:`ConfigError` naming the key."""
        for section_name, section in _sections(self):
            hints = get_type_hints(type(section))
            for f in dataclasses.fields(section):
                _check_value(f"{section_name}.{f.name}", getattr(section, f.name),
                             hints[f.name], f)
        if 0 < self.image.width_px < MIN_WORK_WIDTH_PX:
            raise ConfigError(f"image.width_px must be 0 (the frames as given) or at least "
                              f"{MIN_WORK_WIDTH_PX}, got {self.image.width_px}")
        p = self.proximity
        if p.scale_max < p.scale_min:
            raise ConfigError("proximity.scale_max must be at least proximity.scale_min")
        d = self.decision
        if d.off_threshold > d.on_threshold:
            raise ConfigError("decision.off_threshold must not exceed decision.on_threshold")
        return self

    def copy(self) -> Config:
        return from_dict(to_dict(self))


# ---------------------------------------------------------------------------------------------
# tables registered from outside: each vehicle adapter's lives beside its adapter

#: a function returning ``(table name, section dataclass)`` pairs, in the order to list them.
SectionProvider = Callable[[], Iterable[tuple[str, type]]]

_providers: list[SectionProvider] = []
_registered: dict[str, type] | None = None
_loading = False
_lock = threading.RLock()


def add_sections(provider: SectionProvider) -> None:
    """Register more configuration tables: ``provider()`` returns ``(name, dataclass)`` pairs,
    the dataclasses' fields made with :func:`looming.bounds.param`. It is called once, when the
    tables are first needed (a :class:`Config` is made, a file is loaded), so registering imports
    nothing. ``looming/__init__.py`` registers the vehicle adapters'
    (:func:`looming.vehicles.registry.config_sections`); this module imports nothing above it.
    """
    global _registered
    _providers.append(provider)
    _registered = None


def registered_sections() -> dict[str, type]:
    """The registered tables, name -> section dataclass, in the order of their providers (after
    :class:`Config`'s own fields in :func:`to_toml`, :func:`describe` and :func:`keys`)."""
    global _registered, _loading
    registered = _registered
    if registered is not None:
        return registered
    with _lock:  # another thread waits for the first one's tables
        if _registered is not None:
            return _registered
        if _loading:  # this thread, from inside a provider
            raise RuntimeError("a configuration table's module made a Config while the tables "
                               "were loading: make it in a function instead")
        _loading = True
        try:
            found: dict[str, type] = {}
            own = {f.name for f in dataclasses.fields(Config)}
            for provider in _providers:
                for name, cls in provider():
                    if not dataclasses.is_dataclass(cls):
                        raise TypeError(f"schema error: the configuration table '{name}' is not "
                                        f"a dataclass: {cls!r}")
                    if name in own or found.get(name, cls) is not cls:
                        raise TypeError(f"schema error: two configuration tables are named "
                                        f"'{name}'")
                    found[name] = cls
            _registered = found
        finally:
            _loading = False
        return found


class Mode(str, enum.Enum):
    """The thesis's ablations (Tables 5.5-5.9) as switches on one pipeline."""

    PROPOSED = "proposed"
    NO_FOREGROUND = "no-foreground"
    FLOW_ONLY = "flow-only"
    TEMPLATE_ONLY = "template-only"

    @classmethod
    def parse(cls, name: str | Mode) -> Mode:
        if isinstance(name, Mode):
            return name
        try:
            return cls(name)
        except ValueError:
            valid = ", ".join(m.value for m in cls)
            raise ConfigError(f"unknown mode '{name}': choose one of {valid}") from None

    def apply(self, config: Config) -> Config:
        """A copy of ``config`` with this mode's stage switches set."""
        cfg = config.copy()
        if self is Mode.NO_FOREGROUND:
            cfg.foreground.enabled = False
        elif self is Mode.FLOW_ONLY:
            cfg.proximity.enabled = False
            # the collision course is told by expansion (the point an obstacle's image grows
            # about, the window ahead): without it, every obstacle counts, as in the thesis
            cfg.course.enabled = False
        elif self is Mode.TEMPLATE_ONLY:
            cfg.depth.enabled = False
        return cfg


# ---------------------------------------------------------------------------------------------
# dict / TOML conversion, overrides


def _sections(cfg: Config) -> list[tuple[str, Any]]:
    """``(name, section)`` of every table: :class:`Config`'s fields, then the registered ones."""
    return [(f.name, getattr(cfg, f.name)) for f in dataclasses.fields(cfg)] + [
        (name, getattr(cfg, name)) for name in registered_sections()]


def to_dict(cfg: Config) -> dict[str, dict[str, Any]]:
    return {name: dataclasses.asdict(section) for name, section in _sections(cfg)}


def keys() -> list[str]:
    """Every valid ``stage.key``."""
    cfg = Config()
    return [f"{name}.{f.name}" for name, s in _sections(cfg) for f in dataclasses.fields(s)]


_suggest = suggest


def _check_value(key: str, value: Any, typ: Any, f: dataclasses.Field[Any]) -> None:
    default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
    check_field(key, value, typ, f.metadata, default)


def _coerce(key: str, value: Any, typ: Any) -> Any:
    if typ is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if getattr(typ, "__origin__", None) is list and isinstance(value, list):
        return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    return value


def from_dict(data: dict[str, Any], base: Config | None = None) -> Config:
    """A validated config from nested ``{stage: {key: value}}``, on top of ``base``."""
    src = base if base is not None else Config()
    sections = {name: dataclasses.replace(s) for name, s in _sections(src)}
    own = {f.name for f in dataclasses.fields(Config)}
    cfg = Config(**{name: s for name, s in sections.items() if name in own})
    cfg.__dict__.update({name: s for name, s in sections.items() if name not in own})
    for name, values in data.items():
        if name not in sections:
            raise ConfigError(f"unknown configuration table '{name}'{_suggest(name, list(sections))}")
        if not isinstance(values, dict):
            raise ConfigError(f"'{name}' must be a table of keys, got {values!r}")
        section = sections[name]
        hints = get_type_hints(type(section))
        for key, value in values.items():
            if key not in hints:
                dotted = f"{name}.{key}"
                hint = _suggest(dotted, [f"{name}.{k}" for k in hints]) or _suggest(dotted, keys())
                raise ConfigError(f"unknown configuration key '{dotted}'{hint}")
            setattr(section, key, _coerce(f"{name}.{key}", value, hints[key]))
    return cfg.validate()


PRESETS_DIR = Path(__file__).parent / "presets"


def presets() -> list[str]:
    """Names of the built-in configurations (``--config NAME``)."""
    return sorted(p.stem for p in PRESETS_DIR.glob("*.toml"))


def load_toml(path: str | Path, base: Config | None = None) -> Config:
    """Load a TOML configuration file, or a built-in preset by name (``thesis``); errors name
    the file, and the line where TOML gives it."""
    p = Path(path)
    if not p.suffix and not p.exists() and (PRESETS_DIR / f"{p.name}.toml").exists():
        p = PRESETS_DIR / f"{p.name}.toml"
    text = read_user_text(p, "configuration file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{p} is not valid TOML: arrays or tables nested too deeply") from None
    try:
        return from_dict(data, base)
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from None


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``stage.key=value`` (value in TOML syntax; bare words are strings)."""
    if "=" not in text:
        raise ConfigError(f"--set expects stage.key=value, got '{text}'")
    dotted, raw = text.split("=", 1)
    dotted, raw = dotted.strip(), raw.strip()
    if dotted.count(".") != 1:
        raise ConfigError(
            f"--set expects stage.key=value, got '{text}'{_suggest(dotted, keys())}"
        )
    stage, key = dotted.split(".")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    except RecursionError:
        raise ConfigError(f"--set {dotted}: the value is nested too deeply") from None
    return stage, key, value


def apply_overrides(cfg: Config, overrides: list[str]) -> Config:
    """``cfg`` with each ``stage.key=value`` applied, validated."""
    data: dict[str, dict[str, Any]] = {}
    for text in overrides:
        stage, key, value = parse_override(text)
        data.setdefault(stage, {})[key] = value
    return from_dict(data, cfg) if data else cfg


def build(config_path: str | Path | None = None, overrides: list[str] | None = None) -> Config:
    """Defaults, then the TOML file, then the overrides."""
    cfg = load_toml(config_path) if config_path else Config()
    return apply_overrides(cfg, overrides or [])


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)


def to_toml(cfg: Config, comments: bool = True) -> str:
    """The configuration as TOML, each key with its description, unit and range as a comment."""
    lines: list[str] = []
    for name, section in _sections(cfg):
        if lines:
            lines.append("")
        if comments and section.__doc__:
            lines.append(f"# {section.__doc__.strip().splitlines()[0]}")
        lines.append(f"[{name}]")
        for f in dataclasses.fields(section):
            line = f"{f.name} = {_toml_value(getattr(section, f.name))}"
            if comments:
                m = f.metadata
                extra = []
                if m.get("unit"):
                    extra.append(m["unit"])
                if m.get("choices"):
                    extra.append("|".join(m["choices"]))
                elif m.get("lo") is not None:
                    extra.append(f"[{m['lo']:g}, {m['hi']:g}]")
                suffix = f" ({', '.join(extra)})" if extra else ""
                line = f"{line:<40} # {m.get('doc', '')}{suffix}"
            lines.append(line)
    return "\n".join(lines) + "\n"


def describe() -> list[tuple[str, Any, str, str, str]]:
    """``(key, default, unit, range, description)`` for every parameter (docs and --help)."""
    rows = []
    for name, section in _sections(Config()):
        for f in dataclasses.fields(section):
            m = f.metadata
            rng = "|".join(m["choices"]) if m.get("choices") else (
                f"[{m['lo']:g}, {m['hi']:g}]" if m.get("lo") is not None else ""
            )
            rows.append((f"{name}.{f.name}", getattr(section, f.name), m.get("unit", ""), rng,
                         m.get("doc", "")))
    return rows
