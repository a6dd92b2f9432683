"""Obstacle groups (thesis Fig. 4.9 squares), split by depth class when asked."""

import numpy as np

from looming.perception.grouping import group_points


def _trunk_and_tree_line():
    """A vertical line of points (a near trunk) touching a horizontal line (the far tree line)."""
    trunk = np.stack([np.full(10, 100.0), np.linspace(60, 200, 10)], axis=1)
    tree_line = np.stack([np.linspace(20, 180, 12), np.full(12, 60.0)], axis=1)
    pts = np.concatenate([trunk, tree_line]).astype(np.float32)
    near = np.r_[np.ones(10, bool), np.zeros(12, bool)]
    return pts, near


def test_touching_points_form_one_group_without_depth():
    pts, _ = _trunk_and_tree_line()
    groups = group_points(pts, (240, 320), side_px=20, min_points=4)
    assert len(groups) == 1 and len(groups[0]) == len(pts)


def test_near_and_far_points_never_share_a_group():
    pts, near = _trunk_and_tree_line()
    groups = group_points(pts, (240, 320), side_px=20, min_points=4, layers=near)
    assert len(groups) == 2
    assert sorted(map(len, groups)) == [10, 12]
    for g in groups:
        assert near[g].all() or not near[g].any()
    assert len(groups[0]) >= len(groups[1])  # largest first


def test_one_depth_class_groups_as_before():
    pts, _ = _trunk_and_tree_line()
    same = group_points(pts, (240, 320), 20, 4, layers=np.zeros(len(pts), bool))
    plain = group_points(pts, (240, 320), 20, 4)
    assert [g.tolist() for g in same] == [g.tolist() for g in plain]
