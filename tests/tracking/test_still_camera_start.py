"""A camera that only turns gives two views nothing to triangulate: the monocular map starts from unit-depth points
after `init_still_after` frames, and the rotation is then tracked (it needs no depth)."""

from __future__ import annotations

import numpy as np

from dy3dgs.geometry import invert, rotation_angle_deg, so3_exp
from dy3dgs.registry import build
from dy3dgs.tracking.initialisation import rotation_only_residual_px
from dy3dgs.tracking.tracker import Tracker
from dy3dgs.types import Frame
from tests.tracking.box_room_scene import BoxRoomScene

FRAMES = 45


def run_turning(**cfg):
    scene = BoxRoomScene(motion="turning", spheres=())
    tracker = Tracker(scene.intrinsics, build("flow", "dis"), build("depth", "map"), build("mask", "fused"),
                      build("pose", "single_pass"), **cfg)
    truth, estimate = [], []
    for frame, _, T_wc in scene.frames(FRAMES):
        estimate.append(tracker.track(Frame(frame.index, frame.timestamp, frame.rgb, None)).T_wc)
        truth.append(T_wc)
    return truth, estimate


def relative_rotation_errors_deg(truth, estimate):
    """Rotation error (deg) of each frame's pose relative to the first, estimate against truth."""
    return np.array([rotation_angle_deg((invert(truth[0]) @ t)[:3, :3].T @ (invert(estimate[0]) @ e)[:3, :3])
                     for t, e in zip(truth, estimate)])


def test_without_the_still_start_a_turning_camera_never_leaves_its_first_pose():
    truth, estimate = run_turning(init_still_after=0)
    assert all(np.allclose(e, estimate[0]) for e in estimate)
    turned = rotation_angle_deg((invert(truth[0]) @ truth[-1])[:3, :3])
    assert turned > 3.0  # so a constant estimate is wrong by degrees


def test_the_still_start_tracks_the_turn_after_init_still_after_frames():
    truth, estimate = run_turning(init_still_after=15)
    errors = relative_rotation_errors_deg(truth, estimate)
    assert not np.allclose(estimate[-1], estimate[0])
    assert errors[15:].max() < 0.5, errors.round(2)


def test_a_translating_camera_still_waits_for_the_two_view_start(box_room):
    """The handheld box-room camera translates from the first frame: the still start must not fire, so the
    trajectory is the one of a tracker without it."""
    runs = []
    for still_after, still_px in ((0, 1.5), (3, 1.5), (3, 100.0)):
        tracker = Tracker(box_room.intrinsics, build("flow", "dis"), build("depth", "map"), build("mask", "fused"),
                          build("pose", "single_pass"), init_still_after=still_after, init_still_px=still_px)
        runs.append([tracker.track(Frame(f.index, f.timestamp, f.rgb, None)).T_wc for f, _, _ in box_room.frames(25)])
    without, default, forced = (np.array(r) for r in runs)
    assert not np.allclose(without[-1], without[0])  # it initialised
    np.testing.assert_allclose(default, without)
    # the still test is what holds it back: with any motion counted as still, the start fires early and differs
    assert not np.allclose(forced, without)


def test_rotation_only_residual_is_zero_for_a_turn_and_the_parallax_for_a_translation():
    rng = np.random.default_rng(0)
    K = np.array([[270.0, 0, 160], [0, 270.0, 120], [0, 0, 1]])
    points = np.column_stack([rng.uniform(-2, 2, (400, 2)), rng.uniform(2, 6, 400)])

    def pixels(T_cw):
        cam = points @ T_cw[:3, :3].T + T_cw[:3, 3]
        return cam[:, :2] / cam[:, 2:] @ K[:2, :2].T + K[:2, 2]

    uv0 = pixels(np.eye(4))
    turn = np.eye(4)
    turn[:3, :3] = so3_exp(np.array([0.02, -0.05, 0.01]))
    uv_turn = pixels(turn)
    uv_turn[:120] += rng.normal(0, 8, (120, 2))  # 30 % movers must not bend the fit
    assert np.median(np.linalg.norm(uv_turn - uv0, axis=1)) > 10  # a big flow ...
    assert rotation_only_residual_px(uv0, uv_turn, K) < 0.05  # ... that a turn explains
    step = turn.copy()
    step[:3, 3] = [0.05, 0.0, 0.0]
    # 5 cm sideways at 2-6 m: parallax of several px that no rotation removes
    assert rotation_only_residual_px(uv0, pixels(step), K) > 0.5
