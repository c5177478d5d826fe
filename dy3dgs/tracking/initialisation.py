"""Monocular (re)initialisation: a two-view start of the map, and the re-posing of the frames in between.

Without any depth the map starts from two views: tracks from a reference keyframe are followed until they have
moved `init_min_flow_px` and their median triangulation angle exceeds `init_min_parallax_deg`; the essential
matrix then gives the relative pose, triangulation the points, and the scale is set so that the points' median
depth is `init_scale` (1 at the very start, the old map's median depth after a relocalisation, so a restarted
map keeps roughly the old scale). The frames between the two views are re-posed by PnP on the new points.

Two guards keep a fast or crowded start from fixing a wrong map for good (measured on the generated walking scene
rendered at 150 frames, twice the camera speed per frame: starts 30-96 degrees off the true translation
direction, from which bundle adjustment did not recover, and a start that never came):
- `init_max_direction_spread_deg`: halves of the inlier tracks must agree on the translation direction
  (`two_view.direction_spread_deg`); while they do not, the baseline is a guess and the start waits;
- `init_restart_below`: when fewer of the reference's tracks than that are left (they leave the view or slip
  before the baseline grows), the current frame becomes the reference, with fresh tracks
  (`restart_reference`); the frames before keep the reference's pose unless the start can re-pose them.

A camera that stays still (or only turns) never gives two views that parallax: after `init_still_after` frames,
if the tracks moved less than `init_still_px` or a pure rotation explains them to `init_turn_px`, the map
starts from unit-depth points
(`constant_depth_start`) and the bundle adjustment fixes depths once the camera moves.
"""

from __future__ import annotations

import numpy as np

from dy3dgs.geometry import invert
from dy3dgs.tracking.config import InitialisationConfig
from dy3dgs.tracking.local_map import LocalMap
from dy3dgs.tracking.pose_base import reprojection, solve_pnp_robust
from dy3dgs.tracking.two_view import TwoViewResult, two_view_initialise


def rotation_only_residual_px(uv0: np.ndarray, uv1: np.ndarray, K: np.ndarray) -> float:
    """How far (px, median) the tracks moved beyond what a pure rotation of the camera explains.

    (n, 2) pixels in two views, 3x3 K -> the median distance of uv1 from the rotated uv0 under the best rotation
    R (b1 ~ R b0 over the unit bearings, Kabsch), fitted on the half of the tracks that moved least and refitted
    twice on the half it explains best, so that movers do not bend it. A still or only turning camera gives a
    fraction of a pixel; a translating one its parallax."""
    K_inv = np.linalg.inv(K)

    def bearings(uv):
        b = np.column_stack([uv, np.ones(len(uv))]) @ K_inv.T
        return b / np.linalg.norm(b, axis=1, keepdims=True)

    b0, b1 = bearings(uv0), bearings(uv1)
    residual = np.linalg.norm(uv1 - uv0, axis=1)  # the still camera's residual: movers are the ones it leaves
    use = residual <= np.median(residual)
    for _ in range(3):  # two refits: measured enough for 30 % movers of 8 px
        U, _, Vt = np.linalg.svd(b1[use].T @ b0[use])
        R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt  # argmin sum |b1 - R b0|^2
        turned = b0 @ R.T
        uv = turned[:, :2] / turned[:, 2:] @ K[:2, :2].T + K[:2, 2]
        residual = np.linalg.norm(uv - uv1, axis=1)
        use = residual <= np.median(residual)
    return float(np.median(residual))


class MonocularInitialiser:
    """Two-view initialisation state: the reference keyframe (None = a map exists) and the track positions of
    every frame since it."""

    def __init__(self, config: InitialisationConfig, local_map: LocalMap, cell_px: int) -> None:
        self.config = config
        self.map = local_map
        self.cell_px = cell_px  # grid cell of the tracks spawned at the new keyframe
        self.reference: int | None = None
        self.history: list[tuple[int, np.ndarray, np.ndarray]] = []  # (frame index, track ids, (n, 2) positions)
        self.init_scale = 1.0
        self.restarts = 0  # how many times `restart_reference` replaced the reference (tests, diagnostics)

    @property
    def active(self) -> bool:
        return self.reference is not None

    def start(self, reference: int) -> None:
        """Begin a two-view initialisation from keyframe `reference`."""
        self.reference = reference
        self.history = []

    def record(self, frame_index: int) -> None:
        """Remember where the active tracks are in frame `frame_index`."""
        tracks = self.map.tracks
        self.history.append((frame_index, tracks.ids.copy(), tracks.positions.copy()))

    def try_two_view(self, index: int, timestamp: float, gray: np.ndarray,
                     refine_gray: np.ndarray | None) -> np.ndarray | None:
        """Two-view initialisation of frame `index` against the reference keyframe (the frame's own record is the
        last stored frame). On success frame `index` becomes a keyframe, the intermediate frames are re-posed, new
        tracks are spawned on the processing-resolution `gray`, and the camera's last step T_c1_c0 (4x4, the
        constant-velocity prior to carry on with) is returned; None when the views do not allow it yet."""
        tracks, K = self.map.tracks, self.map.K
        ref = self.reference
        if ref not in tracks.observations:
            return None
        ids_ref, uv_ref = tracks.observations[ref]
        common, i_now, i_ref = np.intersect1d(tracks.ids, ids_ref, return_indices=True)
        if len(common) < max(60, self.config.init_restart_below):
            # the reference's tracks are dying out (a fast camera leaves their view, or they slip) before two views
            # could fix the map: a start on the few left is a guess, and without a restart none ever comes
            if self.config.init_restart_below > 0:
                self.restart_reference(index, timestamp, gray, refine_gray)
            return None
        uv0, uv1 = uv_ref[i_ref], tracks.positions[i_now]
        init = None
        median_flow = float(np.median(np.linalg.norm(uv1 - uv0, axis=1)))
        if median_flow >= self.config.init_min_flow_px and not self.only_turned(uv0, uv1, median_flow):
            init = two_view_initialise(uv0, uv1, K, 1.0, 60, self.config.init_min_parallax_deg,
                                       max_direction_spread_deg=self.config.init_max_direction_spread_deg)
        if init is None:
            still_after = self.config.init_still_after
            if still_after <= 0 or len(self.history) < still_after:
                return None
            init = self.constant_depth_start(uv0, uv1)
            if init is None:
                return None
        scale = self.init_scale / float(np.median(init.points0[:, 2]))
        T_c1_c0 = init.T_c1_c0.copy()
        T_c1_c0[:3, 3] *= scale
        T_ref = self.map.kf_poses[ref]
        tracks.xyz[common[init.good]] = (init.points0 * scale) @ T_ref[:3, :3].T + T_ref[:3, 3]
        T_new = T_ref @ invert(T_c1_c0)
        reposed = self.repose_history(T_ref)
        self.reject_moving_points(common[init.good], reposed)
        self.map.frames.pop()
        self.map.add_keyframe(index, T_new, refine_gray)
        self.map.frames.append((timestamp, index, np.eye(4)))
        tracks.observe(index)
        self.reference = None
        velocity = np.eye(4)
        if len(self.history) >= 2:
            velocity = invert(T_new) @ self.map.frame_pose(-2)
        if len(tracks.spawn(self.map.proc.height, self.map.proc.width, self.cell_px, gray)):
            tracks.observe(index)
        self.history = []
        return velocity

    def restart_reference(self, index: int, timestamp: float, gray: np.ndarray,
                          refine_gray: np.ndarray | None) -> None:
        """Make frame `index` (its record the last stored frame) the initialisation's reference keyframe in place
        of the old one: at the old one's pose (no pose is known in between), with the tracks still alive and fresh
        ones in the cells they left. The old reference leaves the keyframe list, so that it does not take a fixed
        slot of the first bundle adjustment; the frames stored against it keep its pose unless the start re-poses
        them (`repose_history`, on the tracks that lived through the restart)."""
        tracks = self.map.tracks
        T_ref = self.map.kf_poses[self.reference]
        self.map.keyframe_indices.remove(self.reference)
        tracks.forget_keyframe(self.reference)
        self.map.frames.pop()
        self.map.add_keyframe(index, T_ref, refine_gray)
        self.map.frames.append((timestamp, index, np.eye(4)))
        tracks.spawn(self.map.proc.height, self.map.proc.width, self.cell_px, gray)
        tracks.observe(index)
        # the history stays: tracks that lived through the restart get points at the start, and the frames
        # before it are re-posed on them with the rest (`repose_history`)
        self.reference = index
        self.restarts += 1

    def only_turned(self, uv0: np.ndarray, uv1: np.ndarray, median_flow: float) -> bool:
        """Do the (n, 2) tracks moved `median_flow` px (median) show no parallax worth triangulating: a pure
        rotation explains them to below `init_turn_px`, or to below `init_rotation_ratio` of their motion?
        An essential matrix fitted to a pure rotation is degenerate: with tracks a few tenths of a pixel noisy it
        can pass the parallax test with a made-up translation (measured: a turning camera's tracks, 29 px of
        motion that a rotation explains to 0.06 px, started a map), where the still start is the right one."""
        residual = rotation_only_residual_px(uv0, uv1, self.map.K)
        return residual < max(self.config.init_turn_px, self.config.init_rotation_ratio * median_flow)

    def constant_depth_start(self, uv0: np.ndarray, uv1: np.ndarray) -> TwoViewResult | None:
        """A start for a camera that barely moves (or only turns), where two views cannot triangulate: every
        reference track is put at unit depth along its ray (DSO starts from a constant inverse depth too), and
        the current frame is posed by PnP on those points. Only for a camera that stays put (the tracks' median
        motion since the reference is below `init_still_px`) or only turns (the best pure rotation explains them
        to `init_turn_px`); a translating camera waits for the two-view start. Rotation is exact for any depth; the small
        translation and the depths are left to the bundle adjustment once the camera has moved. Tracks PnP
        cannot explain within its threshold (movers) get no point.

        (n, 2) reference and current pixels of the common tracks -> TwoViewResult (T_c1_c0, unit-depth points0 of
        the `good` tracks), or None when PnP fails."""
        K = self.map.K
        still = np.median(np.linalg.norm(uv1 - uv0, axis=1)) < self.config.init_still_px
        turning = rotation_only_residual_px(uv0, uv1, K) < self.config.init_turn_px
        if not (still or turning):
            # the camera translates: unit depths would bias its translation for good (measured: walking tuning
            # seed 10, 1.57 -> 2.25 cm when started this way at frame 10); wait for the two-view start
            return None
        rays = np.column_stack([uv0, np.ones(len(uv0))]) @ np.linalg.inv(K).T  # (n, 3), z = 1
        pose = solve_pnp_robust(rays, uv1, K, None, 1.5, 100, 60, 0.5, 1.0)
        if not pose.ok:
            return None
        uv, cam = reprojection(pose.T_c1_c0, rays, K)
        good = (np.linalg.norm(uv - uv1, axis=1) < 1.5) & (cam[:, 2] > 0)
        if good.sum() < 60:
            return None
        return TwoViewResult(pose.T_c1_c0, rays[good], good, 0.0)

    def reject_moving_points(self, ids: np.ndarray,
                             reposed: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> None:
        """Two views cannot tell a static point from one moving along its epipolar line (a person walking with the
        camera): the frames in between can. Tracks of `ids` whose new point reprojects more than `init_motion_px`
        from the track in any re-posed intermediate frame (ids, (n, 2) pixels, T_wc) are movers: the track and its
        point are dropped before the map is built on them."""
        if self.config.init_motion_px <= 0 or not len(ids):
            return
        tracks = self.map.tracks
        worst = np.zeros(len(ids))
        for frame_ids, pos, T_wc in reposed:
            common, i_pt, i_obs = np.intersect1d(ids, frame_ids, return_indices=True)
            if not len(common):
                continue
            uv, cam = reprojection(invert(T_wc), tracks.xyz[common], self.map.K)
            err = np.where(cam[:, 2] > 0, np.linalg.norm(uv - pos[i_obs], axis=1), np.inf)
            worst[i_pt] = np.maximum(worst[i_pt], err)
        moving = ids[worst > self.config.init_motion_px]
        if len(moving):
            tracks.xyz[moving] = np.nan
            tracks.drop(~np.isin(tracks.ids, moving))

    def repose_history(self, T_ref: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Re-pose the frames between the reference and the initialising frame by PnP on the new points.
        -> (track ids, (n, 2) positions, T_wc) of the frames PnP could pose."""
        tracks, frames = self.map.tracks, self.map.frames
        anchor = self.reference
        reposed = []
        for k, (_, ids, pos) in enumerate(self.history[:-1]):
            has = tracks.has_point(ids)
            pose = None
            if has.sum() >= 30:
                T_ref_cw = invert(T_ref)
                pts = tracks.xyz[ids[has]] @ T_ref_cw[:3, :3].T + T_ref_cw[:3, 3]
                res = solve_pnp_robust(pts, pos[has], self.map.K, None, 1.5, 100, 30, 0.3, 1.0)
                if res.ok:
                    pose = T_ref @ invert(res.T_c1_c0)
                    reposed.append((ids, pos, pose))
            slot = len(frames) - len(self.history) + k
            ts = frames[slot][0]
            if pose is None:
                pose = T_ref
            frames[slot] = (ts, anchor, invert(T_ref) @ pose)
        return reposed
