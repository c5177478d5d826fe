"""`tracking.ba_deferred_frames`: each keyframe's bundle adjustment runs on a worker thread and is applied a fixed
number of tracked frames later. Runs must repeat exactly (the frame it lands on does not depend on timing),
asking for the trajectory mid-run must not change the run, and the result must still refine the map."""

from __future__ import annotations

import numpy as np
import pytest

from dy3dgs.eval.ate import ate
from dy3dgs.registry import build
from dy3dgs.tracking.tracker import Tracker
from dy3dgs.types import Frame, Trajectory


def _monocular(scene, **cfg):
    return Tracker(scene.intrinsics, build("flow", "dis"), build("depth", "map"), build("mask", "fused"),
                   build("pose", "single_pass"), keyframe_every=5, **cfg)


@pytest.fixture(scope="module")
def frames(box_room):
    return box_room.frames(40)


def _run(scene, frames, ask_midway=False, **cfg):
    tracker = _monocular(scene, **cfg)
    for frame, _, _ in frames:
        tracker.track(Frame(frame.index, frame.timestamp, frame.rgb, None))
        if ask_midway:
            tracker.trajectory()
    return tracker


def test_deferred_runs_repeat_exactly_and_asking_midway_changes_nothing(box_room, frames):
    first = _run(box_room, frames, ba_deferred_frames=2).trajectory().poses
    again = _run(box_room, frames, ba_deferred_frames=2).trajectory().poses
    asked = _run(box_room, frames, ask_midway=True, ba_deferred_frames=2).trajectory().poses
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first, asked)


def test_a_deferred_adjustment_lands_on_its_frame(box_room, frames):
    tracker = _monocular(box_room, ba_deferred_frames=3)
    landed = []
    for frame, _, _ in frames:
        pending_before = tracker.map._pending
        before = tracker.map.kf_poses.copy()
        tracker.track(Frame(frame.index, frame.timestamp, frame.rgb, None))
        if pending_before is not None and tracker.map._pending is not pending_before:
            landed.append(len(tracker.map.frames) - 1 - (pending_before.due_frames - 3))
            assert any(not np.array_equal(before[k], tracker.map.kf_poses[k]) for k in before), \
                "an applied adjustment moved no keyframe"
    assert landed and set(landed) == {3}, landed  # always three tracked frames after its keyframe
    for pose in tracker.trajectory().poses:  # poses stay rigid through the deferred corrections
        np.testing.assert_allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3), atol=1e-9)


def test_deferred_adjustment_tracks_about_as_well_as_the_immediate_one(box_room, frames):
    gt = Trajectory(np.array([f.timestamp for f, _, _ in frames]), np.stack([T for _, _, T in frames]))
    errors = {d: ate(gt, _run(box_room, frames, ba_deferred_frames=d).trajectory(), align="sim3").rmse_m
              for d in (0, 3)}
    assert errors[3] < 2.0 * errors[0] + 0.005, errors
