"""Tracker.prepare, the image-only part of tracking that the pipeline runs a few frames ahead on another thread:
tracking with every frame prepared ahead gives the same trajectory, bit for bit, as preparing each in turn."""

from __future__ import annotations

import numpy as np

from dy3dgs.registry import build
from dy3dgs.tracking.tracker import Tracker
from dy3dgs.types import Frame


def _tracker(scene):
    return Tracker(scene.intrinsics, build("flow", "dis"), build("depth", "map"), build("mask", "fused"),
                   build("pose", "single_pass"), keyframe_every=10)


def test_frames_prepared_ahead_track_exactly_as_frames_prepared_in_turn(box_room):
    frames = [Frame(f.index, f.timestamp, f.rgb, None) for f, _, _ in box_room.frames(30)]
    in_turn = _tracker(box_room)
    poses_in_turn = [in_turn.track(frame).T_wc for frame in frames]
    ahead = _tracker(box_room)
    prepared = [ahead.prepare(frame) for frame in frames]  # all of them before any is tracked
    assert prepared[0].flow is None and prepared[1].previous_index == frames[0].index
    poses_ahead = [ahead.track(frame, ready) for frame, ready in zip(frames, prepared)]
    np.testing.assert_array_equal(np.stack(poses_in_turn), np.stack([r.T_wc for r in poses_ahead]))
    assert poses_ahead[5].timings_ms["flow"] == prepared[5].flow_ms > 0


def test_a_frame_prepared_against_another_predecessor_has_its_flow_measured_again(box_room):
    frames = [Frame(f.index, f.timestamp, f.rgb, None) for f, _, _ in box_room.frames(3)]
    tracker = _tracker(box_room)
    tracker.track(frames[0])
    stale = _tracker(box_room).prepare(frames[2])  # no predecessor in that tracker: no flow
    reference = _tracker(box_room)
    reference.track(frames[0])
    np.testing.assert_array_equal(tracker.track(frames[2], stale).T_wc, reference.track(frames[2]).T_wc)
