"""The tracker loop end to end on the ray-cast box room (box_room_scene.BoxRoomScene): contract shapes, keyframes,
and that masking the moving sphere is what makes RGB-D tracking accurate."""

from __future__ import annotations

import numpy as np
import pytest

from dy3dgs.eval.ate import ate
from dy3dgs.registry import build
from dy3dgs.tracking.tracker import Tracker
from dy3dgs.types import Trajectory


def run_tracker(scene, frames, mask="fused", depth="sensor", pose="single_pass", **cfg):
    tracker = Tracker(scene.intrinsics, build("flow", "dis"), build("depth", depth), build("mask", mask),
                      build("pose", pose), **cfg)
    results = [tracker.track(frame) for frame, _, _ in frames]
    gt = Trajectory(np.array([f.timestamp for f, _, _ in frames]), np.stack([T for _, _, T in frames]))
    return tracker, results, gt


@pytest.fixture(scope="module")
def room_frames(box_room):
    return box_room.frames(40)


def test_track_results_follow_the_contract(box_room, room_frames):
    tracker, results, _ = run_tracker(box_room, room_frames, keyframe_every=10)
    h, w = room_frames[0][0].shape
    for r, (frame, _, _) in zip(results, room_frames):
        assert r.index == frame.index and r.timestamp == frame.timestamp
        assert r.T_wc.shape == (4, 4) and r.mask.shape == (h, w) and r.mask.dtype == bool
        assert r.depth is not None and r.depth.shape == (h, w) and r.depth_measured  # a sensor's depth
        assert set(r.timings_ms) >= {"flow", "mask", "pose", "network_update", "ba", "total"}
    assert tracker.keyframe_indices[:4] == [0, 10, 20, 30]
    assert len(tracker.trajectory()) == len(room_frames)
    assert set(tracker.keyframe_poses()) == set(tracker.keyframe_indices)


def test_masking_the_moving_sphere_beats_the_static_world_assumption(box_room, room_frames):
    _, _, gt = run_tracker(box_room, room_frames[:2])
    errors = {}
    for mask in ("none", "fused"):
        tracker, _, gt = run_tracker(box_room, room_frames, mask=mask)
        errors[mask] = ate(gt, tracker.trajectory(), "se3").rmse_m
    assert errors["fused"] < 0.5 * errors["none"]
    assert errors["fused"] < 0.05


def test_monocular_map_depth_initialises_and_never_crashes(box_room, room_frames):
    tracker, results, gt = run_tracker(box_room, [(f.__class__(f.index, f.timestamp, f.rgb, None), m, T)
                                                  for f, m, T in room_frames], depth="map")
    assert len(tracker.keyframe_indices) >= 3
    assert any(r.depth is not None for r in results)
    assert np.isfinite(tracker.trajectory().poses).all()


def test_the_bending_estimate_does_no_harm_on_a_global_shutter(box_room, room_frames):
    """The ray-cast room has no rolling shutter: the bending solve (tracking.rolling_shutter_estimate) runs on the
    tracked frames, finds at most small bendings, and tracks as well as without it."""
    errors = {}
    for estimate in ("never", "sensor"):  # the room's depth is a sensor's
        tracker, _, gt = run_tracker(box_room, room_frames, rolling_shutter_estimate=estimate)
        errors[estimate] = ate(gt, tracker.trajectory(), "se3").rmse_m
    assert tracker.bending_solves >= len(room_frames) // 2
    # the residuals are not white: about half the frames pass the significance test (22 of 39 when written), with
    # bendings of 0.3-1.1e-3 rad, mostly about the optical axis (results/rolling_shutter_notes.md); a hand's
    # shake over a 20 ms readout bends by 1-3e-3
    kept = [float(np.linalg.norm(b)) for b in tracker._recent_bending]
    assert not kept or np.median(kept) < 1.5e-3
    assert errors["sensor"] < 1.2 * errors["never"] + 0.002


def test_the_bending_estimate_is_checked_against_a_readout_time_and_its_modes():
    from dy3dgs.errors import ConfigError
    from dy3dgs.tracking.config import TrackerConfig

    for mode in ("always", "pose"):
        with pytest.raises(ConfigError, match="rolling_shutter_s"):
            TrackerConfig.from_options(rolling_shutter_estimate=mode, rolling_shutter_s=0.02)
    with pytest.raises(ConfigError, match="'sensor'"):
        TrackerConfig.from_options(rolling_shutter_estimate=True)
    with pytest.raises(ConfigError, match="rolling_shutter_prior_rad"):
        TrackerConfig.from_options(rolling_shutter_prior_rad=0.0)
    with pytest.raises(ConfigError, match="rolling_shutter_significance"):
        TrackerConfig.from_options(rolling_shutter_significance=-1.0)


def test_a_monocular_run_solves_the_bending_for_its_frames_only_by_default(box_room, room_frames):
    """The default `auto` is `pose` monocular: every frame's bending is solved, none reaches bundle adjustment."""
    frames = [(f.__class__(f.index, f.timestamp, f.rgb, None), m, T) for f, m, T in room_frames[:15]]
    tracker, _, _ = run_tracker(box_room, frames, depth="map")
    assert tracker._bending_mode == "pose" and tracker.bending_solves > 0 and not tracker.map._kf_bending
    tracker, _, _ = run_tracker(box_room, frames, depth="map", rolling_shutter_estimate="never")
    assert tracker.bending_solves == 0


def test_the_bending_can_correct_the_frames_pose_only(box_room, room_frames, monkeypatch):
    """tracking.rolling_shutter_estimate=pose: each frame's solved bending corrects its pose, but no keyframe hands
    one to bundle adjustment. (The room has a global shutter and its keyframes' bendings are not significant, so
    the solve is stubbed to always find one.)"""
    def always_bent(self, result, map_points, map_pixels):
        return result, np.array([1e-3, 0.0, 0.0])

    monkeypatch.setattr(Tracker, "_solve_bending", always_bent)
    frames = room_frames[:21]
    tracker, _, _ = run_tracker(box_room, frames, rolling_shutter_estimate="always")
    assert sorted(tracker.map._kf_bending) == [10, 20]
    tracker, _, _ = run_tracker(box_room, frames, rolling_shutter_estimate="pose")
    assert tracker.map._kf_bending == {}


def test_auto_resolves_the_bending_mode_by_depth_source(box_room):
    """tracking.rolling_shutter_estimate=auto: pose and bundle adjustment with a sensor's depth, the frame's pose only
    (with the stricter gate) on the tracker's own map depth; a number for the gate overrides both."""
    from dy3dgs.tracking.tracker import BENDING_SIGNIFICANCE, POSE_BENDING_SIGNIFICANCE

    def tracker(depth, **cfg):
        return Tracker(box_room.intrinsics, build("flow", "dis"), build("depth", depth), build("mask", "fused"),
                       build("pose", "single_pass"), rolling_shutter_estimate="auto", **cfg)

    sensor, monocular = tracker("sensor"), tracker("map")
    assert sensor._bending_mode == "always" and sensor._bending_significance == BENDING_SIGNIFICANCE
    assert monocular._bending_mode == "pose" and monocular._bending_significance == POSE_BENDING_SIGNIFICANCE
    assert tracker("map", rolling_shutter_significance=5.0)._bending_significance == 5.0
    assert tracker("sensor", rolling_shutter_s=0.02)._bending_mode == "never"  # a given readout takes its place

