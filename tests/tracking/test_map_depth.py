"""depth=map: the tracker's own map, splatted points filled from an attached Gaussian-map render."""

from __future__ import annotations

import numpy as np

from dy3dgs.depth.base import DepthContext
from dy3dgs.depth.map_depth import checked_render_fill, fill_holes_push_pull
from dy3dgs.registry import build
from dy3dgs.tracking.point_tracks import TrackSet, render_point_depth
from dy3dgs.tracking.tracker import Tracker
from dy3dgs.types import Frame, Intrinsics

INTR = Intrinsics(fx=270.0, fy=270.0, cx=159.5, cy=119.5, width=320, height=240)


def test_map_depth_source_returns_the_context_render_or_none():
    source = build("depth", "map")
    frame = Frame(0, 0.0, np.zeros((240, 320, 3), np.uint8))
    assert source(frame, DepthContext(INTR)) is None
    calls = []

    def render(T_wc, intrinsics):
        calls.append(T_wc)
        return np.full((intrinsics.height, intrinsics.width), 2.0, np.float32)

    depth = source(frame, DepthContext(INTR, T_wc_guess=np.eye(4), map_depth=render))
    assert depth.shape == (240, 320) and depth.dtype == np.float32 and np.all(depth == 2.0) and len(calls) == 1


def test_point_splat_keeps_the_nearest_point():
    points = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 4.0], [1.0, 0.0, 3.0]])
    depth = render_point_depth(points, np.eye(4), INTR.K, 240, 320, splat_px=1)
    assert depth[120, 160] == np.float32(2.0) and depth[120, 161] == np.float32(2.0)
    assert abs(depth[120, 250] - 3.0) < 1e-5 and depth[0, 0] == 0


def _plane_tracker(depth_m: float, point_fill_levels: int = 0) -> Tracker:
    """A tracker whose map is a grid of points on the plane z = depth_m in front of the identity camera."""
    tracker = Tracker(INTR, build("flow", "dis"), build("depth", "map"), build("mask", "none"),
                      build("pose", "single_pass"), min_map_points=2, point_fill_levels=point_fill_levels,
                      render_fill_below=0.3)
    tracks: TrackSet = tracker.tracks
    ids = tracks.spawn(240, 320, 16)
    uv = tracks.positions[np.isin(tracks.ids, ids)]
    rays = np.column_stack([(uv[:, 0] - INTR.cx) / INTR.fx, (uv[:, 1] - INTR.cy) / INTR.fy, np.ones(len(uv))])
    tracks.xyz[ids] = rays * depth_m
    tracks.observe(0)
    return tracker


def test_tracker_map_depth_fills_sparse_points_from_a_render_that_agrees_up_to_scale():
    tracker = _plane_tracker(3.0)
    sparse = tracker._map_depth(np.eye(4), INTR)
    assert sparse is not None and 0 < (sparse > 0).mean() < 0.3
    # the Gaussian map at another scale (monocular maps drift in scale): brought to the points' scale
    tracker.attach_map(lambda T, intr: np.full((intr.height, intr.width), 5.0, np.float32))
    filled = tracker._map_depth(np.eye(4), INTR)
    assert (filled > 0).all() and np.allclose(filled, 3.0, rtol=1e-5)


def test_tracker_map_depth_ignores_a_render_that_disagrees_with_the_points():
    tracker = _plane_tracker(3.0)
    sparse = tracker._map_depth(np.eye(4), INTR)
    # a render whose depth varies +-30 % around the points (an unconverged map) is not trusted
    noisy = np.random.default_rng(0).uniform(0.7, 1.3, (240, 320)).astype(np.float32) * 3.0
    tracker.attach_map(lambda T, intr: noisy)
    assert np.array_equal(tracker._map_depth(np.eye(4), INTR), sparse)


def test_checked_render_fill_scale_and_refusals():
    points = np.zeros((60, 80), np.float32)
    points[::4, ::4] = 2.0
    render = np.full((60, 80), 4.0, np.float32)
    assert np.allclose(checked_render_fill(points, render, 0.05), 2.0)
    assert checked_render_fill(np.zeros_like(points), render, 0.05) is None  # nothing to check against
    render[::4, ::4] *= np.random.default_rng(0).uniform(0.7, 1.3, (15, 20)).astype(np.float32)  # +-30 %
    assert checked_render_fill(points, render, 0.05) is None
    assert checked_render_fill(points, render, 0.5) is not None  # ... unless that much is tolerated


def test_push_pull_fill_interpolates_between_points_and_stops_far_from_them():
    sparse = np.zeros((240, 320), np.float32)
    sparse[::8, :160:8] = 2.0  # a near wall on the left, a far one on the right
    sparse[::8, 160::8] = 4.0
    filled = fill_holes_push_pull(sparse, 4)
    assert (filled > 0).all()
    assert filled[101, 53] == np.float32(2.0) and filled[101, 301] == np.float32(4.0)
    assert np.array_equal(filled[sparse > 0], sparse[sparse > 0])  # known pixels untouched
    corner = np.zeros((240, 320), np.float32)
    corner[:40, :40] = 3.0
    reach = fill_holes_push_pull(corner, 4)
    assert np.allclose(reach[:40, 40:46], 3.0) and reach[100, 100] == 0  # a few px of reach, not the whole image
    assert np.array_equal(fill_holes_push_pull(corner, 0), corner)


def test_tracker_map_depth_is_dense_where_points_vouch_for_it():
    tracker = _plane_tracker(3.0, point_fill_levels=4)
    assert (tracker._map_depth(np.eye(4), INTR) > 0).mean() < 0.3  # the points alone
    dense = tracker._frame_depth(Frame(0, 0.0, np.zeros((240, 320, 3), np.uint8)), np.eye(4))
    assert (dense > 0).mean() > 0.95 and np.allclose(dense[dense > 0], 3.0, rtol=1e-4)
