"""The tracking front end: flow -> dynamic mask -> pose per frame; lost tracking and when to relocalise.

Per frame t (at the processing resolution, `process_width` x `process_height`):
1. flow F from frame t-1 to t; the point tracks are moved by it and re-measured against their keyframe
   (`local_map.LocalMap.refined_positions`);
2. an ego-motion guess (`ego_guess: ransac`): PnP-RANSAC on the map tracks outside the previous frame's dynamic
   regions, else an unmasked PnP-RANSAC on a coarse grid of the flow (robust while the moving part stays a
   minority), else the constant-velocity prior (`ego_guess: constant_velocity` uses only that);
3. `pose.rounds` rounds of: ego flow of the guess and depth of t-1 -> mask (threshold x `pose.threshold_scale`)
   -> masked pose solve on the static correspondences (single pass: one round);
4. the result is checked (solver failure, rotation or translation jump) - a failure is a lost frame: the pose
   falls back to the constant-velocity prediction, and after `reinit_after` consecutive losses the map is rebuilt
   (monocular: a new two-view initialisation, `initialisation.py`, scale carried over from the old map's depth);
5. every `keyframe_every` frames (or early when too few mapped tracks remain) the local map makes a keyframe:
   new points, bundle adjustment over the last `ba_window` keyframes, new tracks (`local_map.py`).
Without any depth (monocular start) the map is initialised from two views once the tracks have moved enough.
Ground truth is never read here.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable

import cv2
import numpy as np

from dy3dgs import kernels
from dy3dgs.depth.base import DepthContext, DepthSource
from dy3dgs.depth.map_depth import MapDepth, checked_render_fill, fill_holes_push_pull
from dy3dgs.depth.sensor import SensorDepth
from dy3dgs.flow.base import FlowEstimator
from dy3dgs.geometry import invert, rotation_angle_deg, so3_log
from dy3dgs.masks.base import MaskInputs, MaskStrategy
from dy3dgs.masks.colour_refine import refine_by_colour
from dy3dgs.masks.residuals import fast_ego_flow
from dy3dgs.tracking import normal_equations
from dy3dgs.tracking.config import TrackerConfig
from dy3dgs.tracking.initialisation import MonocularInitialiser
from dy3dgs.tracking.keyframes import KeyframePolicy
from dy3dgs.tracking.local_map import LocalMap
from dy3dgs.tracking.mask_carry import warp_map_forward, warp_mask_forward
from dy3dgs.tracking.pose_base import (PoseEstimator, PoseInputs, PoseResult, flow_correspondences, reprojection,
                                      refine_pose_tight, solve_pnp_robust, tightest_explanation)
from dy3dgs.tracking.rolling_shutter import correct_rolling_shutter, refine_pose_bending
from dy3dgs.types import Frame, Intrinsics, Trajectory

RenderDepthFn = Callable[[np.ndarray, Intrinsics], "np.ndarray | None"]


# correspondences the ego guess is re-fitted on (pose_base.refine_pose_tight): its 60 Gauss-Newton steps on all of
# them cost 15-20 % of the RGB-D tracking FPS (box tuning seed 10); on 300, no measurable cost and most of the gain
TIGHT_REFIT_POINTS = 300
# the rolling-shutter bending's three unknowns want many tracks spread over the rows
MIN_BENDING_POINTS = 60
# a bending is kept where it lowers the fit's cost by this many residual variances (chi-square, 3 dof: 0.1 % tail)
BENDING_SIGNIFICANCE = 16.0
# ... and by this many in `pose` mode, monocular: there the solve also finds bendings in the residual structure of a
# global-shutter frame, and they move its pose (tuning seeds: 16 lost 2-12 % with a global shutter, 64 is level there
# and gains more with a rolling shutter; results/rolling_shutter_notes.md)
POSE_BENDING_SIGNIFICANCE = 64.0
# frames over which the bending every keyframe shares is measured (`Tracker._solve_bending`)
BENDING_SHARED_FRAMES = 30


@dataclass
class TrackResult:
    """One tracked frame. T_wc: 4x4 estimate at tracking time (bundle adjustment may refine it later, see
    `Tracker.trajectory`); mask: HxW bool dynamic mask at the frame's resolution; depth: HxW float32 metres used
    for the frame at the frame's resolution, or None; timings_ms: flow, mask, pose, network_update, ba, total;
    unsafe: HxW bool pixels not safely static (the mask strategy's `pose_exclude`, a superset of `mask`; the mask
    itself when the strategy gives none), always set by the tracker - what the map must not be built from either.
    depth_measured: whether `depth` observes the frame (a sensor, a depth network) rather than being read back
    from the tracker's own map of triangulated points (`depth=map`). mask_estimated: False on the first frame,
    which has no flow yet: its `mask` and `unsafe` are then empty because nothing was estimated, not because
    nothing moves (the pipeline hands such a keyframe to the map with the next frame's mask)."""

    index: int
    timestamp: float
    T_wc: np.ndarray
    mask: np.ndarray
    depth: np.ndarray | None
    is_keyframe: bool
    lost: bool
    timings_ms: dict[str, float] = field(default_factory=dict)
    unsafe: np.ndarray | None = None
    depth_measured: bool = True
    mask_estimated: bool = True


@dataclass
class _Previous:
    index: int
    rgb: np.ndarray
    depth: np.ndarray | None
    T_wc: np.ndarray
    dynamic: np.ndarray | None = None  # dynamic mask in this frame's pixels (processing resolution)
    depth_from_map: bool = False  # depth is the map's reconstruction (static scene only), not an observation
    probability: np.ndarray | None = None  # the mask strategy's P(dynamic) carried into this frame's pixels
    unsafe: np.ndarray | None = None  # pixels tracking avoids (MaskResult.unsafe_for_pose carried); default: dynamic

    def __post_init__(self) -> None:
        if self.unsafe is None:
            self.unsafe = self.dynamic


class Tracker:
    """Monocular / RGB-D tracking front end (see the module docstring).

    The settings are a `TrackerConfig` (`config`), or its flat options as keyword arguments (the keys of
    conf/tracking/default.yaml, e.g. `keyframe_every=5`); see `dy3dgs.tracking.config` for each one."""

    def __init__(self, intrinsics: Intrinsics, flow: FlowEstimator, depth: DepthSource, mask: MaskStrategy,
                 pose: PoseEstimator, config: TrackerConfig | None = None, **options: Any) -> None:
        self.config = config if config is not None else TrackerConfig.from_options(**options)
        fe = self.fe = self.config.front_end
        self.intrinsics = intrinsics
        self.flow, self.depth, self.mask, self.pose = flow, depth, mask, pose
        self.policy = KeyframePolicy(self.config.local_map.keyframe_every, self.config.local_map.min_map_points)
        height = fe.process_height or max(16, int(round(fe.process_width * intrinsics.height / intrinsics.width)))
        self.proc = intrinsics.resized(fe.process_width, height)
        self.K = self.proc.K
        self._rng = np.random.default_rng(self.config.seed)
        self.map = LocalMap(self.config.local_map, self.config.track_refinement, self.proc, self._map_only,
                            self._rng, fe.rolling_shutter_s)
        self.initialiser = MonocularInitialiser(self.config.initialisation, self.map, fe.cell_px)
        self._render_depth: RenderDepthFn | None = None
        self._gray_now: np.ndarray | None = None  # the frame's grey image at the track refinement's resolution
        self._prev: _Previous | None = None
        self._velocity = np.eye(4)
        self._last_timestamp: float | None = None
        self._frame_dt = 0.0  # seconds since the previous frame
        self._steps: list[float] = []
        self._recent_bending: list[np.ndarray] = []  # the last frames' solved bendings (rad)
        self._step_rotations: list[float] = []  # the last steps' rotation angles (rad)
        self._consecutive_lost = 0
        self.lost_frames = 0
        self.last_failure = ""
        self.reinitialisations = 0
        # rolling_shutter_estimate: frames whose bending was solved, and those where it was significant and kept
        self.bending_solves = self.bending_frames = 0
        # the compiled loops, loaded (or compiled, once per machine) before the first timed frame
        kernels.warm_up()
        normal_equations.warm_up()
        if self._estimates_bending:
            # the step rotations (so3_log) go through scipy's Rotation, whose first call imports scipy.spatial
            # (~0.3 s): made here, it would land in the first tracked frame (~1 ms a frame over 300 frames)
            so3_log(np.eye(3))

    # ----- public API --------------------------------------------------------------------------------------
    @property
    def tracks(self):
        return self.map.tracks

    @property
    def keyframe_indices(self) -> list[int]:
        return self.map.keyframe_indices

    def attach_map(self, render_depth: RenderDepthFn) -> None:
        """Use the Gaussian map's rendered depth (T_wc, intrinsics -> HxW metres or None) to fill the map depth."""
        self._render_depth = render_depth

    def trajectory(self) -> Trajectory:
        """Every frame tracked so far, with the keyframe refinements of bundle adjustment applied."""
        return self.map.trajectory()

    def keyframe_poses(self) -> dict[int, np.ndarray]:
        """Keyframe index -> refined 4x4 T_wc."""
        return self.map.keyframe_poses()

    def track(self, frame: Frame) -> TrackResult:
        """Track one frame (frames must come in order) -> TrackResult."""
        t_start = time.perf_counter()
        timings = dict.fromkeys(("flow", "mask", "pose", "network_update", "ba"), 0.0)
        rgb, sensor_depth = self._downsize(frame)
        small = Frame(frame.index, frame.timestamp, rgb, sensor_depth)
        # the frame interval, over which the motion prior's rotation happened (the rolling-shutter correction)
        self._frame_dt = frame.timestamp - self._last_timestamp if self._last_timestamp is not None else 0.0
        self._last_timestamp = frame.timestamp
        refinement = self.config.track_refinement
        if refinement.enabled:
            self._gray_now = self._gray(frame.rgb if refinement.full_resolution else rgb)
        if self._prev is None:
            return self._first_frame(frame, small, t_start, timings)
        prev = self._prev
        t0 = time.perf_counter()
        flow = self.flow(prev.rgb, rgb)
        timings["flow"] = (time.perf_counter() - t0) * 1e3
        prev_depth_usable = self._usable_depth(prev.depth)
        if not prev_depth_usable and self.initialiser.active:
            # a monocular (re)initialisation is under way: the old map (and a Gaussian map seeded from it) has no
            # say until two views have fixed the new one, or every frame would restart the initialisation
            return self._initialising_frame(frame, small, flow, t_start, timings)
        if not prev_depth_usable:
            # no depth for frame t-1 (monocular start, or a sensor dropout): fall back to the map's points
            fallback = self._map_depth(prev.T_wc, self.proc)
            if self._usable_depth(fallback):
                self._prev = prev = _Previous(prev.index, prev.rgb, fallback, prev.T_wc, prev.dynamic, True,
                                              prev.probability, prev.unsafe)
            elif self._map_only or self.initialiser.active:
                return self._initialising_frame(frame, small, flow, t_start, timings)
            else:
                return self._blind_frame(frame, small, flow, t_start, timings)
        return self._tracking_frame(frame, small, flow, t_start, timings)

    # ----- frames ------------------------------------------------------------------------------------------
    @staticmethod
    def _usable_depth(depth: np.ndarray | None) -> bool:
        """Whether an HxW depth (metres, 0 = unknown) knows at least 50 pixels."""
        return depth is not None and np.count_nonzero(depth > 0) >= 50

    def _first_frame(self, frame: Frame, small: Frame, t_start: float, timings: dict) -> TrackResult:
        T_wc = np.eye(4)
        self.map.add_keyframe(frame.index, T_wc, self._gray_now)
        self.map.frames.append((frame.timestamp, frame.index, np.eye(4)))
        depth = self._frame_depth(small, T_wc)
        self.tracks.spawn(*small.rgb.shape[:2], self.fe.cell_px, self._gray(small.rgb))
        self.map.lift_tracks(depth, T_wc, self.tracks.ids)
        self.tracks.observe(frame.index)
        if depth is None:
            self.initialiser.start(frame.index)
        self._prev = _Previous(frame.index, small.rgb, depth, T_wc)
        h, w = frame.shape
        result = self._result(frame, T_wc, np.zeros((h, w), bool), depth, True, False, t_start, timings)
        result.mask_estimated = False
        return result

    def _blind_frame(self, frame: Frame, small: Frame, flow: np.ndarray, t_start: float,
                     timings: dict) -> TrackResult:
        """RGB-D without depth for frame t-1 nor a map to fall back on: a lost frame at the constant-velocity
        prediction; the map restarts here from this frame's depth (relocalisation)."""
        prev = self._prev
        self.lost_frames += 1
        self.last_failure = "no depth and no map"
        T_wc = prev.T_wc @ invert(self._velocity)
        depth = self._frame_depth(small, T_wc)
        dynamic = np.zeros(small.rgb.shape[:2], bool)
        depth = self._relocalise(frame, small, T_wc, None, depth, dynamic)
        self._prev = _Previous(frame.index, small.rgb, depth, T_wc, dynamic)
        h, w = frame.shape
        return self._result(frame, T_wc, np.zeros((h, w), bool), depth, True, True, t_start, timings)

    def _initialising_frame(self, frame: Frame, small: Frame, flow: np.ndarray, t_start: float,
                            timings: dict) -> TrackResult:
        """No depth yet: segment with the model-free residual, track, and try a two-view initialisation."""
        prev = self._prev
        if not self.initialiser.active:
            self.initialiser.start(prev.index)
        t0 = time.perf_counter()
        result = self.mask(MaskInputs(prev.rgb, small.rgb, flow, previous_mask=prev.dynamic,
                                      previous_probability=prev.probability))
        timings["mask"] = (time.perf_counter() - t0) * 1e3
        self.tracks.advance(flow, result.unsafe_for_pose,
                            self.map.refined_positions(self.tracks.predict(flow), self._gray_now))
        self.initialiser.record(frame.index)
        T_wc = prev.T_wc.copy()
        self.map.record_frame(frame.timestamp, T_wc)
        t0 = time.perf_counter()
        velocity = self.initialiser.try_two_view(frame.index, frame.timestamp, self._gray(small.rgb),
                                                 self._gray_now)
        timings["pose"] = (time.perf_counter() - t0) * 1e3
        timings["network_update"] = timings["mask"] + timings["pose"]
        is_kf = velocity is not None
        depth = None
        if is_kf:
            self._velocity = velocity
            T_wc = self.map.kf_poses[frame.index].copy()
            depth = self._frame_depth(small, T_wc)
        warped = self._carried_mask(result.mask, flow, small.rgb)
        self._prev = _Previous(frame.index, small.rgb, depth, T_wc, warped,
                               probability=self._carry_probability(result, flow),
                               unsafe=self._carry_unsafe(result, flow, warped))
        mask_full = self._upsample_mask(warped, frame)
        return self._result(frame, T_wc, mask_full, depth, is_kf, False, t_start, timings, self._prev.unsafe)

    def _tracking_frame(self, frame: Frame, small: Frame, flow: np.ndarray, t_start: float,
                        timings: dict) -> TrackResult:
        prev = self._prev
        prior = self._velocity.copy()
        # the forward-backward check guards what a keyframe will observe; off the keyframes it may be left out
        # (`track_refinement.backward_every_frame`), and is then made up before an early keyframe
        checked = self.config.track_refinement.backward_every_frame or self.policy.is_keyframe(
            frame.index, self.map.latest_keyframe)
        predicted = self.map.refined_positions(self.tracks.predict(flow), self._gray_now, backward=checked)
        mapped = self.tracks.has_point(self.tracks.ids)
        T_cw_prev = invert(prev.T_wc)
        cam0 = self.tracks.xyz[self.tracks.ids] @ T_cw_prev[:3, :3].T + T_cw_prev[:3, 3]
        inside = ((predicted[:, 0] >= 0) & (predicted[:, 0] <= self.proc.width - 1) & (predicted[:, 1] >= 0)
                  & (predicted[:, 1] <= self.proc.height - 1))
        usable = mapped & inside
        # frame t-1's unsafe pixels, grown: what the ego guess avoids, and (with this frame's) where new tracks
        # may not start at a keyframe
        prev_grown = None if prev.unsafe is None else self._dilate(prev.unsafe, self.fe.pose_mask_dilate_px)
        if prev_grown is not None:
            usable &= ~self.tracks.on_mask(prev_grown)
        frame_dt = self._frame_dt
        guess = self._ego_guess(flow, prev.depth, prior, prev_grown, cam0[usable],
                                self._global_shutter(predicted[usable], prior, frame_dt))
        depth1 = None
        if not self._map_only:
            depth1 = self._frame_depth(small, prev.T_wc @ invert(guess))
        t_rounds = time.perf_counter()
        result = None
        mask_result = None
        for r in range(max(1, self.pose.rounds)):
            t0 = time.perf_counter()
            ego, valid = fast_ego_flow(prev.depth, self.K, guess)
            mask_result = self.mask(MaskInputs(prev.rgb, small.rgb, flow, prev.depth, ego, valid,
                                               self.pose.threshold_scale(r), depth1, guess, self.K, prev.dynamic,
                                               depth0_from_map=self._map_only or prev.depth_from_map,
                                               previous_probability=prev.probability))
            t1 = time.perf_counter()
            grown = self._dilate(mask_result.unsafe_for_pose, self.fe.pose_mask_dilate_px)
            use = mapped & inside & ~self.tracks.on_mask(grown)
            if self.fe.use_map_tracks and use.sum() >= 6:
                map_points, map_pixels = cam0[use], self._global_shutter(predicted[use], guess, frame_dt)
            else:
                map_points = map_pixels = None
            result = self.pose(PoseInputs(flow, prev.depth, ~grown, self.K, prev.rgb, small.rgb, guess,
                                          map_points, map_pixels, constant_velocity=prior))
            t2 = time.perf_counter()
            timings["mask"] += (t1 - t0) * 1e3
            timings["pose"] += (t2 - t1) * 1e3
            if result.ok:
                guess = result.T_c1_c0
        bending = None
        if self._estimates_bending:
            t0 = time.perf_counter()
            result, bending = self._solve_bending(result, map_points, map_pixels)
            if self._bending_mode == "pose":
                bending = None  # the frame's pose keeps the correction; keyframes enter BA as if unbent
            timings["pose"] += (time.perf_counter() - t0) * 1e3
        timings["network_update"] = (time.perf_counter() - t_rounds) * 1e3
        lost = not self._plausible(result)
        reinitialisations_before = self.reinitialisations
        if lost:
            self.lost_frames += 1
            self._consecutive_lost += 1
            T_c1_c0 = prior
        else:
            self._consecutive_lost = 0
            T_c1_c0 = result.T_c1_c0
            self._velocity = T_c1_c0.copy()
            self._steps = (self._steps + [float(np.linalg.norm(T_c1_c0[:3, 3]))])[-20:]
            if self._estimates_bending:  # only the bending solve's prior reads them
                self._step_rotations = (self._step_rotations
                                        + [float(np.linalg.norm(so3_log(T_c1_c0[:3, :3])))])[-10:]
        T_wc = prev.T_wc @ invert(T_c1_c0)
        dynamic, unsafe = mask_result.mask, mask_result.unsafe_for_pose
        grown_unsafe = grown  # `unsafe` grown: the last round's dilation of the same mask
        self.tracks.advance(flow, unsafe, predicted)
        if not lost:
            self.map.drop_track_outliers(T_wc)
        if not lost and self._map_only:
            self.map.refill(T_wc, self._gray_now, grown_unsafe)
        anchor = self.map.latest_keyframe
        n_mapped = self.map.mapped_count()
        is_kf = False
        map_lost = self._map_only and n_mapped < self.config.local_map.min_map_points // 4
        if self._consecutive_lost >= self.config.initialisation.reinit_after or map_lost:
            depth = self._relocalise(frame, small, T_wc, prev.depth, depth1, unsafe)
            is_kf = True
        else:
            if self.policy.is_keyframe(frame.index, anchor, n_mapped) and not lost:
                t0 = time.perf_counter()
                # new tracks avoid this frame's and the previous frame's dynamic regions, grown: a mover the
                # mask lost for a frame must not seed the map (a dilation of a union is the union of the
                # dilations, so the two grown masks are reused)
                forbidden = grown_unsafe if prev_grown is None else (grown_unsafe | prev_grown)
                if not checked:
                    self.map.drop_slipped_tracks(self._gray_now)
                T_wc = self.map.keyframe_update(frame.index, frame.timestamp, T_wc, self._gray(small.rgb),
                                                self._gray_now, depth1, forbidden,
                                                self.fe.cell_px, bending=None if lost else bending)
                timings["ba"] = (time.perf_counter() - t0) * 1e3
                is_kf = True
            else:
                self.map.record_frame(frame.timestamp, T_wc, anchor)
            depth = depth1 if not self._map_only else self._frame_depth(small, T_wc)
        warped = self._carried_mask(dynamic, flow, small.rgb)
        # a lost frame's P(dynamic) was judged against a pose that failed, and a restarted map judges afresh:
        # neither is a prior worth carrying
        restarted = lost or self.reinitialisations > reinitialisations_before
        self._prev = _Previous(frame.index, small.rgb, depth, T_wc, warped,
                               probability=None if restarted else self._carry_probability(mask_result, flow),
                               unsafe=self._carry_unsafe(mask_result, flow, warped))
        mask_full = self._upsample_mask(warped, frame)
        return self._result(frame, T_wc, mask_full, depth, is_kf, lost, t_start, timings, self._prev.unsafe)

    # ----- the pose solve's pieces ---------------------------------------------------------------------------
    def _ego_guess(self, flow: np.ndarray, depth0: np.ndarray, prior: np.ndarray,
                   prev_grown: np.ndarray | None, map_points: np.ndarray, map_pixels: np.ndarray) -> np.ndarray:
        """The relative pose the masks judge motion against (see module docstring, step 2).

        First choice: PnP-RANSAC on the map tracks away from the previous frame's dynamic regions - their motion
        has accumulated since their keyframe, so a slow mover that slipped into the map stands out by several
        pixels where frame-to-frame it would hide in the noise. Else an unmasked PnP-RANSAC on the dense flow. Either
        way the RANSAC motion, the constant-velocity prior and a still camera compete on how tightly they explain
        the correspondences at a quarter of `ego_ransac_px` (`pose_base.tightest_explanation`).

        prev_grown: HxW bool, the previous frame's unsafe pixels already grown by `pose_mask_dilate_px` (the
        flow's correspondences avoid them), or None; map_points, map_pixels: (n, 3) camera-0 points and (n, 2)
        processing-pixel positions of the usable map tracks."""
        fe = self.fe
        if fe.ego_guess == "constant_velocity":
            return prior
        tight_px = 0.25 * fe.ego_ransac_px
        # The map tracks are LK-measured against their keyframe (~0.05 px on static points), the dense flow only
        # to ~0.6 px: where a mover shifts by a couple of pixels the flow's RANSAC settles on a compromise, the
        # map's does not. Monocular map points carry triangulation error, hence the looser threshold there; with
        # measured depth the first keyframe's tracks (spawned before any mask existed) serve too, RANSAC setting
        # its movers aside - the dense flow's guess put the first frames of RGB-D runs 3-5 cm off.
        min_keyframes = 2 if self._map_only else 1
        if fe.use_map_tracks and len(self.keyframe_indices) >= min_keyframes and len(map_points) >= 40:
            map_px = fe.ego_map_ransac_px if self._map_only else fe.ego_map_ransac_px_measured
            on_map = solve_pnp_robust(map_points, map_pixels, self.K, prior, map_px, 60, 30, 0.3, fe.ego_ransac_px)
            if on_map.ok:
                best = tightest_explanation((on_map.T_c1_c0, prior, np.eye(4)), map_points, map_pixels, self.K,
                                            tight_px)
                return self._tight_refit(best, map_points, map_pixels, tight_px)
        usable = np.ones(depth0.shape, bool)
        if prev_grown is not None:
            usable &= ~prev_grown
        points, pixels = flow_correspondences(flow, depth0, usable, self.K, 8, 500, self._rng)
        if len(points) < 30:
            return prior
        coarse = solve_pnp_robust(points, pixels, self.K, prior, fe.ego_ransac_px, 60, 30, 0.2, fe.ego_ransac_px)
        candidates = (coarse.T_c1_c0, prior, np.eye(4)) if coarse.ok else (prior, np.eye(4))
        best = tightest_explanation(candidates, points, pixels, self.K, tight_px)
        return self._tight_refit(best, points, pixels, tight_px)

    @property
    def _bending_mode(self) -> str:
        """How this run uses each frame's rolling-shutter bending (`tracking.rolling_shutter_estimate` resolved for
        its depth source): 'always' (the frame's pose and bundle adjustment), 'pose' (the frame's pose only) or
        'never'."""
        mode = self.fe.rolling_shutter_estimate
        if self.fe.rolling_shutter_s > 0 or mode == "never":
            return "never"
        sensor = isinstance(self.depth, SensorDepth)
        if mode == "sensor":
            return "always" if sensor else "never"
        if mode == "auto":  # a sensor pins the map's shape; monocular, a bending the keyframes share can bend it
            return "always" if sensor else "pose" if self._map_only else "never"
        return mode

    @property
    def _estimates_bending(self) -> bool:
        """Whether this run solves each frame's rolling-shutter bending."""
        return self._bending_mode != "never"

    @property
    def _bending_significance(self) -> float:
        """The fit's gain (residual variances) a bending needs to be kept (`tracking.rolling_shutter_significance`;
        null: BENDING_SIGNIFICANCE where keyframes hand it to bundle adjustment, POSE_BENDING_SIGNIFICANCE where it
        moves the frame's pose only)."""
        if self.fe.rolling_shutter_significance is not None:
            return float(self.fe.rolling_shutter_significance)
        return POSE_BENDING_SIGNIFICANCE if self._bending_mode == "pose" else BENDING_SIGNIFICANCE

    def _solve_bending(self, result: PoseResult | None, map_points: np.ndarray | None,
                       map_pixels: np.ndarray | None) -> tuple[PoseResult | None, np.ndarray | None]:
        """The pose re-solved with the frame's rolling-shutter bending as three more unknowns, on the map tracks the
        pose explains to the solver's map RANSAC threshold (`rolling_shutter.refine_pose_bending`) -> (result with
        that pose, (3,) bending rad for bundle adjustment), or (the result unchanged, None) where there is no map
        to solve on or the bending does not explain the tracks significantly better than none.

        The prior's width is the recent steps' median rotation: a readout shorter than the frame interval turns
        the camera by less than a step, and a still camera cannot bend (its tracks' small structured errors -
        a mover's edge, a poorly triangulated point - would otherwise pass for a bending)."""
        if result is None or not result.ok or map_points is None or len(map_points) < MIN_BENDING_POINTS:
            return result, None
        uv, Y = reprojection(result.T_c1_c0, map_points, self.K)
        gate_px = getattr(self.pose, "map_ransac_px", 2.0)
        explained = (np.linalg.norm(uv - map_pixels, axis=1) < gate_px) & (Y[:, 2] > 0)
        if explained.sum() < MIN_BENDING_POINTS:
            return result, None
        sigma = self.fe.rolling_shutter_prior_rad
        if self._step_rotations:
            sigma = max(sigma, float(np.median(self._step_rotations)))
        solve = refine_pose_bending(result.T_c1_c0, map_points[explained], map_pixels[explained], self.K,
                                    self.proc.height, getattr(self.pose, "huber_px", 1.0), sigma)
        self.bending_solves += 1
        if (not np.isfinite(solve.T_c1_c0).all() or not np.isfinite(solve.bending).all()
                or solve.significance < self._bending_significance):
            return result, None
        self.bending_frames += 1
        self._recent_bending = (self._recent_bending + [solve.bending])[-BENDING_SHARED_FRAMES:]
        # bundle adjustment gets the frame's departure from the recent frames' median bending: a bending shared by
        # every keyframe is one a bent map can take up as well (rolling-shutter structure from motion's degenerate
        # case, the rows all read the same way), and fed back through the keyframes it bent the walking scene's map
        # further frame after frame (tuning: the bending's median grew 3x over 300 frames)
        shared = np.median(np.array(self._recent_bending), axis=0) if len(self._recent_bending) >= 5 else 0.0
        return PoseResult(solve.T_c1_c0, result.inlier_ratio, result.ok, result.inliers), solve.bending - shared

    def _global_shutter(self, uv: np.ndarray, T_c1_c0: np.ndarray, frame_dt_s: float) -> np.ndarray:
        """(n, 2) tracked positions (processing px) -> where a global shutter would have seen them, given the
        camera's motion over the frame interval (`rolling_shutter.py`; unchanged when `rolling_shutter_s` is 0)."""
        if self.fe.rolling_shutter_s <= 0 or frame_dt_s <= 0:
            return uv
        return correct_rolling_shutter(uv, self.K, self.proc.height, T_c1_c0[:3, :3], self.fe.rolling_shutter_s,
                                       frame_dt_s)

    def _tight_refit(self, T: np.ndarray, points: np.ndarray, pixels: np.ndarray, tight_px: float) -> np.ndarray:
        """The guess re-fitted on what it explains to `tight_px` (`pose_base.refine_pose_tight`), on at most
        `TIGHT_REFIT_POINTS` of the correspondences (its 60 Gauss-Newton steps are the cost), when
        `ego_tight_refit` says so for this run: 'rgbd' (measured depth only), 'always' or 'never'."""
        mode = self.fe.ego_tight_refit
        if mode == "never" or (mode == "rgbd" and self._map_only):
            return T
        if len(points) > TIGHT_REFIT_POINTS:
            keep = self._rng.choice(len(points), TIGHT_REFIT_POINTS, replace=False)
            points, pixels = points[keep], pixels[keep]
        return refine_pose_tight(T, points, pixels, self.K, tight_px)

    def _plausible(self, result) -> bool:
        """Is this pose solve trustworthy? (solver success, no rotation or translation jump). The reason of a
        failure is kept in `last_failure` (for logs and tests)."""
        self.last_failure = ""
        if result is None or not result.ok:
            self.last_failure = f"solver failed ({result.inliers if result else 0} inliers)"
            return False
        angle = rotation_angle_deg(result.T_c1_c0[:3, :3])
        if angle > self.fe.max_rotation_deg:
            self.last_failure = f"rotation jump {angle:.1f} deg"
            return False
        step = float(np.linalg.norm(result.T_c1_c0[:3, 3]))
        if len(self._steps) >= 5:
            typical = float(np.median(self._steps))
            scale_hint = self.initialiser.init_scale if self._map_only else 1.0
            if step > self.fe.max_step_factor * max(typical, 0.005 * scale_hint):
                self.last_failure = f"translation jump {step:.4f} vs typical {typical:.4f}"
                return False
        return True

    def _relocalise(self, frame: Frame, small: Frame, T_wc: np.ndarray, last_depth: np.ndarray | None,
                    depth: np.ndarray | None, dynamic: np.ndarray) -> np.ndarray | None:
        """Tracking is lost for good: drop the map and restart it at this frame, posed by the constant-velocity
        prediction. With an independent depth the new keyframe's tracks are lifted at once; monocular, this frame
        becomes the reference of a new two-view initialisation whose scale matches the old map's median depth.
        -> the depth to use for this frame (None while monocular re-initialises)."""
        self.reinitialisations += 1
        if last_depth is not None and (last_depth > 0).any():
            self.initialiser.init_scale = float(np.median(last_depth[last_depth > 0]))
        self.map.restart()
        self.map.add_keyframe(frame.index, T_wc, self._gray_now)
        self.map.frames.append((frame.timestamp, frame.index, np.eye(4)))
        new_ids = self.tracks.spawn(*small.rgb.shape[:2], self.fe.cell_px, self._gray(small.rgb),
                                    forbidden=dynamic)
        self._consecutive_lost = 0
        self._steps = []
        self._step_rotations, self._recent_bending = [], []
        if self._map_only or depth is None:
            self.tracks.observe(frame.index)
            self.initialiser.start(frame.index)
            return None
        self.map.lift_tracks(depth, T_wc, new_ids)
        self.tracks.observe(frame.index)
        return depth

    # ----- depth -------------------------------------------------------------------------------------------
    @property
    def _map_only(self) -> bool:
        """True when depth comes from the tracker's own map (monocular): no independent depth of frame t."""
        return isinstance(self.depth, MapDepth)

    def _map_depth(self, T_wc: np.ndarray, intrinsics: Intrinsics) -> np.ndarray | None:
        """The tracker's own map seen from T_wc: splatted triangulated points; where they cover less than
        `render_fill_below` of the view and a Gaussian map is attached, its rendered depth fills the holes if it
        agrees with the points (a render costs far more than a splat, and an unconverged map's depth is off by
        tens of percent). None before the map has enough points. (`_frame_depth` fills the holes near points.)"""
        depth = self.map.point_depth(T_wc, intrinsics, self.fe.splat_px)
        coverage = np.count_nonzero(depth > 0) / depth.size if depth is not None else 0.0
        if self._render_depth is not None and depth is not None and coverage < self.fe.render_fill_below:
            render = self._render_depth(T_wc, intrinsics)
            if render is not None:
                render = np.where(np.isfinite(render), np.asarray(render, dtype=np.float32), 0).astype(np.float32)
                render = checked_render_fill(depth, render, self.fe.render_fill_tolerance)
                if render is not None:
                    depth = np.where(depth > 0, depth, render).astype(np.float32)
        return depth

    def _frame_depth(self, small: Frame, T_wc: np.ndarray) -> np.ndarray | None:
        context = DepthContext(intrinsics=self.proc, T_wc_guess=T_wc, map_depth=self._map_depth)
        depth = self.depth(small, context)
        if depth is None:
            return None
        depth = np.asarray(depth, dtype=np.float32)
        if depth.shape != small.rgb.shape[:2]:
            depth = cv2.resize(depth, (self.proc.width, self.proc.height), interpolation=cv2.INTER_NEAREST)
        depth = np.where(np.isfinite(depth), depth, 0).astype(np.float32)
        if self._map_only:
            # the map's own depth is sparse; a depth network aligns to the points themselves, not to this fill
            depth = fill_holes_push_pull(depth, self.fe.point_fill_levels)
        return depth

    # ----- images and masks ----------------------------------------------------------------------------------
    def _downsize(self, frame: Frame) -> tuple[np.ndarray, np.ndarray | None]:
        """The frame's HxWx3 rgb and HxW depth (or None) at the processing resolution. The depth only for a
        source that reads it (`DepthSource.requires_sensor`): a monocular run's frames may carry a depth no one
        reads (a generated scene's), and resizing it cost ~0.1-0.3 ms a frame."""
        size = (self.proc.width, self.proc.height)
        if (frame.rgb.shape[1], frame.rgb.shape[0]) == size:
            return frame.rgb, frame.depth
        rgb = cv2.resize(frame.rgb, size, interpolation=cv2.INTER_AREA)
        depth = None
        if frame.depth is not None and self.depth.requires_sensor:
            depth = cv2.resize(frame.depth, size, interpolation=cv2.INTER_NEAREST)
        return rgb, depth

    @staticmethod
    def _gray(rgb: np.ndarray) -> np.ndarray:
        return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)

    @staticmethod
    def _carry_probability(result, flow: np.ndarray) -> np.ndarray | None:
        """The strategy's P(dynamic) map (None when it gives none) carried along the flow into frame t."""
        if result is None or result.probability is None:
            return None
        return warp_map_forward(result.probability, flow)

    def _carried_mask(self, mask: np.ndarray, flow: np.ndarray, rgb1: np.ndarray) -> np.ndarray:
        """Frame t-1's HxW dynamic mask carried along the flow into frame t, its boundary then snapped to frame
        t's HxWx3 colours `rgb1` (`colour_refine.refine_by_colour`, when `mask_colour_band_px` > 0)."""
        warped = warp_mask_forward(mask, flow)
        return refine_by_colour(warped, rgb1, self.fe.mask_colour_band_px, self.fe.mask_colour_iterations)

    @staticmethod
    def _carry_unsafe(result, flow: np.ndarray, warped_mask: np.ndarray) -> np.ndarray:
        """The strategy's pose exclusion (with its mask, in case a strategy's is not a superset) carried along the
        flow into frame t, with the carried mask `warped_mask` (what its colour refinement added to the mask is
        no safer); the carried mask itself when the strategy gives none."""
        if result.pose_exclude is None:
            return warped_mask
        return warp_mask_forward(result.pose_exclude | result.mask, flow) | warped_mask

    @staticmethod
    def _dilate(mask: np.ndarray, px: int) -> np.ndarray:
        """HxW bool mask grown by a (2 px + 1)-wide disc; the mask itself when px <= 0 or it is empty."""
        if px <= 0 or not mask.any():
            return mask
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * px + 1, 2 * px + 1))
        # a bool array read as uint8 is 0/1 and dilating 0/1 gives 0/1: views instead of two converting copies
        return cv2.dilate(mask.astype(bool, copy=False).view(np.uint8), kernel).view(bool)

    def _upsample_mask(self, mask: np.ndarray, frame: Frame) -> np.ndarray:
        """HxW bool mask (processing resolution) -> the frame's resolution (nearest neighbour)."""
        h, w = frame.shape
        if mask.shape == (h, w):
            return mask
        # 0/1 stays 0/1 under nearest-neighbour resizing: views instead of two converting copies
        return cv2.resize(mask.astype(bool, copy=False).view(np.uint8), (w, h),
                          interpolation=cv2.INTER_NEAREST).view(bool)

    def _result(self, frame: Frame, T_wc: np.ndarray, mask: np.ndarray, depth: np.ndarray | None,
                is_kf: bool, lost: bool, t_start: float, timings: dict,
                unsafe: np.ndarray | None = None) -> TrackResult:
        h, w = frame.shape
        full_depth = None
        if depth is not None:
            if self.depth.requires_sensor and frame.depth is not None:
                full_depth = frame.depth
            elif depth.shape == (h, w):
                full_depth = depth
            else:
                full_depth = cv2.resize(depth, (w, h), interpolation=cv2.INTER_NEAREST)
        timings["total"] = (time.perf_counter() - t_start) * 1e3
        unsafe_full = mask if unsafe is None else self._upsample_mask(unsafe, frame)
        return TrackResult(frame.index, frame.timestamp, T_wc.copy(), mask, full_depth, is_kf, lost, timings,
                           unsafe_full, depth_measured=not self._map_only)
