"""Monocular robustness: bundle adjustment holds the scale gauge, and two-view initialisation drops movers."""

from __future__ import annotations

import numpy as np
import pytest

import dy3dgs.tracking.local_map as local_map_module
from dy3dgs.geometry import invert
from dy3dgs.registry import build
from dy3dgs.tracking.tracker import Tracker
from dy3dgs.types import Frame


def make_monocular(scene, **cfg):
    return Tracker(scene.intrinsics, build("flow", "dis"), build("depth", "map"), build("mask", "fused"),
                   build("pose", "single_pass"), **cfg)


@pytest.fixture
def ba_calls(monkeypatch) -> list:
    """(sorted window keyframe ids, set of fixed ids) of every local bundle adjustment the tracker runs."""
    calls = []
    real = local_map_module.local_bundle_adjustment

    def spy(poses, observations, xyz, K, fixed, *args, **kwargs):
        calls.append((sorted(poses), set(fixed)))
        return real(poses, observations, xyz, K, fixed, *args, **kwargs)

    monkeypatch.setattr(local_map_module, "local_bundle_adjustment", spy)
    return calls


def test_by_default_monocular_bundle_adjustment_holds_the_two_oldest_keyframes(box_room, ba_calls):
    """One fixed keyframe leaves a monocular window's scale free; two fix it (window of 3 or more)."""
    tracker = make_monocular(box_room, keyframe_every=5, ba_birth_anchors=False)
    for frame, _, _ in box_room.frames(40):
        result = tracker.track(Frame(frame.index, frame.timestamp, frame.rgb, None))
        assert not result.depth_measured  # depth=map: the map must not take it for a measurement (L_d)
    windows = [(w, f) for w, f in ba_calls if len(w) >= 3]
    assert windows, "no bundle adjustment over three or more keyframes ran"
    for window, fixed in windows:
        assert fixed == set(window[:2])
    assert all(len(f) == 1 for w, f in ba_calls if len(w) == 2)


def test_a_monocular_window_can_hold_only_one_keyframe(box_room, ba_calls):
    tracker = make_monocular(box_room, keyframe_every=5, ba_fixed_monocular=1, ba_birth_anchors=False)
    for frame, _, _ in box_room.frames(30):
        tracker.track(Frame(frame.index, frame.timestamp, frame.rgb, None))
    assert ba_calls and all(fixed == {window[0]} for window, fixed in ba_calls)


def test_birth_anchors_add_the_older_keyframes_that_first_saw_the_points_as_fixed_views(box_room, ba_calls):
    """With a window of 2 keyframes, points first seen further back tie the window to those keyframes: they join
    the adjustment, held fixed, so the window's scale is not free to drift."""
    tracker = make_monocular(box_room, keyframe_every=5, ba_window=2)
    for frame, _, _ in box_room.frames(45):
        tracker.track(Frame(frame.index, frame.timestamp, frame.rgb, None))
    anchored = [(w, f) for w, f in ba_calls if len(w) > 2]
    assert anchored, "no bundle adjustment took in an older keyframe"
    for w, f in anchored:
        newest_two = set(sorted(w)[-2:])
        assert set(w) - newest_two <= f  # every keyframe older than the window is held fixed


def test_points_that_move_between_the_two_views_are_dropped(box_room):
    """A point consistent with both views but off its track in a frame in between is a mover: its track and
    point go; a static point survives."""
    tracker = make_monocular(box_room, init_motion_px=3.0)
    K = tracker.K
    ids = tracker.tracks.spawn(tracker.proc.height, tracker.proc.width, 40)[:2]
    static, mover = ids
    world = np.array([[0.2, 0.1, 2.0], [-0.3, 0.0, 2.5]])
    tracker.tracks.xyz[ids] = world
    T_mid = np.eye(4)
    T_mid[:3, 3] = [0.05, 0.0, 0.0]
    T_cw = invert(T_mid)
    cam = world @ T_cw[:3, :3].T + T_cw[:3, 3]
    uv = cam[:, :2] / cam[:, 2:] * [K[0, 0], K[1, 1]] + K[:2, 2]
    uv[1] += [6.0, 0.0]  # the mover is 6 px off where a static point would be
    tracker.initialiser.reject_moving_points(ids, [(ids.copy(), uv, T_mid)])
    assert static in tracker.tracks.ids and np.isfinite(tracker.tracks.xyz[static]).all()
    assert mover not in tracker.tracks.ids and np.isnan(tracker.tracks.xyz[mover]).all()


def test_init_motion_check_off_keeps_every_point(box_room):
    tracker = make_monocular(box_room, init_motion_px=0.0)
    ids = tracker.tracks.spawn(tracker.proc.height, tracker.proc.width, 40)[:1]
    tracker.tracks.xyz[ids] = [[0.0, 0.0, 2.0]]
    tracker.initialiser.reject_moving_points(ids, [(ids.copy(), np.array([[0.0, 0.0]]), np.eye(4))])
    assert ids[0] in tracker.tracks.ids
