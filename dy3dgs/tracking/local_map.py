"""The tracker's map: keyframes and their poses, the point tracks with their 3D points, and the local bundle
adjustment over a window of keyframes.

Every tracked frame is stored relative to its anchor keyframe (`T_kf^-1 T_wc`), so when bundle adjustment refines
a keyframe the frames after it follow. Tracks are re-measured against the latest keyframe they were observed in
(`track_refinement.py`); monocular points are triangulated between keyframes, RGB-D points lifted with the
sensor depth at birth. Ground truth is never read here.
"""

from __future__ import annotations

import cv2
import numpy as np

from dy3dgs.geometry import invert
from dy3dgs.tracking.bundle_adjustment import local_bundle_adjustment
from dy3dgs.tracking.config import LocalMapConfig
from dy3dgs.tracking.point_tracks import TrackSet, render_point_depth
from dy3dgs.tracking.rolling_shutter import correct_rolling_shutter, unbend
from dy3dgs.tracking.track_refinement import (TrackRefinementConfig, backward_check, refine_from_reference,
                                              refinement_scale)
from dy3dgs.tracking.two_view import parallax_deg, triangulate
from dy3dgs.types import Intrinsics, Trajectory


class LocalMap:
    """Keyframes, tracks and points at the processing resolution (camera matrix `K`, 3x3).

    monocular: points come from triangulation (no independent depth); rng: shared with the front end, so a run
    draws its random subsets from one seeded stream."""

    def __init__(self, config: LocalMapConfig, refinement: TrackRefinementConfig, processing: Intrinsics,
                 monocular: bool, rng: np.random.Generator, rolling_shutter_s: float = 0.0) -> None:
        self.config, self.refinement = config, refinement
        self.proc, self.K = processing, processing.K
        self.monocular = monocular
        self.rng = rng
        self.tracks = TrackSet()
        self.keyframe_indices: list[int] = []
        self.kf_poses: dict[int, np.ndarray] = {}
        self.frames: list[tuple[float, int, np.ndarray]] = []  # (timestamp, anchor keyframe, T_kf^-1 T_wc)
        self.kf_gray: dict[int, np.ndarray] = {}  # keyframe -> grey image the tracks are re-measured against
        self.rolling_shutter_s = rolling_shutter_s  # readout time: BA corrects observations (rolling_shutter.py)
        self._kf_slots: dict[int, int] = {}  # keyframe -> its entry in `frames`
        self._kf_incoming: dict[int, tuple[np.ndarray, float]] = {}  # keyframe -> (R_c1_c0, s) of the step into it
        self._kf_bending: dict[int, np.ndarray] = {}  # keyframe -> its bending (rad; rolling_shutter_estimate)

    # ----- keyframes and frames ----------------------------------------------------------------------------
    @property
    def latest_keyframe(self) -> int:
        return self.keyframe_indices[-1]

    def add_keyframe(self, index: int, T_wc: np.ndarray, gray: np.ndarray | None) -> None:
        """Register keyframe `index` at T_wc (4x4) with its grey image (refinement resolution, or None); forget the
        observations and images of keyframes that left the window."""
        self.keyframe_indices.append(index)
        self.kf_poses[index] = T_wc.copy()
        keep = set(self.keyframe_indices[-(self.config.ba_window + 1):])
        for kf in list(self.tracks.observations):
            if kf not in keep:
                self.tracks.forget_keyframe(kf)
        if gray is not None:
            self.kf_gray[index] = gray
        for kf in [k for k in self.kf_gray if k not in keep]:
            del self.kf_gray[kf]

    def record_frame(self, timestamp: float, T_wc: np.ndarray, anchor: int | None = None) -> None:
        """Store a tracked frame relative to `anchor` (default: the latest keyframe)."""
        anchor = self.latest_keyframe if anchor is None else anchor
        self.frames.append((timestamp, anchor, invert(self.kf_poses[anchor]) @ T_wc))

    def frame_pose(self, slot: int) -> np.ndarray:
        """T_wc of stored frame `slot` (negative counts from the end), with its keyframe's refinement."""
        _, anchor, rel = self.frames[slot]
        return self.kf_poses[anchor] @ rel

    def trajectory(self) -> Trajectory:
        """Every frame tracked so far, with the keyframe refinements of bundle adjustment applied."""
        if not self.frames:
            return Trajectory(np.zeros(0), np.zeros((0, 4, 4)))
        stamps = np.array([f[0] for f in self.frames])
        poses = np.stack([self.kf_poses[a] @ rel for _, a, rel in self.frames])
        return Trajectory(stamps, poses)

    def keyframe_poses(self) -> dict[int, np.ndarray]:
        """Keyframe index -> refined 4x4 T_wc."""
        return {k: self.kf_poses[k].copy() for k in self.keyframe_indices}

    def restart(self) -> None:
        """Forget every track and point (relocalisation); keyframe poses and stored frames stay."""
        self.tracks.clear()

    # ----- tracks ------------------------------------------------------------------------------------------
    def refined_positions(self, chained: np.ndarray, gray_now: np.ndarray | None, backward: bool = True
                          ) -> np.ndarray:
        """(n, 2) chained positions of the active tracks re-measured against the latest keyframe that has an image
        (`track_refinement`); NaN where a track slipped. backward=False leaves out the forward-backward check
        (`drop_slipped_tracks` runs it before a keyframe)."""
        if not self.refinement.enabled or gray_now is None or not len(chained):
            return chained
        reference = self._reference_positions()
        if reference is None:
            return chained
        ref, reference_uv = reference
        scale = refinement_scale(gray_now.shape, self.proc)
        refined, slipped = refine_from_reference(self.kf_gray[ref], gray_now, reference_uv, chained, scale,
                                                 self.refinement, backward=backward)
        refined[slipped] = np.nan
        return refined

    def drop_slipped_tracks(self, gray_now: np.ndarray | None) -> None:
        """Before a keyframe observes them: drop the active tracks that fail the forward-backward check against the
        latest keyframe (the check `refined_positions(backward=False)` left out)."""
        if not self.refinement.enabled or gray_now is None or not len(self.tracks):
            return
        reference = self._reference_positions()
        if reference is None:
            return
        ref, reference_uv = reference
        scale = refinement_scale(gray_now.shape, self.proc)
        failed = backward_check(self.kf_gray[ref], gray_now, reference_uv, self.tracks.positions, scale,
                                self.refinement)
        self.tracks.drop(~failed)

    def _reference_positions(self) -> tuple[int, np.ndarray] | None:
        """(latest keyframe with an image, (n, 2) where it saw each of the n active tracks, NaN where it did not), or
        None."""
        refs = [k for k in self.tracks.observations if k in self.kf_gray]
        if not refs:
            return None
        ref = max(refs)
        ids_ref, uv_ref = self.tracks.observations[ref]
        # a table indexed by track id (ids are unique within each array, and below the TrackSet's capacity) in
        # place of np.intersect1d's two sorts every frame: the same position for every id both arrays hold
        seen_at = np.full((len(self.tracks.xyz), 2), np.nan)
        seen_at[ids_ref] = uv_ref
        return ref, seen_at[self.tracks.ids]

    def reacquire_points(self, T_wc: np.ndarray, gray_now: np.ndarray | None, forbidden: np.ndarray | None) -> int:
        """Find map points whose tracks died (an occluding person, a slip) again: each point of the kept keyframes'
        observations that no active track carries is projected with the current pose T_wc and re-measured by LK
        from where its newest keyframe saw it, the projection as the starting guess; where LK agrees (the
        `track_refinement` checks) the track is revived there. Points on HxW `forbidden` pixels (dynamic) are
        skipped. -> number of revived tracks. Without it an occlusion empties the map and forces a monocular
        re-initialisation, which resets the scale."""
        if not self.refinement.enabled or gray_now is None:
            return 0
        tracks = self.tracks
        T_cw = invert(T_wc)
        scale = refinement_scale(gray_now.shape, self.proc)
        revived = 0
        # active tracks flagged by id, in place of np.isin's sorts once per keyframe (the same membership); the
        # revived ones are flagged as they become active
        active = np.zeros(len(tracks.xyz), dtype=bool)
        active[tracks.ids] = True
        for kf in sorted((k for k in tracks.observations if k in self.kf_gray), reverse=True):
            ids, uv_kf = tracks.observations[kf]
            pick = ~active[ids] & tracks.has_point(ids)  # revived ones are active by now
            if not pick.any():
                continue
            ids, uv_kf = ids[pick], uv_kf[pick]
            cam = tracks.xyz[ids] @ T_cw[:3, :3].T + T_cw[:3, 3]
            front = cam[:, 2] > 1e-6
            uv = np.full((len(ids), 2), -1.0)
            uv[front] = cam[front, :2] / cam[front, 2:] * [self.K[0, 0], self.K[1, 1]] + self.K[:2, 2]
            inside = front & (uv[:, 0] >= 0) & (uv[:, 0] <= self.proc.width - 1) & (uv[:, 1] >= 0) & \
                (uv[:, 1] <= self.proc.height - 1)
            if forbidden is not None and inside.any():
                rows = np.rint(uv[inside, 1]).astype(int)
                cols = np.rint(uv[inside, 0]).astype(int)
                inside[np.flatnonzero(inside)[forbidden[rows, cols]]] = False
            if not inside.any():
                continue
            ids, uv_kf, uv = ids[inside], uv_kf[inside], uv[inside]
            measured = np.zeros(len(ids), bool)
            found, _ = refine_from_reference(self.kf_gray[kf], gray_now, uv_kf, uv, scale, self.refinement,
                                             measured)
            tracks.revive(ids[measured], found[measured])
            active[ids[measured]] = True
            revived += int(measured.sum())
        return revived

    def mapped_count(self) -> int:
        return int(self.tracks.has_point(self.tracks.ids).sum())

    def lift_tracks(self, depth: np.ndarray | None, T_wc: np.ndarray, ids: np.ndarray) -> None:
        """Give tracks `ids` a world point from an independent HxW depth (RGB-D / network, metres), where known."""
        if depth is None or self.monocular or not len(ids):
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

    def drop_track_outliers(self, T_wc: np.ndarray, max_px: float = 4.0) -> None:
        """Mapped tracks whose point reprojects further than `max_px` from where they are now slipped: drop them."""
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

    @property
    def thin(self) -> bool:
        """True while fewer map points than `thin_map_below` are tracked (never when it is 0): a fast turn is
        sweeping the map out of view. The tracker then triangulates at every frame and `triangulate_new` accepts
        rays meeting at `thin_map_min_deg`. Why: along a real turning path (TUM fr3 walk_rpy, 1.8 deg per frame
        with 0.3 cm of translation) the map shrank from about 1,050 tracked points to 43-81 in a strip of the view; the
        pose solve on such a strip reads the turn as a sideways translation (its direction 50-80 deg off), and
        with the wrong poses the new tracks never passed the triangulation tests (results/turning_paths.md)."""
        return self.config.thin_map_below > 0 and self.mapped_count() < self.config.thin_map_below

    def refill(self, T_wc: np.ndarray, gray_now: np.ndarray | None, movers: np.ndarray | None) -> None:
        """Between keyframes, at a tracked frame's pose T_wc (monocular): while the map is `thin`, triangulate new
        points at the thin-map angle (`triangulate_new`; at every frame with `triangulate_every_frame`), and look
        again for the map points whose tracks died (`reacquire_points`) below `reacquire_below` tracked points or,
        with `reacquire_when_thin`, while the map is thin. movers: the HxW bool pixels of movers (the grown dynamic
        mask, or None), where no point is revived and, within `thin_map_mask_margin_px`, none is made at the
        smaller angle.

        Why reacquire while thin: people crossing the generator's walking scene thin its map below 400 points
        without any turn. The new points kept it above the 200 where reacquisition starts, so the hidden points of
        older keyframes were never revived: seed 10 held 367 map points after keyframe 136 where it held 803 with
        the rule off, and ATE went 1.05 -> 1.94 cm (results/turning_paths.md)."""
        thin = self.thin  # judged before either adds points: the two refill the same thin map
        if self.config.triangulate_every_frame or thin:
            margin = self.config.thin_map_mask_margin_px
            self.triangulate_new(T_wc, thin, self._near(movers, margin) if thin and margin is not None else None)
        if self.config.reacquire_below > 0 and (self.mapped_count() < self.config.reacquire_below
                                                or (self.config.reacquire_when_thin and thin)):
            self.reacquire_points(T_wc, gray_now, movers)

    @staticmethod
    def _near(mask: np.ndarray | None, margin_px: int) -> np.ndarray | None:
        """The HxW bool `mask` grown by `margin_px` pixels (a square; 0: the mask itself), or None without one."""
        if mask is None or margin_px <= 0:
            return mask
        side = 2 * margin_px + 1
        return cv2.dilate(mask.astype(np.uint8), np.ones((side, side), np.uint8)) > 0

    def triangulate_new(self, T_wc: np.ndarray, thin: bool | None = None,
                        near_movers: np.ndarray | None = None) -> None:
        """Triangulate unmapped tracks between their birth keyframe (the longest baseline they have) and the current
        pose T_wc; kept where both views see the point in front, reproject within 1.5 px and the rays meet at more
        than `triangulation_min_deg` (`thin_map_min_deg` while the map is thin: `thin`, or `self.thin` if None).

        near_movers: HxW bool; tracks on it keep `triangulation_min_deg` even while the map is thin. Why: a mover
        gives its tracks a parallax that a still camera does not give the wall, so the smaller angle admits the
        mover first: on the static camera + person scene (seed 12) 10-12 % of the points the rule mapped lay on the
        person (results/turning_paths.md)."""
        thin = self.thin if thin is None else thin
        min_deg = self.config.thin_map_min_deg if thin else self.config.triangulation_min_deg
        tracks = self.tracks
        ids_now, uv_now = tracks.ids, tracks.positions
        unmapped = ~tracks.has_point(ids_now)
        # tracks beside movers keep the ordinary angle (only matters while it is the larger one)
        beside_movers = (tracks.on_mask(near_movers) if near_movers is not None
                         and min_deg < self.config.triangulation_min_deg else None)
        births = tracks.birth_keyframe[ids_now]
        for kf in np.unique(births[unmapped]):
            if kf < 0 or kf not in self.kf_poses:
                continue
            sel = np.flatnonzero(unmapped & (births == kf))
            if len(sel) < 8:
                continue
            ids, uv_b, uv_c = ids_now[sel], tracks.birth_uv[ids_now[sel]], uv_now[sel]
            T_a = invert(self.kf_poses[kf])
            T_b = invert(T_wc)
            Xw = triangulate(self.K @ T_a[:3], self.K @ T_b[:3], uv_b, uv_c)
            Xa = Xw @ T_a[:3, :3].T + T_a[:3, 3]
            Xb = Xw @ T_b[:3, :3].T + T_b[:3, 3]
            err = np.zeros(len(ids))
            for Xc, uv in ((Xa, uv_b), (Xb, uv_c)):
                proj = Xc[:, :2] / np.maximum(Xc[:, 2:], 1e-9) * [self.K[0, 0], self.K[1, 1]] + self.K[:2, 2]
                err = np.maximum(err, np.linalg.norm(proj - uv, axis=1))
            angle = parallax_deg(Xa, T_b @ invert(T_a))
            good = (Xa[:, 2] > 0) & (Xb[:, 2] > 0) & (err < 1.5) & (angle > min_deg)
            if beside_movers is not None:
                good &= ~beside_movers[sel] | (angle > self.config.triangulation_min_deg)
            tracks.xyz[ids[good]] = Xw[good]

    def point_depth(self, T_wc: np.ndarray, intrinsics: Intrinsics, splat_px: int) -> np.ndarray | None:
        """HxW float32 depth (metres, 0 = unknown) of the map points seen from T_wc at `intrinsics`' size, each a
        square of half-size `splat_px` processing pixels; None before the map has enough points."""
        points = self.tracks.world_points()
        if len(points) < self.config.min_map_points // 2:
            return None
        scale = intrinsics.width / self.proc.width
        return render_point_depth(points, T_wc, intrinsics.K, intrinsics.height, intrinsics.width,
                                  max(0, int(round(splat_px * scale))))

    # ----- keyframe update and bundle adjustment -------------------------------------------------------------
    def keyframe_update(self, index: int, timestamp: float, T_wc: np.ndarray, gray: np.ndarray,
                        refine_gray: np.ndarray | None, depth: np.ndarray | None, forbidden: np.ndarray,
                        cell_px: int, bending: np.ndarray | None = None) -> np.ndarray:
        """Make frame `index` a keyframe: observe, map new points, bundle-adjust, spawn tracks away from the HxW
        `forbidden` pixels (processing-resolution `gray` picks their spots) -> refined T_wc. bending: the frame's
        rolling-shutter bending (3,) rad (`rolling_shutter.refine_pose_bending`), or None; bundle adjustment
        unbends its observations with it."""
        if bending is not None:
            self._kf_bending[index] = np.asarray(bending, dtype=np.float64).copy()
        if self.rolling_shutter_s > 0 and self.frames:
            # the step into this keyframe as tracked (the rolling-shutter correction's rotation rate)
            stamp_before = self.frames[-1][0]
            T_step = invert(T_wc) @ self.frame_pose(-1)
            if timestamp > stamp_before:
                self._kf_incoming[index] = (T_step[:3, :3], timestamp - stamp_before)
        self.add_keyframe(index, T_wc, refine_gray)
        if self.rolling_shutter_s > 0:
            self._kf_slots[index] = len(self.frames)
        self.frames.append((timestamp, index, np.eye(4)))
        self.tracks.observe(index)
        if self.monocular or depth is None:
            self.triangulate_new(T_wc)
        if self.config.bundle_adjustment:
            self.run_bundle_adjustment()
        T_wc = self.kf_poses[index].copy()
        new_ids = self.tracks.spawn(*gray.shape[:2], cell_px, gray, forbidden=forbidden)
        self.lift_tracks(depth, T_wc, new_ids)
        self.tracks.observe(index)
        return T_wc

    def run_bundle_adjustment(self) -> None:
        """Local bundle adjustment over the last `ba_window` keyframes; kept only when it lowered the cost."""
        window = self.keyframe_indices[-self.config.ba_window:]
        if len(window) < 2:
            return
        poses = {k: self.kf_poses[k] for k in window}
        obs = {k: self.tracks.observations[k] for k in window if k in self.tracks.observations}
        # monocular: one fixed keyframe leaves the window's scale free (7-DoF gauge); `ba_fixed_monocular: 2`
        # (the default) holds it: better on the real handheld path, mixed on the smooth ones (conf/tracking/default.yaml)
        n_fixed = max(1, self.config.ba_fixed_monocular) if self.monocular else 1
        fixed = set(window[:min(n_fixed, len(window) - 1)])
        if self.config.ba_birth_anchors:
            self._add_birth_anchors(window, poses, obs, fixed)
        if self.rolling_shutter_s > 0:
            obs = {k: (ids, self._global_shutter(k, uv)) for k, (ids, uv) in obs.items()}
        elif self._kf_bending:
            obs = {k: (ids, self._unbend(k, uv)) for k, (ids, uv) in obs.items()}
        result = local_bundle_adjustment(poses, obs, self.tracks.xyz, self.K, fixed, self.config.ba_huber_px,
                                         self.config.ba_max_points, self.config.ba_iterations, rng=self.rng,
                                         anchors=self.tracks.anchor,
                                         anchor_px_per_m=self.config.ba_anchor_px_per_m)
        if result is None or result.cost_after > result.cost_before:
            return
        for k, T in result.poses_wc.items():
            self.kf_poses[k] = T
        for i, X in result.points.items():
            self.tracks.xyz[i] = X
        if len(result.outlier_ids):
            self.tracks.xyz[result.outlier_ids] = np.nan

    def _unbend(self, kf: int, uv: np.ndarray) -> np.ndarray:
        """(n, 2) observations of keyframe `kf` -> where its middle row would have seen them, with the bending
        the tracker solved for it (`rolling_shutter.unbend`); unchanged for a keyframe without one."""
        bending = self._kf_bending.get(kf)
        return uv if bending is None else unbend(uv, self.K, self.proc.height, bending)

    def _global_shutter(self, kf: int, uv: np.ndarray) -> np.ndarray:
        """(n, 2) observations of keyframe `kf` (processing px) -> where a global shutter would have seen them, with
        the camera's rotation rate around the keyframe from its neighbouring frames (`rolling_shutter.py`)."""
        rate = self._rotation_rate(kf)
        if rate is None:
            return uv
        R, dt = rate
        return correct_rolling_shutter(uv, self.K, self.proc.height, R, self.rolling_shutter_s, dt)

    def _rotation_rate(self, kf: int) -> tuple[np.ndarray, float] | None:
        """The camera's rotation around keyframe `kf`: (R_c1_c0 over the interval, interval s), from the frame
        before it to the frame after it where that one exists (a central difference: a hand's shake turns within a
        frame interval), else from the frame before; None for a keyframe made without a tracked frame before it.

        Both halves are relative motions as tracked (the step into the keyframe, kept when it was made, and the
        step out of it, which the next frame stores relative to it): frame poses anchored to different keyframes
        would add the difference between those keyframes' bundle-adjustment corrections."""
        incoming = self._kf_incoming.get(kf)
        if incoming is None:
            return None
        R_in, dt_in = incoming
        slot = self._kf_slots.get(kf)
        if slot is not None and slot + 1 < len(self.frames) and self.frames[slot + 1][1] == kf:
            stamp_next, _, rel = self.frames[slot + 1]
            dt_out = stamp_next - self.frames[slot][0]
            if dt_out > 0:
                # rel = T_kf^-1 T_wc(next): points of the keyframe's camera in the next one's are rel^-1
                return rel[:3, :3].T @ R_in, dt_in + dt_out
        return R_in, dt_in

    def _add_birth_anchors(self, window: list[int], poses: dict, obs: dict, fixed: set[int]) -> None:
        """Add, as fixed views, the keyframes older than the window where the window's points were first seen, with
        those first observations (ORB-SLAM holds the keyframes outside its local window that see its points fixed in
        the same way): the window's points stay tied to the older map, so its scale cannot drift freely from one
        window to the next. Edits `poses`, `obs` and `fixed` in place."""
        tracks = self.tracks
        seen = [obs[k][0] for k in obs]
        if not seen:
            return
        ids = np.unique(np.concatenate(seen))
        ids = ids[tracks.has_point(ids)]
        births = tracks.birth_keyframe[ids]
        for kf in np.unique(births):
            if kf < 0 or kf in poses or kf not in self.kf_poses:
                continue
            born = ids[births == kf]
            poses[int(kf)] = self.kf_poses[kf]
            obs[int(kf)] = (born, tracks.birth_uv[born])
            fixed.add(int(kf))
