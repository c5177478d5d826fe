"""The tracking front end: flow -> dynamic mask -> pose, keyframes, local bundle adjustment, lost tracking.

Per frame t (at the processing resolution, `process_width` x `process_height`):
1. flow F from frame t-1 to t;
2. an ego-motion guess (`ego_guess: ransac`): PnP-RANSAC on the flow-chained map tracks outside the previous
   frame's dynamic regions, else an unmasked PnP-RANSAC on a coarse grid of the flow (robust while the moving
   part stays a minority), else the constant-velocity prior (`ego_guess: constant_velocity` uses only that);
3. `pose.rounds` rounds of: ego flow of the guess and depth of t-1 -> mask (threshold x `pose.threshold_scale`)
   -> masked pose solve on the static correspondences (single pass: one round);
4. the result is checked (solver failure, rotation or translation jump) - a failure is a lost frame: the pose
   falls back to the constant-velocity prediction, and after `reinit_after` consecutive losses a monocular map
   is re-initialised from two views (scale carried over from the old map's depth);
5. point tracks move with the flow (those on dynamic pixels die); every `keyframe_every` frames (or early when
   too few mapped tracks remain) a keyframe records them, triangulates new static points (monocular) or lifts
   them with the depth (RGB-D), spawns new tracks, and runs local bundle adjustment over the last `ba_window`
   keyframes; non-keyframe poses are stored relative to their keyframe, so they follow its refinement.
Without any depth (monocular start) the map is initialised from two views once the tracks have moved enough.
Ground truth is never read here.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import cv2
import numpy as np

from dy3dgs.depth.base import DepthContext, DepthSource
from dy3dgs.depth.map_depth import MapDepth, checked_render_fill, fill_holes_push_pull
from dy3dgs.errors import ConfigError
from dy3dgs.flow.base import FlowEstimator
from dy3dgs.geometry import invert, rotation_angle_deg
from dy3dgs.masks.base import MaskInputs, MaskStrategy
from dy3dgs.masks.residuals import fast_ego_flow
from dy3dgs.tracking.bundle_adjustment import local_bundle_adjustment
from dy3dgs.tracking.keyframes import KeyframePolicy
from dy3dgs.tracking.point_tracks import TrackSet, render_point_depth
from dy3dgs.tracking.track_refinement import TrackRefinementConfig, refine_from_reference
from dy3dgs.tracking.pose_base import (PoseEstimator, PoseInputs, flow_correspondences, reprojection,
                                      solve_pnp_robust)
from dy3dgs.tracking.two_view import triangulate, two_view_initialise, parallax_deg
from dy3dgs.types import Frame, Intrinsics, Trajectory

RenderDepthFn = Callable[[np.ndarray, Intrinsics], "np.ndarray | None"]


@dataclass
class TrackResult:
    """One tracked frame. T_wc: 4x4 estimate at tracking time (bundle adjustment may refine it later, see
    `Tracker.trajectory`); mask: HxW bool dynamic mask at the frame's resolution; depth: HxW float32 metres used
    for the frame at the frame's resolution, or None; timings_ms: flow, mask, pose, network_update, ba, total;
    unsafe: HxW bool pixels not safely static (the mask strategy's `pose_exclude`, a superset of `mask`; the mask
    itself when the strategy gives none), always set by the tracker - what the map must not be built from either."""

    index: int
    timestamp: float
    T_wc: np.ndarray
    mask: np.ndarray
    depth: np.ndarray | None
    is_keyframe: bool
    lost: bool
    timings_ms: dict[str, float] = field(default_factory=dict)
    unsafe: np.ndarray | None = None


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


def _splat_targets(values0: np.ndarray, flow: np.ndarray):
    """Non-zero pixels of an HxW map of frame t-1 and where the HxWx2 flow lands them in frame t (nearest pixel),
    those landing inside only -> (rows, cols, v, u)."""
    h, w = values0.shape
    rows, cols = np.nonzero(values0)
    u = np.rint(cols + flow[rows, cols, 0]).astype(np.int64)
    v = np.rint(rows + flow[rows, cols, 1]).astype(np.int64)
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    return rows[inside], cols[inside], v[inside], u[inside]


def _close(image: np.ndarray, close_px: int) -> np.ndarray:
    return cv2.morphologyEx(image, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_px, close_px)))


def warp_mask_forward(mask0: np.ndarray, flow: np.ndarray, close_px: int = 5) -> np.ndarray:
    """Carry an HxW bool mask of frame t-1 into frame t along the HxWx2 flow (forward splat, then closing)."""
    out = np.zeros(mask0.shape, dtype=np.uint8)
    _, _, v, u = _splat_targets(mask0, flow)
    if len(v):
        out[v, u] = 1
        out = _close(out, close_px)
    return out.astype(bool)


def warp_map_forward(values0: np.ndarray, flow: np.ndarray, close_px: int = 5) -> np.ndarray:
    """Carry an HxW float map of frame t-1 (0 = nothing there) into frame t along the HxWx2 flow: each non-zero
    pixel is splatted to its nearest target pixel (the largest value wins where several land), then a grey
    closing fills the holes a stretching motion leaves. -> HxW float32."""
    out = np.zeros(values0.shape, dtype=np.float32)
    rows, cols, v, u = _splat_targets(values0, flow)
    if len(v):
        np.maximum.at(out, (v, u), values0[rows, cols].astype(np.float32))
        out = _close(out, close_px)
    return out


class Tracker:
    """Monocular / RGB-D tracking front end (see the module docstring).

    keyframe_every: frames between keyframes (>= 1); ba_window: keyframes in the local bundle adjustment (>= 2,
    4 by default: the oldest is held fixed); bundle_adjustment: run it at all; ba_iterations, ba_max_points,
    ba_huber_px: its budget and robust-loss corner; ba_anchor_px_per_m: weight of the sensor-depth prior on
    RGB-D points in the bundle adjustment (pixels per metre of displacement; keeps the metric scale); process_width, process_height: front-end resolution
    (process_height null keeps the aspect ratio); cell_px: one point track per cell of this size;
    splat_px: half-size of each map point's square in the map depth; init_min_flow_px, init_min_parallax_deg:
    two-view initialisation waits for this much median track motion and triangulation angle;
    max_rotation_deg: a larger rotation between consecutive frames is a tracking failure; max_step_factor:
    a translation step this many times the recent median step is a failure; reinit_after: consecutive failures
    before a monocular map is rebuilt; min_map_points: fewer tracked map points trigger an early keyframe (and,
    below a quarter of it, re-initialisation); ego_guess: ransac | constant_velocity; ego_ransac_px: inlier
    threshold of the ego-motion guess in pixels; pose_mask_dilate_px: the dynamic mask is grown by this many
    pixels before the pose solve (flow bleeds across moving boundaries); use_map_tracks: hand the pose solver the
    static map points with their flow-chained tracks (frame-to-map tracking; off = frame-to-frame);
    triangulation_min_deg: smallest triangulation angle of a new monocular map point; triangulate_every_frame:
    triangulate unmapped tracks against their keyframe at every frame, not only at keyframes; render_fill_below:
    when the map points cover less than this fraction of the view, the attached Gaussian map's rendered depth
    fills the holes of the map depth, scaled to the points and only when the robust spread of its disagreement
    with them is within render_fill_tolerance (a relative depth; see `checked_render_fill`); point_fill_levels:
    the remaining holes up to about 2**levels px from a map point are interpolated from the points around them
    (`fill_holes_push_pull`; 0 = off); ba_fixed_monocular: keyframes held fixed at the old end of a monocular
    bundle-adjustment window (1 by default, which leaves the window's scale free; 2 fixes it; windows of two
    keyframes always keep one free); init_motion_px: a two-view initialisation drops the new points that
    reproject further than this from their track in a frame in between (movers along their epipolar line;
    0 = off, the default); seed: RNG seed.
    """

    def __init__(self, intrinsics: Intrinsics, flow: FlowEstimator, depth: DepthSource, mask: MaskStrategy,
                 pose: PoseEstimator, keyframe_every: int = 10, ba_window: int = 4, bundle_adjustment: bool = True,
                 ba_iterations: int = 10, ba_max_points: int = 600, ba_huber_px: float = 1.5,
                 process_width: int = 320, process_height: int | None = 240, cell_px: int = 8, splat_px: int = 2,
                 init_min_flow_px: float = 6.0, init_min_parallax_deg: float = 1.0, max_rotation_deg: float = 20.0,
                 max_step_factor: float = 6.0, reinit_after: int = 3, min_map_points: int = 80,
                 ego_guess: str = "ransac", ego_ransac_px: float = 1.0, pose_mask_dilate_px: int = 4,
                 use_map_tracks: bool = True, triangulation_min_deg: float = 1.0, ba_anchor_px_per_m: float = 50.0,
                 triangulate_every_frame: bool = False, render_fill_below: float = 0.0,
                 render_fill_tolerance: float = 0.05, point_fill_levels: int = 4, ba_fixed_monocular: int = 1,
                 init_motion_px: float = 0.0, track_refinement: dict | None = None, seed: int = 0) -> None:
        if ba_window < 2:
            raise ConfigError(f"tracking.ba_window={ba_window} must be >= 2 keyframes (4 by default)")
        if process_width < 16 or (process_height is not None and process_height < 16):
            raise ConfigError(f"tracking.process_width/height={process_width}x{process_height} must be >= 16 px")
        if ego_guess not in ("ransac", "constant_velocity"):
            raise ConfigError(f"tracking.ego_guess={ego_guess!r} must be 'ransac' or 'constant_velocity'")
        self.intrinsics = intrinsics
        self.flow, self.depth, self.mask, self.pose = flow, depth, mask, pose
        self.policy = KeyframePolicy(keyframe_every, min_map_points)
        height = process_height or max(16, int(round(process_width * intrinsics.height / intrinsics.width)))
        self.proc = intrinsics.resized(process_width, height)
        self.K = self.proc.K
        self.ba_window, self.bundle_adjustment = ba_window, bundle_adjustment
        self.ba_iterations, self.ba_max_points, self.ba_huber_px = ba_iterations, ba_max_points, ba_huber_px
        self.cell_px, self.splat_px = cell_px, splat_px
        self.init_min_flow_px, self.init_min_parallax_deg = init_min_flow_px, init_min_parallax_deg
        self.max_rotation_deg, self.max_step_factor = max_rotation_deg, max_step_factor
        self.reinit_after, self.min_map_points = reinit_after, min_map_points
        self.ego_guess, self.ego_ransac_px, self.pose_mask_dilate_px = ego_guess, ego_ransac_px, pose_mask_dilate_px
        self.use_map_tracks, self.triangulation_min_deg = use_map_tracks, triangulation_min_deg
        self.triangulate_every_frame = triangulate_every_frame
        self.ba_anchor_px_per_m, self.render_fill_below = ba_anchor_px_per_m, render_fill_below
        self.render_fill_tolerance, self.point_fill_levels = render_fill_tolerance, point_fill_levels
        self.ba_fixed_monocular, self.init_motion_px = ba_fixed_monocular, init_motion_px
        self.refinement = TrackRefinementConfig(**(track_refinement or {}))
        self._kf_gray: dict[int, np.ndarray] = {}  # keyframe -> grey image the tracks are re-measured against
        self._gray_now: np.ndarray | None = None
        self._rng = np.random.default_rng(seed)
        self._render_depth: RenderDepthFn | None = None
        self.tracks = TrackSet()
        self.keyframe_indices: list[int] = []
        self._kf_poses: dict[int, np.ndarray] = {}
        self._frames: list[tuple[float, int, np.ndarray]] = []  # (timestamp, anchor keyframe, T_kf^-1 T_wc)
        self._prev: _Previous | None = None
        self._velocity = np.eye(4)
        self._steps: list[float] = []
        self._consecutive_lost = 0
        self.lost_frames = 0
        self.last_failure = ""
        self.reinitialisations = 0
        self._reference: int | None = None  # keyframe a two-view initialisation starts from (None = map exists)
        self._init_history: list[tuple[int, np.ndarray, np.ndarray]] = []
        self._init_scale = 1.0

    # ----- public API --------------------------------------------------------------------------------------
    def attach_map(self, render_depth: RenderDepthFn) -> None:
        """Use the Gaussian map's rendered depth (T_wc, intrinsics -> HxW metres or None) to fill the map depth."""
        self._render_depth = render_depth

    def trajectory(self) -> Trajectory:
        """Every frame tracked so far, with the keyframe refinements of bundle adjustment applied."""
        if not self._frames:
            return Trajectory(np.zeros(0), np.zeros((0, 4, 4)))
        stamps = np.array([f[0] for f in self._frames])
        poses = np.stack([self._kf_poses[a] @ rel for _, a, rel in self._frames])
        return Trajectory(stamps, poses)

    def keyframe_poses(self) -> dict[int, np.ndarray]:
        """Keyframe index -> refined 4x4 T_wc."""
        return {k: self._kf_poses[k].copy() for k in self.keyframe_indices}

    def track(self, frame: Frame) -> TrackResult:
        """Track one frame (frames must come in order) -> TrackResult."""
        t_start = time.perf_counter()
        timings = dict.fromkeys(("flow", "mask", "pose", "network_update", "ba"), 0.0)
        rgb, sensor_depth = self._downsize(frame)
        small = Frame(frame.index, frame.timestamp, rgb, sensor_depth)
        if self.refinement.enabled:
            self._gray_now = self._gray(frame.rgb if self.refinement.full_resolution else rgb)
        if self._prev is None:
            return self._first_frame(frame, small, t_start, timings)
        prev = self._prev
        t0 = time.perf_counter()
        flow = self.flow(prev.rgb, rgb)
        timings["flow"] = (time.perf_counter() - t0) * 1e3
        if not self._usable_depth(prev.depth) and self._reference is not None:
            # a monocular (re)initialisation is under way: the old map (and a Gaussian map seeded from it) has no
            # say until two views have fixed the new one, or every frame would restart the initialisation
            return self._initialising_frame(frame, small, flow, t_start, timings)
        if not self._usable_depth(prev.depth):
            # no depth for frame t-1 (monocular start, or a sensor dropout): fall back to the map's points
            fallback = self._map_depth(prev.T_wc, self.proc)
            if self._usable_depth(fallback):
                self._prev = prev = _Previous(prev.index, prev.rgb, fallback, prev.T_wc, prev.dynamic, True,
                                              prev.probability, prev.unsafe)
            elif self._map_only or self._reference is not None:
                return self._initialising_frame(frame, small, flow, t_start, timings)
            else:
                return self._blind_frame(frame, small, flow, t_start, timings)
        return self._tracking_frame(frame, small, flow, t_start, timings)

    @staticmethod
    def _usable_depth(depth: np.ndarray | None) -> bool:
        return depth is not None and int((depth > 0).sum()) >= 50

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
        depth = self._reinitialise(frame, small, T_wc, None, depth, dynamic)
        self._prev = _Previous(frame.index, small.rgb, depth, T_wc, dynamic)
        h, w = frame.shape
        return self._result(frame, T_wc, np.zeros((h, w), bool), depth, True, True, t_start, timings)

    # ----- frames ------------------------------------------------------------------------------------------
    def _first_frame(self, frame: Frame, small: Frame, t_start: float, timings: dict) -> TrackResult:
        T_wc = np.eye(4)
        self._add_keyframe(frame.index, T_wc)
        self._frames.append((frame.timestamp, frame.index, np.eye(4)))
        depth = self._frame_depth(small, T_wc)
        self.tracks.spawn(*small.rgb.shape[:2], self.cell_px, self._gray(small.rgb))
        self._lift_tracks(depth, T_wc, self.tracks.ids)
        self.tracks.observe(frame.index)
        if depth is None:
            self._start_initialisation(frame.index)
        self._prev = _Previous(frame.index, small.rgb, depth, T_wc)
        h, w = frame.shape
        return self._result(frame, T_wc, np.zeros((h, w), bool), depth, True, False, t_start, timings)

    def _initialising_frame(self, frame: Frame, small: Frame, flow: np.ndarray, t_start: float,
                            timings: dict) -> TrackResult:
        """No depth yet: segment with the model-free residual, track, and try a two-view initialisation."""
        prev = self._prev
        if self._reference is None:
            self._start_initialisation(prev.index)
        t0 = time.perf_counter()
        result = self.mask(MaskInputs(prev.rgb, small.rgb, flow, previous_mask=prev.dynamic,
                                      previous_probability=prev.probability))
        timings["mask"] = (time.perf_counter() - t0) * 1e3
        self.tracks.advance(flow, result.unsafe_for_pose, self._refined_positions(self.tracks.predict(flow)))
        self._init_history.append((frame.index, self.tracks.ids.copy(), self.tracks.positions.copy()))
        T_wc = prev.T_wc.copy()
        anchor = self.keyframe_indices[-1]
        self._frames.append((frame.timestamp, anchor, invert(self._kf_poses[anchor]) @ T_wc))
        t0 = time.perf_counter()
        is_kf = self._try_two_view(frame.index, frame.timestamp, small.rgb)
        timings["pose"] = (time.perf_counter() - t0) * 1e3
        timings["network_update"] = timings["mask"] + timings["pose"]
        depth = None
        if is_kf:
            T_wc = self._kf_poses[frame.index].copy()
            depth = self._frame_depth(small, T_wc)
        warped = warp_mask_forward(result.mask, flow)
        self._prev = _Previous(frame.index, small.rgb, depth, T_wc, warped,
                               probability=self._carry_probability(result, flow),
                               unsafe=self._carry_unsafe(result, flow, warped))
        mask_full = self._upsample_mask(warped, frame)
        return self._result(frame, T_wc, mask_full, depth, is_kf, False, t_start, timings,
                            self._prev.unsafe)

    def _tracking_frame(self, frame: Frame, small: Frame, flow: np.ndarray, t_start: float,
                        timings: dict) -> TrackResult:
        prev = self._prev
        prior = self._velocity.copy()
        predicted = self._refined_positions(self.tracks.predict(flow))
        mapped = self.tracks.has_point(self.tracks.ids)
        T_cw_prev = invert(prev.T_wc)
        cam0 = self.tracks.xyz[self.tracks.ids] @ T_cw_prev[:3, :3].T + T_cw_prev[:3, 3]
        inside = ((predicted[:, 0] >= 0) & (predicted[:, 0] <= self.proc.width - 1) & (predicted[:, 1] >= 0)
                  & (predicted[:, 1] <= self.proc.height - 1))
        usable = mapped & inside
        if prev.unsafe is not None:
            usable &= ~self.tracks.on_mask(self._dilate(prev.unsafe, self.pose_mask_dilate_px))
        guess = self._ego_guess(flow, prev.depth, prior, prev.unsafe, cam0[usable], predicted[usable])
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
            grown = self._dilate(mask_result.unsafe_for_pose, self.pose_mask_dilate_px)
            use = mapped & inside & ~self.tracks.on_mask(grown)
            if self.use_map_tracks and use.sum() >= 6:
                map_points, map_pixels = cam0[use], predicted[use]
            else:
                map_points = map_pixels = None
            result = self.pose(PoseInputs(flow, prev.depth, ~grown, self.K, prev.rgb, small.rgb, guess,
                                          map_points, map_pixels))
            t2 = time.perf_counter()
            timings["mask"] += (t1 - t0) * 1e3
            timings["pose"] += (t2 - t1) * 1e3
            if result.ok:
                guess = result.T_c1_c0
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
        T_wc = prev.T_wc @ invert(T_c1_c0)
        dynamic, unsafe = mask_result.mask, mask_result.unsafe_for_pose
        self.tracks.advance(flow, unsafe, predicted)
        if not lost:
            self._drop_track_outliers(T_wc)
            if self._map_only and self.triangulate_every_frame:
                self._triangulate_new(T_wc)
        anchor = self.keyframe_indices[-1]
        n_mapped = int(self.tracks.has_point(self.tracks.ids).sum())
        is_kf = False
        map_lost = self._map_only and n_mapped < self.min_map_points // 4
        if self._consecutive_lost >= self.reinit_after or map_lost:
            depth = self._reinitialise(frame, small, T_wc, prev.depth, depth1, unsafe)
            is_kf = True
        else:
            if self.policy.is_keyframe(frame.index, anchor, n_mapped) and not lost:
                t0 = time.perf_counter()
                # new tracks avoid this frame's and the previous frame's dynamic regions, grown: a mover the
                # mask lost for a frame must not seed the map
                forbidden = unsafe if prev.unsafe is None else (unsafe | prev.unsafe)
                T_wc = self._keyframe_update(frame.index, T_wc, small, depth1,
                                             self._dilate(forbidden, self.pose_mask_dilate_px))
                timings["ba"] = (time.perf_counter() - t0) * 1e3
                is_kf = True
            else:
                self._frames.append((frame.timestamp, anchor, invert(self._kf_poses[anchor]) @ T_wc))
            depth = depth1 if not self._map_only else self._frame_depth(small, T_wc)
        warped = warp_mask_forward(dynamic, flow)
        # a lost frame's P(dynamic) was judged against a pose that failed, and a restarted map judges afresh:
        # neither is a prior worth carrying
        restarted = lost or self.reinitialisations > reinitialisations_before
        self._prev = _Previous(frame.index, small.rgb, depth, T_wc, warped,
                               probability=None if restarted else self._carry_probability(mask_result, flow),
                               unsafe=self._carry_unsafe(mask_result, flow, warped))
        mask_full = self._upsample_mask(warped, frame)
        return self._result(frame, T_wc, mask_full, depth, is_kf, lost, t_start, timings, self._prev.unsafe)

    # ----- pieces ------------------------------------------------------------------------------------------
    def _refined_positions(self, chained: np.ndarray) -> np.ndarray:
        """(n, 2) chained track positions re-measured against the latest keyframe (`track_refinement`); NaN
        where a track slipped."""
        if not self.refinement.enabled or self._gray_now is None or not len(chained):
            return chained
        refs = [k for k in self.tracks.observations if k in self._kf_gray]
        if not refs:
            return chained
        ref = max(refs)
        ids_ref, uv_ref = self.tracks.observations[ref]
        reference_uv = np.full_like(chained, np.nan)
        common, i_now, i_ref = np.intersect1d(self.tracks.ids, ids_ref, return_indices=True)
        reference_uv[i_now] = uv_ref[i_ref]
        scale = self._gray_now.shape[1] / self.proc.width
        refined, slipped = refine_from_reference(self._kf_gray[ref], self._gray_now, reference_uv, chained, scale,
                                                 self.refinement)
        refined[slipped] = np.nan
        return refined

    @property
    def _map_only(self) -> bool:
        """True when depth comes from the tracker's own map (monocular): no independent depth of frame t."""
        return isinstance(self.depth, MapDepth)

    def _downsize(self, frame: Frame) -> tuple[np.ndarray, np.ndarray | None]:
        size = (self.proc.width, self.proc.height)
        if (frame.rgb.shape[1], frame.rgb.shape[0]) == size:
            return frame.rgb, frame.depth
        rgb = cv2.resize(frame.rgb, size, interpolation=cv2.INTER_AREA)
        depth = None
        if frame.depth is not None:
            depth = cv2.resize(frame.depth, size, interpolation=cv2.INTER_NEAREST)
        return rgb, depth

    @staticmethod
    def _gray(rgb: np.ndarray) -> np.ndarray:
        return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)

    def _map_depth(self, T_wc: np.ndarray, intrinsics: Intrinsics) -> np.ndarray | None:
        """The tracker's own map seen from T_wc: splatted triangulated points; where they cover less than
        `render_fill_below` of the view and a Gaussian map is attached, its rendered depth fills the holes if it
        agrees with the points (a render costs far more than a splat, and an unconverged map's depth is off by
        tens of percent). None before the map has enough points. (`_frame_depth` fills the holes near points.)"""
        points = self.tracks.world_points()
        scale = intrinsics.width / self.proc.width
        depth = None
        if len(points) >= self.min_map_points // 2:
            depth = render_point_depth(points, T_wc, intrinsics.K, intrinsics.height, intrinsics.width,
                                       max(0, int(round(self.splat_px * scale))))
        coverage = float((depth > 0).mean()) if depth is not None else 0.0
        if self._render_depth is not None and depth is not None and coverage < self.render_fill_below:
            render = self._render_depth(T_wc, intrinsics)
            if render is not None:
                render = np.where(np.isfinite(render), np.asarray(render, dtype=np.float32), 0).astype(np.float32)
                render = checked_render_fill(depth, render, self.render_fill_tolerance)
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
            depth = fill_holes_push_pull(depth, self.point_fill_levels)
        return depth

    @staticmethod
    def _carry_probability(result, flow: np.ndarray) -> np.ndarray | None:
        """The strategy's P(dynamic) map (None when it gives none) carried along the flow into frame t."""
        if result is None or result.probability is None:
            return None
        return warp_map_forward(result.probability, flow)

    @staticmethod
    def _carry_unsafe(result, flow: np.ndarray, warped_mask: np.ndarray) -> np.ndarray:
        """The strategy's pose exclusion (with its mask, in case a strategy's is not a superset) carried along the
        flow into frame t; the already carried mask itself when the strategy gives none."""
        if result.pose_exclude is None:
            return warped_mask
        return warp_mask_forward(result.pose_exclude | result.mask, flow)

    @staticmethod
    def _dilate(mask: np.ndarray, px: int) -> np.ndarray:
        if px <= 0 or not mask.any():
            return mask
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * px + 1, 2 * px + 1))
        return cv2.dilate(mask.astype(np.uint8), kernel).astype(bool)

    def _ego_guess(self, flow: np.ndarray, depth0: np.ndarray, prior: np.ndarray,
                   prev_dynamic: np.ndarray | None, map_points: np.ndarray, map_pixels: np.ndarray) -> np.ndarray:
        """The relative pose the masks judge motion against (see module docstring, step 2).

        First choice: PnP-RANSAC on the map tracks away from the previous frame's dynamic regions - their motion
        has accumulated since their keyframe, so a slow mover that slipped into the map stands out by several
        pixels where frame-to-frame it would hide in the noise. Else an unmasked PnP-RANSAC on the dense flow, or
        the constant-velocity prior, whichever explains more correspondences within `ego_ransac_px`."""
        if self.ego_guess == "constant_velocity":
            return prior
        # the first keyframe's tracks were spawned before any mask existed: not yet a trustworthy reference
        if self.use_map_tracks and len(self.keyframe_indices) >= 2 and len(map_points) >= 40:
            on_map = solve_pnp_robust(map_points, map_pixels, self.K, prior, 2.0 * self.ego_ransac_px, 60, 30,
                                      0.3, self.ego_ransac_px)
            if on_map.ok:
                return on_map.T_c1_c0
        usable = np.ones(depth0.shape, bool)
        if prev_dynamic is not None:
            usable &= ~self._dilate(prev_dynamic, self.pose_mask_dilate_px)
        points, pixels = flow_correspondences(flow, depth0, usable, self.K, 8, 500, self._rng)
        if len(points) < 30:
            return prior
        coarse = solve_pnp_robust(points, pixels, self.K, prior, self.ego_ransac_px, 60, 30, 0.2,
                                  self.ego_ransac_px)
        if not coarse.ok:
            return prior
        uv, _ = reprojection(prior, points, self.K)
        prior_inliers = int((np.linalg.norm(uv - pixels, axis=1) < self.ego_ransac_px).sum())
        return coarse.T_c1_c0 if coarse.inliers >= prior_inliers else prior

    def _plausible(self, result) -> bool:
        """Is this pose solve trustworthy? (solver success, no rotation or translation jump). The reason of a
        failure is kept in `last_failure` (for logs and tests)."""
        self.last_failure = ""
        if result is None or not result.ok:
            self.last_failure = f"solver failed ({result.inliers if result else 0} inliers)"
            return False
        angle = rotation_angle_deg(result.T_c1_c0[:3, :3])
        if angle > self.max_rotation_deg:
            self.last_failure = f"rotation jump {angle:.1f} deg"
            return False
        step = float(np.linalg.norm(result.T_c1_c0[:3, 3]))
        if len(self._steps) >= 5:
            typical = float(np.median(self._steps))
            scale_hint = self._init_scale if self._map_only else 1.0
            if step > self.max_step_factor * max(typical, 0.005 * scale_hint):
                self.last_failure = f"translation jump {step:.4f} vs typical {typical:.4f}"
                return False
        return True

    def _drop_track_outliers(self, T_wc: np.ndarray, max_px: float = 4.0) -> None:
        """Mapped tracks whose point reprojects far from where the flow took them slipped: drop them."""
        ids = self.tracks.ids
        has = self.tracks.has_point(ids)
        if not has.any():
            return
        T_cw = invert(T_wc)
        pts = self.tracks.xyz[ids[has]] @ T_cw[:3, :3].T + T_cw[:3, 3]
        z = pts[:, 2]
        uv = pts[:, :2] / np.maximum(z[:, None], 1e-6) * [self.K[0, 0], self.K[1, 1]] + [self.K[0, 2], self.K[1, 2]]
        bad = np.zeros(len(ids), bool)
        bad[has] = (z <= 0) | (np.linalg.norm(uv - self.tracks.positions[has], axis=1) > max_px)
        self.tracks.drop(~bad)

    def _lift_tracks(self, depth: np.ndarray | None, T_wc: np.ndarray, ids: np.ndarray) -> None:
        """Give tracks `ids` a world point from an independent depth (RGB-D / network), where it is known."""
        if depth is None or self._map_only or not len(ids):
            return
        sel = np.isin(self.tracks.ids, ids)
        pos = self.tracks.positions[sel]
        d = depth[np.rint(pos[:, 1]).astype(int), np.rint(pos[:, 0]).astype(int)]
        ok = d > 0
        x = (pos[ok, 0] - self.K[0, 2]) / self.K[0, 0] * d[ok]
        y = (pos[ok, 1] - self.K[1, 2]) / self.K[1, 1] * d[ok]
        pc = np.stack([x, y, d[ok]], axis=1)
        lifted = self.tracks.ids[sel][ok]
        self.tracks.xyz[lifted] = pc @ T_wc[:3, :3].T + T_wc[:3, 3]
        self.tracks.anchor[lifted] = self.tracks.xyz[lifted]

    def _triangulate_new(self, T_wc: np.ndarray) -> None:
        """Triangulate unmapped tracks between their oldest kept keyframe observation and keyframe `index`."""
        ids_now, uv_now = self.tracks.ids, self.tracks.positions
        unmapped = ~self.tracks.has_point(ids_now)
        for kf in self.keyframe_indices[:-1]:
            if kf not in self.tracks.observations or not unmapped.any():
                continue
            ids_kf, uv_kf = self.tracks.observations[kf]
            common, i_now, i_kf = np.intersect1d(ids_now[unmapped], ids_kf, return_indices=True)
            if len(common) < 8:
                continue
            i_now = np.nonzero(unmapped)[0][i_now]
            T_a = invert(self._kf_poses[kf])
            T_b = invert(T_wc)
            Xw = triangulate(self.K @ T_a[:3], self.K @ T_b[:3], uv_kf[i_kf], uv_now[i_now])
            Xa = Xw @ T_a[:3, :3].T + T_a[:3, 3]
            Xb = Xw @ T_b[:3, :3].T + T_b[:3, 3]
            err = np.zeros(len(common))
            for Xc, uv in ((Xa, uv_kf[i_kf]), (Xb, uv_now[i_now])):
                proj = Xc[:, :2] / np.maximum(Xc[:, 2:], 1e-9) * [self.K[0, 0], self.K[1, 1]] + self.K[:2, 2]
                err = np.maximum(err, np.linalg.norm(proj - uv, axis=1))
            T_ba = T_b @ invert(T_a)
            angle = parallax_deg(Xa, T_ba)
            good = (Xa[:, 2] > 0) & (Xb[:, 2] > 0) & (err < 1.5) & (angle > self.triangulation_min_deg)
            self.tracks.xyz[common[good]] = Xw[good]
            unmapped[i_now[good]] = False

    def _add_keyframe(self, index: int, T_wc: np.ndarray) -> None:
        self.keyframe_indices.append(index)
        self._kf_poses[index] = T_wc.copy()
        keep = set(self.keyframe_indices[-(self.ba_window + 1):])
        for kf in list(self.tracks.observations):
            if kf not in keep:
                self.tracks.forget_keyframe(kf)
        if self._gray_now is not None:
            self._kf_gray[index] = self._gray_now
        for kf in [k for k in self._kf_gray if k not in keep]:
            del self._kf_gray[kf]

    def _keyframe_update(self, index: int, T_wc: np.ndarray, small: Frame, depth: np.ndarray | None,
                         dynamic: np.ndarray) -> np.ndarray:
        """Make frame `index` a keyframe: observe, map new points, bundle-adjust, spawn tracks -> refined T_wc."""
        timestamp = small.timestamp
        self._add_keyframe(index, T_wc)
        self._frames.append((timestamp, index, np.eye(4)))
        self.tracks.observe(index)
        if self._map_only or depth is None:
            self._triangulate_new(T_wc)
        if self.bundle_adjustment:
            self._run_bundle_adjustment()
        T_wc = self._kf_poses[index].copy()
        new_ids = self.tracks.spawn(*small.rgb.shape[:2], self.cell_px, self._gray(small.rgb), forbidden=dynamic)
        self._lift_tracks(depth, T_wc, new_ids)
        self.tracks.observe(index)
        return T_wc

    def _run_bundle_adjustment(self) -> None:
        window = self.keyframe_indices[-self.ba_window:]
        if len(window) < 2:
            return
        poses = {k: self._kf_poses[k] for k in window}
        obs = {k: self.tracks.observations[k] for k in window if k in self.tracks.observations}
        # monocular: one fixed keyframe leaves the window's scale free (7-DoF gauge); `ba_fixed_monocular: 2`
        # holds it, but measured mixed (better on the slow synthetic paths, worse on the handheld replay): off
        n_fixed = max(1, self.ba_fixed_monocular) if self._map_only else 1
        fixed = set(window[:min(n_fixed, len(window) - 1)])
        result = local_bundle_adjustment(poses, obs, self.tracks.xyz, self.K, fixed, self.ba_huber_px,
                                         self.ba_max_points, self.ba_iterations, rng=self._rng,
                                         anchors=self.tracks.anchor, anchor_px_per_m=self.ba_anchor_px_per_m)
        if result is None or result.cost_after > result.cost_before:
            return
        for k, T in result.poses_wc.items():
            self._kf_poses[k] = T
        for i, X in result.points.items():
            self.tracks.xyz[i] = X
        if len(result.outlier_ids):
            self.tracks.xyz[result.outlier_ids] = np.nan

    # ----- monocular (re)initialisation --------------------------------------------------------------------
    def _start_initialisation(self, reference: int) -> None:
        self._reference = reference
        self._init_history = []

    def _try_two_view(self, index: int, timestamp: float, rgb: np.ndarray) -> bool:
        """Two-view initialisation against the reference keyframe; True when it succeeded (frame `index` then is
        a keyframe and the intermediate frames are re-posed against the new points)."""
        ref = self._reference
        if ref not in self.tracks.observations:
            return False
        ids_ref, uv_ref = self.tracks.observations[ref]
        common, i_now, i_ref = np.intersect1d(self.tracks.ids, ids_ref, return_indices=True)
        if len(common) < 60:
            return False
        uv0, uv1 = uv_ref[i_ref], self.tracks.positions[i_now]
        if np.median(np.linalg.norm(uv1 - uv0, axis=1)) < self.init_min_flow_px:
            return False
        init = two_view_initialise(uv0, uv1, self.K, 1.0, 60, self.init_min_parallax_deg)
        if init is None:
            return False
        scale = self._init_scale / float(np.median(init.points0[:, 2]))
        T_c1_c0 = init.T_c1_c0.copy()
        T_c1_c0[:3, 3] *= scale
        T_ref = self._kf_poses[ref]
        self.tracks.xyz[common[init.good]] = (init.points0 * scale) @ T_ref[:3, :3].T + T_ref[:3, 3]
        T_new = T_ref @ invert(T_c1_c0)
        reposed = self._repose_history(T_ref)
        self._reject_moving_points(common[init.good], reposed)
        self._frames.pop()
        self._add_keyframe(index, T_new)
        self._frames.append((timestamp, index, np.eye(4)))
        self.tracks.observe(index)
        self._reference = None
        self._velocity = np.eye(4)
        if len(self._init_history) >= 2:
            self._velocity = self._step_from_history(T_new)
        if len(self.tracks.spawn(self.proc.height, self.proc.width, self.cell_px, self._gray(rgb))):
            self.tracks.observe(index)
        self._init_history = []
        return True

    def _reject_moving_points(self, ids: np.ndarray,
                              reposed: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> None:
        """Two views cannot tell a static point from one moving along its epipolar line (a person walking
        with the camera): the frames in between can. Tracks of `ids` whose new point reprojects more than
        `init_motion_px` from the track in any re-posed intermediate frame (ids, (n, 2) pixels, T_wc) are
        movers: the track and its point are dropped before the map is built on them."""
        if self.init_motion_px <= 0 or not len(ids):
            return
        worst = np.zeros(len(ids))
        for frame_ids, pos, T_wc in reposed:
            common, i_pt, i_obs = np.intersect1d(ids, frame_ids, return_indices=True)
            if not len(common):
                continue
            uv, cam = reprojection(invert(T_wc), self.tracks.xyz[common], self.K)
            err = np.where(cam[:, 2] > 0, np.linalg.norm(uv - pos[i_obs], axis=1), np.inf)
            worst[i_pt] = np.maximum(worst[i_pt], err)
        moving = ids[worst > self.init_motion_px]
        if len(moving):
            self.tracks.xyz[moving] = np.nan
            self.tracks.drop(~np.isin(self.tracks.ids, moving))

    def _repose_history(self, T_ref: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Re-pose the frames between the reference and the initialising frame by PnP on the new points.
        -> (track ids, (n, 2) positions, T_wc) of the frames PnP could pose."""
        anchor = self._reference
        reposed = []
        for k, (frame_index, ids, pos) in enumerate(self._init_history[:-1]):
            has = self.tracks.has_point(ids)
            pose = None
            if has.sum() >= 30:
                T_ref_cw = invert(T_ref)
                pts = self.tracks.xyz[ids[has]] @ T_ref_cw[:3, :3].T + T_ref_cw[:3, 3]
                res = solve_pnp_robust(pts, pos[has], self.K, None, 1.5, 100, 30, 0.3, 1.0)
                if res.ok:
                    pose = T_ref @ invert(res.T_c1_c0)
                    reposed.append((ids, pos, pose))
            slot = len(self._frames) - len(self._init_history) + k
            ts = self._frames[slot][0]
            if pose is None:
                pose = T_ref
            self._frames[slot] = (ts, anchor, invert(T_ref) @ pose)
        return reposed

    def _step_from_history(self, T_new: np.ndarray) -> np.ndarray:
        ts, anchor, rel = self._frames[-2]
        T_before = self._kf_poses[anchor] @ rel
        return invert(T_new) @ T_before

    def _reinitialise(self, frame: Frame, small: Frame, T_wc: np.ndarray, last_depth: np.ndarray | None,
                      depth: np.ndarray | None, dynamic: np.ndarray) -> np.ndarray | None:
        """Tracking is lost for good: drop the map and restart it at this frame, posed by the constant-velocity
        prediction (the relocalisation). With an independent depth the new keyframe's tracks are lifted at once;
        monocular, this frame becomes the reference of a new two-view initialisation whose scale matches the old
        map's median depth. -> the depth to use for this frame (None while monocular re-initialises)."""
        self.reinitialisations += 1
        if last_depth is not None and (last_depth > 0).any():
            self._init_scale = float(np.median(last_depth[last_depth > 0]))
        self.tracks.clear()
        self._add_keyframe(frame.index, T_wc)
        self._frames.append((frame.timestamp, frame.index, np.eye(4)))
        new_ids = self.tracks.spawn(*small.rgb.shape[:2], self.cell_px, self._gray(small.rgb), forbidden=dynamic)
        self._consecutive_lost = 0
        self._steps = []
        if self._map_only or depth is None:
            self.tracks.observe(frame.index)
            self._start_initialisation(frame.index)
            return None
        self._lift_tracks(depth, T_wc, new_ids)
        self.tracks.observe(frame.index)
        return depth

    # ----- output ------------------------------------------------------------------------------------------
    def _upsample_mask(self, mask: np.ndarray, frame: Frame) -> np.ndarray:
        h, w = frame.shape
        if mask.shape == (h, w):
            return mask
        return cv2.resize(mask.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST).astype(bool)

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
                           unsafe_full)
