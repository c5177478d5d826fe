"""Monocular two-view initialisation: relative pose from the essential matrix and triangulated points.

Used when no depth exists yet (monocular start, or re-initialisation after tracking loss): static flow tracks
between a reference frame and the current frame give E (RANSAC), `recoverPose` its rotation and translation
direction, and triangulation the points; the scale is fixed by the caller (median depth = 1 at the very start).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from dy3dgs.geometry import invert


@dataclass
class TwoViewResult:
    """T_c1_c0: 4x4 with unit-norm translation; points0: (n, 3) triangulated points in camera-0 coordinates of the
    correspondences flagged in `good` (n = good.sum()); good: (m,) bool over the input correspondences;
    parallax_deg: median triangulation angle of the good points."""

    T_c1_c0: np.ndarray
    points0: np.ndarray
    good: np.ndarray
    parallax_deg: float


def triangulate(P0: np.ndarray, P1: np.ndarray, uv0: np.ndarray, uv1: np.ndarray) -> np.ndarray:
    """3x4 projection matrices and (n, 2) pixels -> (n, 3) points (linear DLT, OpenCV)."""
    X = cv2.triangulatePoints(P0, P1, uv0.T.astype(np.float64), uv1.T.astype(np.float64))
    w = np.where(np.abs(X[3]) < 1e-12, 1e-12, X[3])
    return (X[:3] / w).T


def parallax_deg(points0: np.ndarray, T_c1_c0: np.ndarray) -> np.ndarray:
    """Angle in degrees between the rays from the two camera centres to each (n, 3) camera-0 point."""
    c1 = -T_c1_c0[:3, :3].T @ T_c1_c0[:3, 3]
    a = points0 / np.maximum(np.linalg.norm(points0, axis=1, keepdims=True), 1e-12)
    b = points0 - c1
    b = b / np.maximum(np.linalg.norm(b, axis=1, keepdims=True), 1e-12)
    return np.degrees(np.arccos(np.clip((a * b).sum(axis=1), -1.0, 1.0)))


def essential_pose(p0: np.ndarray, p1: np.ndarray, K: np.ndarray, ransac_px: float):
    """Relative pose from the essential matrix of (m, 2) float64 correspondences -> (count, R, t, (m, 1) mask of
    the points in front of both cameras) or None.

    With a short baseline one RANSAC run is a lottery: near-degenerate essential matrices (close to a pure
    rotation) explain most points within a pixel, and the pose they decompose into puts only a few points in front
    of both cameras. So three hypotheses are drawn (RANSAC at `ransac_px` and at half of it, MAGSAC++) and the one
    whose decomposition keeps the most points in front of both cameras wins: the true motion is the one the
    whole static scene agrees with."""
    best = None
    for method, threshold in ((cv2.RANSAC, ransac_px), (cv2.RANSAC, 0.5 * ransac_px), (cv2.USAC_MAGSAC, ransac_px)):
        E, inl = cv2.findEssentialMat(p0, p1, K, method, 0.999, threshold)
        if E is None or E.shape != (3, 3) or inl is None or not inl.any():
            continue
        count, R, t, pose_inl = cv2.recoverPose(E, p0, p1, K, mask=inl.copy())
        if best is None or count > best[0]:
            best = (int(count), R, t, pose_inl)
    return best


def direction_spread_deg(T_c1_c0: np.ndarray, p0: np.ndarray, p1: np.ndarray, K: np.ndarray,
                         ransac_px: float, seed: int = 0) -> float:
    """How well the (m, 2) inlier correspondences determine the translation direction of `T_c1_c0`: the
    largest angle (degrees) between it and the direction that each half of them alone gives (a random split,
    `seed`), or 180 when a half gives no pose. With a short baseline among noisy or moving tracks the direction
    is a guess that a handful of points decide (measured: inits 30-96 degrees off the true direction on the
    walking scene, from which bundle adjustment did not recover); two halves of the same static scene then
    disagree, where a well-conditioned start has them agree within a few degrees."""
    order = np.random.default_rng(seed).permutation(len(p0))
    t = T_c1_c0[:3, 3] / max(np.linalg.norm(T_c1_c0[:3, 3]), 1e-12)
    worst = 0.0
    for half in (order[: len(order) // 2], order[len(order) // 2:]):
        solved = essential_pose(p0[half], p1[half], K, ransac_px)
        if solved is None:
            return 180.0
        t_half = solved[2].ravel() / max(np.linalg.norm(solved[2]), 1e-12)
        worst = max(worst, float(np.degrees(np.arccos(np.clip(t_half @ t, -1.0, 1.0)))))
    return worst


def two_view_initialise(uv0: np.ndarray, uv1: np.ndarray, K: np.ndarray, ransac_px: float = 1.0,
                        min_points: int = 60, min_parallax_deg: float = 1.0,
                        max_reprojection_px: float = 2.0,
                        max_direction_spread_deg: float | None = None) -> TwoViewResult | None:
    """(m, 2) pixels in frames 0 and 1 -> TwoViewResult, or None when the geometry is too weak (few inliers,
    too little parallax, e.g. a pure rotation, or - with `max_direction_spread_deg` - a translation direction
    that halves of the inliers disagree on by more than that: `direction_spread_deg`)."""
    if len(uv0) < min_points:
        return None
    p0, p1 = uv0.astype(np.float64), uv1.astype(np.float64)
    best = essential_pose(p0, p1, K, ransac_px)
    if best is None or best[0] < min_points:
        return None
    count, R, t, pose_inl = best
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t.ravel() / max(np.linalg.norm(t), 1e-12)
    P0 = K @ np.eye(3, 4)
    P1 = K @ T[:3]
    X0 = triangulate(P0, P1, p0, p1)
    X1 = X0 @ T[:3, :3].T + T[:3, 3]
    proj0 = X0[:, :2] / np.maximum(X0[:, 2:], 1e-9) * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
    proj1 = X1[:, :2] / np.maximum(X1[:, 2:], 1e-9) * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
    err = np.maximum(np.linalg.norm(proj0 - p0, axis=1), np.linalg.norm(proj1 - p1, axis=1))
    angles = parallax_deg(X0, T)
    good = (pose_inl.ravel() > 0) & (X0[:, 2] > 0) & (X1[:, 2] > 0) & (err < max_reprojection_px) & (angles > 0.1)
    if good.sum() < min_points:
        return None
    median_parallax = float(np.median(angles[good]))
    if median_parallax < min_parallax_deg:
        return None
    T, points = refine_two_view(T, X0[good], p0[good], p1[good], K)
    if max_direction_spread_deg is not None and \
            direction_spread_deg(T, p0[good], p1[good], K, ransac_px) > max_direction_spread_deg:
        return None
    return TwoViewResult(T, points, good, median_parallax)


def refine_two_view(T_c1_c0: np.ndarray, points0: np.ndarray, uv0: np.ndarray, uv1: np.ndarray,
                    K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two-view bundle adjustment (frame 0 fixed, Huber loss): the essential matrix of the best RANSAC sample
    is only as good as its five points; all inliers refine it. -> (T_c1_c0 with unit translation, (n, 3) points
    in camera-0 coordinates at that scale)."""
    from dy3dgs.tracking.bundle_adjustment import local_bundle_adjustment

    n = len(points0)
    ids = np.arange(n)
    xyz = points0.copy()
    result = local_bundle_adjustment({0: np.eye(4), 1: invert(T_c1_c0)}, {0: (ids, uv0), 1: (ids, uv1)}, xyz, K,
                                     fixed={0}, huber_px=1.0, max_points=n, max_nfev=20)
    if result is None or result.cost_after > result.cost_before:
        return T_c1_c0, points0
    T = invert(result.poses_wc[1])
    refined = np.array([result.points[i] for i in range(n)])
    norm = max(float(np.linalg.norm(T[:3, 3])), 1e-12)
    T[:3, 3] /= norm
    return T, refined / norm
