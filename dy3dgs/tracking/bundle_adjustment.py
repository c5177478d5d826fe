"""Local bundle adjustment over a window of keyframes on the static map points.

Unknowns: the world-to-camera poses of the window's free keyframes (left increments delta = (rho, omega),
T_cw <- exp(delta) T_cw) and the world points observed in at least two of the window's keyframes. Residuals:
reprojection errors in pixels with a Huber loss (robust to the tracks that slipped onto a moving object or an
occlusion boundary). The oldest keyframe is held fixed (gauge). The solver is Levenberg-Marquardt on iteratively
reweighted (Huber) normal equations with analytic Jacobian blocks, the points eliminated by the Schur complement
(summed in compiled loops: `normal_equations.bundle_damped_step`):
a window of a few keyframes and hundreds of points costs a few milliseconds per iteration. (scipy's `least_squares(method="trf",
loss="huber")` stalled far from the minimum on these problems - its trust region collapses on the scale gauge
of a monocular window - where plain damped Gauss-Newton converges in two or three steps.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dy3dgs.geometry import invert, se3_exp
from dy3dgs.tracking.normal_equations import bundle_damped_step, bundle_residuals


@dataclass
class BundleResult:
    """poses_wc: refined camera-to-world poses of every keyframe in the window; points: id -> refined world
    point (only the points that took part); cost_before / cost_after: robust cost in pixels^2; outlier_ids: ids
    with a final reprojection error above `outlier_px` in some observation (to be dropped)."""

    poses_wc: dict[int, np.ndarray]
    points: dict[int, np.ndarray]
    cost_before: float
    cost_after: float
    outlier_ids: np.ndarray


def local_bundle_adjustment(poses_wc: dict[int, np.ndarray], observations: dict[int, tuple[np.ndarray, np.ndarray]],
                            xyz: np.ndarray, K: np.ndarray, fixed: set[int], huber_px: float = 1.5,
                            max_points: int = 800, max_nfev: int = 10, outlier_px: float = 4.0,
                            rng: np.random.Generator | None = None, anchors: np.ndarray | None = None,
                            anchor_px_per_m: float = 0.0) -> BundleResult | None:
    """Refine keyframe poses and points.

    poses_wc: keyframe -> 4x4 T_wc; observations: keyframe -> ((n,) track ids, (n, 2) pixels); xyz: (capacity, 3)
    world points by track id (NaN = none); fixed: keyframes held constant. -> BundleResult, or None when there
    is nothing to adjust (fewer than two keyframes or points)."""
    frames = sorted(poses_wc)
    free = [f for f in frames if f not in fixed]
    if len(frames) < 2 or not free:
        return None
    rng = rng or np.random.default_rng(0)
    obs_f, obs_id, obs_uv = [], [], []
    for f in frames:
        ids, uv = observations.get(f, (np.zeros(0, np.int64), np.zeros((0, 2))))
        has = np.isfinite(xyz[ids, 0]) if len(ids) else np.zeros(0, bool)
        obs_f.append(np.full(has.sum(), f))
        obs_id.append(ids[has])
        obs_uv.append(uv[has])
    obs_f, obs_id, obs_uv = np.concatenate(obs_f), np.concatenate(obs_id), np.concatenate(obs_uv)
    uniq, counts = np.unique(obs_id, return_counts=True)
    multi = uniq[counts >= 2]
    if len(multi) < 10:
        return None
    if len(multi) > max_points:
        multi = np.sort(rng.choice(multi, max_points, replace=False))
    keep = np.isin(obs_id, multi)
    obs_f, obs_id, obs_uv = obs_f[keep], obs_id[keep], obs_uv[keep]
    point_index = np.searchsorted(multi, obs_id)
    pose_slot = {f: i for i, f in enumerate(free)}
    frame_index = np.searchsorted(np.array(frames), obs_f)
    obs_slot = np.array([pose_slot.get(f, -1) for f in frames])[frame_index]
    T_cw0 = {f: invert(poses_wc[f]) for f in frames}
    T_cw_stack = np.stack([T_cw0[f] for f in frames])
    n_pose, n_pts, n_obs = len(free), len(multi), len(obs_f)
    x0 = np.concatenate([np.zeros(6 * n_pose), xyz[multi].ravel()])
    if anchors is not None and anchor_px_per_m > 0:
        anchor_xyz = anchors[multi]
        has_anchor = np.isfinite(anchor_xyz[:, 0])
        anchor_xyz = np.where(has_anchor[:, None], anchor_xyz, 0.0)
        anchor_w = np.where(has_anchor, anchor_px_per_m, 0.0)
    else:
        anchor_xyz, anchor_w = np.zeros((len(multi), 3)), np.zeros(len(multi))
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]

    # a pose's rotation and translation are composed once per keyframe, not once per observation
    frame_of_slot = np.array([frames.index(f) for f in free], dtype=np.int64)  # each free pose's row in frames
    R_frame0, t_frame0 = T_cw_stack[:, :3, :3], T_cw_stack[:, :3, 3]
    # per-point sums run over the observations sorted by point (every point has two or more of them)
    by_point = np.argsort(point_index, kind="stable")
    point_starts = np.r_[np.flatnonzero(np.r_[True, np.diff(point_index[by_point]) != 0]), n_obs]
    frame_index, point_index = frame_index.astype(np.int64), point_index.astype(np.int64)
    obs_slot, obs_uv = obs_slot.astype(np.int64), np.ascontiguousarray(obs_uv, dtype=np.float64)

    def unpack(x):
        """Parameters -> ((n_frames, 3, 3) R and (n_frames, 3) t world -> camera, (n_pts, 3) points, the free
        poses' (n_pose, 4, 4) increments)."""
        deltas = x[: 6 * n_pose].reshape(n_pose, 6)
        pts = np.ascontiguousarray(x[6 * n_pose:].reshape(n_pts, 3))
        incs = np.stack([se3_exp(d) for d in deltas]) if n_pose else np.zeros((0, 4, 4))
        R_frame, t_frame = R_frame0.copy(), t_frame0.copy()
        if n_pose:
            R_frame[frame_of_slot] = incs[:, :3, :3] @ R_frame0[frame_of_slot]
            t_frame[frame_of_slot] = (np.einsum("nij,nj->ni", incs[:, :3, :3], t_frame0[frame_of_slot])
                                      + incs[:, :3, 3])
        return R_frame, t_frame, pts, incs

    def residuals(x):
        R_frame, t_frame, pts, _ = unpack(x)
        return bundle_residuals(R_frame, t_frame, pts, frame_index, point_index, obs_uv, fx, fy, cx, cy)

    def robust_cost(r, x):
        e = np.abs(r)
        prior = anchor_w[:, None] * (x[6 * n_pose:].reshape(n_pts, 3) - anchor_xyz)
        return float(np.where(e <= huber_px, 0.5 * e**2, huber_px * (e - 0.5 * huber_px)).sum()
                     + 0.5 * (prior**2).sum())

    def damped_step(x, r, damping):
        """Levenberg-Marquardt step of the Huber-reweighted normal equations, points eliminated by the Schur
        complement (their 3x3 blocks are independent), so only a 6 x free-poses system is solved densely
        (`normal_equations.bundle_damped_step`)."""
        R_frame, t_frame, pts, _ = unpack(x)
        return bundle_damped_step(R_frame, t_frame, pts, frame_index, point_index, obs_slot, by_point,
                                  point_starts, r, damping, huber_px, fx, fy, anchor_w, anchor_xyz, n_pose)

    r0 = residuals(x0)
    x, r, cost = x0, r0, robust_cost(r0, x0)
    damping = 1e-4
    for _ in range(max_nfev):
        step = damped_step(x, r, damping)
        if not np.isfinite(step).all():
            break
        x_new = x + step
        r_new = residuals(x_new)
        cost_new = robust_cost(r_new, x_new)
        if cost_new < cost:
            converged = cost - cost_new < 1e-6 * cost
            x, r, cost = x_new, r_new, cost_new
            damping = max(damping / 10, 1e-7)
            if converged:
                break
        else:
            damping *= 10
            if damping > 1e4:
                break
    if not np.isfinite(x).all():
        return None
    _, _, _, incs = unpack(x)
    refined = {f: poses_wc[f].copy() for f in frames}
    for f, i in pose_slot.items():
        refined[f] = invert(incs[i] @ T_cw0[f])
    pts = x[6 * n_pose:].reshape(n_pts, 3)
    err = np.linalg.norm(r.reshape(-1, 2), axis=1)
    bad_obs = err > outlier_px
    outliers = np.unique(multi[point_index[bad_obs]])
    return BundleResult(refined, {int(i): pts[j] for j, i in enumerate(multi)}, robust_cost(r0, x0), cost, outliers)
