"""The ground-truth-free plane drift figure: 0 on a planar path, unchanged by Sim(3), not inflated by jitter,
raised by a tilt drift, and one-line errors on paths it cannot judge."""

from __future__ import annotations

import numpy as np
import pytest

from dy3dgs.eval.drift import DriftError, plane_drift, plane_fit, trajectory_plane_drift
from dy3dgs.geometry import so3_exp


def _floor_path(n: int = 600) -> np.ndarray:
    """(n, 3) centres of a robot driving 6 m forward while weaving and turning, camera 0.4 m above the floor."""
    s = np.linspace(0.0, 1.0, n)
    x = 6.0 * s
    y = 0.8 * np.sin(2 * np.pi * 1.5 * s)
    return np.stack([x, y, np.full(n, 0.4)], axis=1)


def test_planar_path_scores_zero_whatever_its_scale_rotation_and_offset():
    path = _floor_path()
    assert plane_drift(path) < 1e-12
    R = so3_exp(np.array([0.4, -1.1, 0.7]))
    moved = 0.013 * path @ R.T + np.array([5.0, -2.0, 30.0])  # a monocular estimate: any Sim(3) of the truth
    assert plane_drift(moved) < 1e-12
    centroid, normal, extents = plane_fit(moved)
    assert abs(abs(normal @ (R @ np.array([0.0, 0.0, 1.0]))) - 1.0) < 1e-9  # the floor's normal, rotated
    assert extents[0] == pytest.approx(0.013 * np.std(path[:, 0]), rel=0.05)


def test_plane_distance_over_main_axis_spread():
    rng = np.random.default_rng(0)
    path = _floor_path(4000)
    path[:, 2] += rng.choice([-0.03, 0.03], len(path))  # every centre exactly 3 cm off the plane
    spread = np.std(path[:, 0])  # the main axis is x (6 m against a 0.8 m weave)
    assert plane_drift(path) == pytest.approx(0.03 / spread, rel=0.02)


def test_jitter_barely_changes_the_extent_but_tilt_drift_raises_the_figure():
    rng = np.random.default_rng(1)
    path = _floor_path()
    jittered = path + rng.normal(0, 0.02, path.shape)  # 2 cm of frame-to-frame jitter in every direction
    assert plane_fit(jittered)[2][0] == pytest.approx(plane_fit(path)[2][0], rel=0.01)
    assert plane_drift(jittered) == pytest.approx(0.02 / plane_fit(path)[2][0], rel=0.15)
    # a tracker whose estimated pitch drifts: the path climbs away from the floor plane as a curve
    s = np.linspace(0.0, 1.0, len(path))
    drifted = path + np.stack([np.zeros_like(s), np.zeros_like(s), 1.5 * s**2], axis=1)
    small = path + np.stack([np.zeros_like(s), np.zeros_like(s), 0.3 * s**2], axis=1)
    assert plane_drift(drifted) > 3 * plane_drift(small) > 0.005


def test_noise_off_the_plane_raises_the_figure_in_proportion():
    rng = np.random.default_rng(2)
    path = _floor_path(3000)
    offsets = rng.standard_normal(len(path))
    low, high = path.copy(), path.copy()
    low[:, 2] += 0.01 * offsets
    high[:, 2] += 0.04 * offsets
    assert plane_drift(high) == pytest.approx(4 * plane_drift(low), rel=0.05)


def test_poses_give_the_centres_figure():
    path = _floor_path(50)
    poses = np.tile(np.eye(4), (50, 1, 1))
    poses[:, :3, 3] = path
    poses[:, 2, 3] += np.linspace(0, 0.2, 50) ** 2
    assert trajectory_plane_drift(poses) == pytest.approx(plane_drift(poses[:, :3, 3]))


@pytest.mark.parametrize("centres, message", [
    (np.zeros((2, 3)), "at least 3"),
    (np.ones((10, 3)), "do not move"),
    (np.zeros((10, 2)), "expected (N, 3)"),
    (np.full((5, 3), np.nan), "NaN"),
])
def test_paths_it_cannot_judge_fail_with_one_line(centres, message):
    with pytest.raises(DriftError, match=message.replace("(", r"\(").replace(")", r"\)")):
        plane_drift(centres)
