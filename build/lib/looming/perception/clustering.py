"""Neighbour-chain clustering (thesis 4.3, Algorithm 2), vectorised.

As written in the thesis: sort the points by their distance to the origin (the top-left corner),
walk the sorted list, and chain consecutive points closer than ``d_theta``; a chain ends at the
first gap of ``d_theta`` or more and is kept when it has more than ``n_theta`` points. The thesis's
pseudo-code leaves the last point of each chain out (it only adds ``s_p[i]`` when ``s_p[i+1]`` is
close); here the chain includes it, since that point is as close to the chain as the others.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from looming.config import ClusteringConfig
from looming.perception.base import FrameState, Stage
from looming.perception.features import FeaturesResult
from looming.types import Cluster


def neighbour_chains(points: np.ndarray, d_theta: float, n_theta: int) -> list[np.ndarray]:
    """Algorithm 2 on ``points``.

    Args:
        points: ``(N, 2) float32`` positions, px.
        d_theta: chain distance threshold, px.
        n_theta: a chain is kept when it has more than this many points.

    Returns:
        One ``(K,) int64`` index array into ``points`` per kept chain, in sorted order.
    """
    n = points.shape[0]
    if n == 0:
        return []
    order = np.argsort(np.hypot(points[:, 0], points[:, 1]), kind="stable")
    sorted_pts = points[order]
    gaps = np.hypot(*np.diff(sorted_pts, axis=0).T) >= d_theta  # (N-1,) True where a chain ends
    chain_id = np.concatenate(([0], np.cumsum(gaps)))
    counts = np.bincount(chain_id)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    return [order[s : s + c] for s, c in zip(starts, counts, strict=True) if c > n_theta]


@dataclass(frozen=True)
class ClusteringResult:
    """The clustering stage's result.

    Attributes:
        clusters: the chains kept among the features stage's corners (none when off).
        points: ``(K, 2) float32`` the corners handed on to the next frame's tracking, px: the
            clusters' members, or with the stage off every corner.
        ids: ``(K,) int64`` their track ids.
    """

    clusters: tuple[Cluster, ...]
    points: np.ndarray
    ids: np.ndarray


class Clustering(Stage[ClusteringResult]):
    """Keeps the features stage's corners that chain into clusters (Algorithm 2); only those are
    tracked into the next frame.

    ``cluster(points)`` -> (kept point indices ``(K,) int64``, clusters).
    """

    name = "clustering"
    section = "clustering"

    def __init__(self, cfg: ClusteringConfig) -> None:
        self.cfg = cfg

    def process(self, frame: FrameState) -> ClusteringResult:
        feats = frame.get("features", FeaturesResult)
        kept, clusters = self.cluster(feats.points)
        frame.next_points, frame.next_ids = feats.points[kept], feats.ids[kept]
        return ClusteringResult(clusters, frame.next_points, frame.next_ids)

    def off(self, frame: FrameState) -> ClusteringResult:
        feats = frame.get("features", FeaturesResult)
        return ClusteringResult((), feats.points, feats.ids)

    def cluster(self, points: np.ndarray) -> tuple[np.ndarray, tuple[Cluster, ...]]:
        """Algorithm 2 on ``points`` (``(N, 2) float32``, px)."""
        chains = neighbour_chains(points, self.cfg.d_theta_px, self.cfg.n_theta)
        clusters = tuple(Cluster(points[idx], idx) for idx in chains)
        kept = np.concatenate(chains) if chains else np.empty(0, np.int64)
        return kept, clusters
