"""A monocular start whose reference keyframe loses its tracks before two views can fix the map restarts from the
current frame (`init_restart_below`), instead of waiting forever on a dying set (measured: a fast camera on the
generated walking scene never initialised, every frame left at the first pose)."""

from __future__ import annotations

import numpy as np

from dy3dgs.geometry import invert, rotation_angle_deg
from dy3dgs.registry import build
from dy3dgs.tracking.tracker import Tracker
from dy3dgs.types import Frame

FRAMES = 25


def run(box_room, **cfg):
    tracker = Tracker(box_room.intrinsics, build("flow", "dis"), build("depth", "map"), build("mask", "fused"),
                      build("pose", "single_pass"), **cfg)
    for frame, _, _ in box_room.frames(FRAMES):
        tracker.track(Frame(frame.index, frame.timestamp, frame.rgb, None))
    return tracker, tracker.trajectory().poses  # with the frames re-posed at the start and refined by BA


def direction(T_a, T_b):
    t = (invert(T_a) @ T_b)[:3, 3]
    return t / np.linalg.norm(t)


def test_the_reference_restarts_when_its_tracks_fall_below_the_floor(box_room):
    """About 1,200 tracks are spawned and ~1,065 are left at frame 3: a floor of 1,100 restarts the reference
    there once; the map then starts from frame 3 (the old reference is no keyframe any more), every frame keeps a
    pose, and the motion after the start is the one the plain start estimates over the same frames."""
    # the thin-map rule off: it is on by default and, on this 25-frame start whose map stays under its 400 points,
    # it moves the two starts apart (translation direction from the start to the end: cosine to the truth 0.77 ->
    # 0.61 plain, 0.83 -> 0.77 restarted; session 23), which is the rule's weakness, not the restart's
    plain, plain_estimate = run(box_room, thin_map_below=0)
    assert plain.initialiser.restarts == 0 and plain.keyframe_indices[0] == 0
    tracker, estimate = run(box_room, init_restart_below=1100, thin_map_below=0)
    assert tracker.initialiser.restarts == 1
    first = tracker.keyframe_indices[0]
    assert first > 0 and 0 not in tracker.keyframe_indices
    assert len(estimate) == FRAMES
    assert float(direction(plain_estimate[first], plain_estimate[-1]) @ direction(estimate[first], estimate[-1])) > 0.95
    turned = [rotation_angle_deg((invert(e[first]) @ e[-1])[:3, :3]) for e in (plain_estimate, estimate)]
    assert abs(turned[1] - turned[0]) < 0.2 * turned[0]
