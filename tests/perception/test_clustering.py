import numpy as np
import pytest

from looming.config import ClusteringConfig
from looming.perception.clustering import Clustering, neighbour_chains


def _pts(*xy):
    return np.array(xy, np.float32).reshape(-1, 2)


def test_two_dense_groups_kept_and_isolated_points_dropped():
    group_a = [(10 + i, 10 + i) for i in range(5)]          # a chain along the diagonal
    group_b = [(200 + 2 * i, 150) for i in range(6)]        # a horizontal chain far away
    lonely = [(100, 40), (300, 5)]
    pts = _pts(*(group_a + lonely + group_b))
    chains = neighbour_chains(pts, d_theta=5.0, n_theta=3)
    members = sorted(sorted(map(tuple, pts[c].tolist())) for c in chains)
    assert members == [sorted(map(tuple, _pts(*group_a).tolist())),
                       sorted(map(tuple, _pts(*group_b).tolist()))]


@pytest.mark.parametrize("n_points,n_theta,kept", [(4, 3, True), (3, 3, False), (1, 0, True)],
                         ids=["more-than-n", "equal-n-dropped", "single-n0"])
def test_chain_must_have_more_than_n_theta_points(n_points, n_theta, kept):
    pts = _pts(*[(50 + i, 50) for i in range(n_points)])
    assert bool(neighbour_chains(pts, 2.0, n_theta)) is kept


def test_chain_breaks_at_gap_of_d_theta_in_sorted_order():
    # Sorted by distance to the origin; the gap between 3rd and 4th is exactly d_theta.
    pts = _pts((10, 0), (11, 0), (12, 0), (22, 0), (23, 0), (24, 0))
    chains = neighbour_chains(pts, d_theta=10.0, n_theta=2)
    assert [sorted(c.tolist()) for c in chains] == [[0, 1, 2], [3, 4, 5]]


def test_order_is_by_distance_to_top_left_origin_not_input_order():
    pts = _pts((30, 0), (10, 0), (20, 0), (11, 0), (21, 0), (31, 0))
    (chain,) = [c for c in neighbour_chains(pts, d_theta=15.0, n_theta=0)]
    assert pts[chain][:, 0].tolist() == [10, 11, 20, 21, 30, 31]


def test_points_at_same_radius_far_apart_do_not_chain():
    # (100, 0) and (0, 100) are both 100 px from the origin but 141 px apart.
    pts = _pts((100, 0), (0, 100), (70.7, 70.7))
    chains = neighbour_chains(pts, d_theta=20.0, n_theta=0)
    assert sorted(len(c) for c in chains) == [1, 1, 1]  # three chains of one point each


def test_stage_returns_cluster_means_and_handles_empty():
    stage = Clustering(ClusteringConfig(d_theta_px=5.0, n_theta=2))
    kept, clusters = stage.cluster(np.empty((0, 2), np.float32))
    assert kept.size == 0 and clusters == ()
    pts = _pts((0, 0), (1, 0), (2, 0), (3, 0))
    kept, clusters = stage.cluster(pts)
    assert len(clusters) == 1
    np.testing.assert_allclose(clusters[0].mean, [1.5, 0.0])
    assert sorted(kept.tolist()) == [0, 1, 2, 3]
