"""The pose-update interface (`pose=`) and the robust two-frame solver the strategies share.

A `PoseEstimator` takes the flow from frame t-1 to t, the depth of frame t-1 and the static-pixel mask and returns
the relative pose T_c1_c0 (frame t-1 camera coordinates -> frame t camera coordinates). The tracker runs it
`rounds` times per frame, re-segmenting in between with `threshold_scale(round)` (1 round: single pass).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import cv2
import numpy as np

from dy3dgs.geometry import invert, se3_exp, so3_log
from dy3dgs.masks.base import sample_grid
from dy3dgs.tracking.normal_equations import pose_huber_system


@dataclass
class PoseInputs:
    """flow: HxWx2 float32 (t-1 -> t); depth0: HxW float32 metres of frame t-1 (0 = unknown) or None;
    static: HxW bool, True = usable for tracking (not dynamic); K: 3x3 at this resolution; rgb0, rgb1: HxWx3 uint8;
    T_c1_c0_prior: 4x4 guess (e.g. constant velocity) or None;
    constant_velocity: 4x4 the previous frame's relative motion (the centre of a motion prior, `MotionPrior`), or None;
    map_points, map_pixels: (n, 3) static map points in frame t-1 camera coordinates and (n, 2) where their
    flow-chained tracks are in frame t, or None - long-baseline correspondences (the point was observed at its
    keyframe), which keep frame-to-frame errors from accumulating between keyframes."""

    flow: np.ndarray
    depth0: np.ndarray | None
    static: np.ndarray
    K: np.ndarray
    rgb0: np.ndarray | None = None
    rgb1: np.ndarray | None = None
    T_c1_c0_prior: np.ndarray | None = None
    map_points: np.ndarray | None = None
    map_pixels: np.ndarray | None = None
    constant_velocity: np.ndarray | None = None


@dataclass
class MotionPrior:
    """A Gaussian prior on a relative pose, beside its reprojection errors: the solve then minimises
    sum_i Huber(|r_i| px) + |dt|^2 / translation_sigma^2 + |dw|^2 / rotation_sigma^2, where (dt, dw) is the
    departure of T_c1_c0 from `centre` (the constant-velocity prediction: the change of velocity, in the points'
    length units and radians). A sigma is the departure that costs as much as one point one pixel off; inf = no
    prior on that part.

    Why: between close frames a sideways translation and a turn move the pixels nearly alike, and the solve trades
    one for the other, frame by frame, where the image (a rolling shutter, noise) gives it a reason. A handheld
    camera's centre hardly accelerates from one frame to the next, its orientation does; a prior on the
    translation's change takes the traded part out of the centre and leaves the rotation to the pixels."""

    centre: np.ndarray
    translation_sigma: float
    rotation_sigma: float = float("inf")

    def information(self) -> np.ndarray:
        """6x6 diagonal information in (rho, omega) order."""
        return np.diag([1.0 / self.translation_sigma ** 2] * 3 + [1.0 / self.rotation_sigma ** 2] * 3)

    def residual(self, T: np.ndarray) -> np.ndarray:
        """(6,) departure (dt, dw) of 4x4 T from the centre, in the left-perturbation coordinates of
        `refine_pose_huber` (T <- exp(delta) T moves it by delta, to first order)."""
        E = T @ invert(self.centre)
        return np.concatenate([E[:3, 3], so3_log(E[:3, :3])])


@dataclass
class PoseResult:
    """T_c1_c0: 4x4 float64; inlier_ratio: inliers / correspondences used (0 when none); ok: False when the solve
    failed or is not trustworthy (too few inliers, degenerate) - T_c1_c0 is then the prior (or identity)."""

    T_c1_c0: np.ndarray
    inlier_ratio: float
    ok: bool
    inliers: int = 0


class PoseEstimator(ABC):
    """Relative camera pose between consecutive frames from static flow correspondences and depth."""

    rounds: int = 1

    def threshold_scale(self, round_index: int) -> float:
        """Mask threshold multiplier for round `round_index` (0-based) of the alternation."""
        return 1.0

    @abstractmethod
    def __call__(self, inputs: PoseInputs) -> PoseResult:
        """inputs -> relative pose of frame t w.r.t. frame t-1."""


def flow_correspondences(flow: np.ndarray, depth0: np.ndarray, usable: np.ndarray, K: np.ndarray,
                         step: int, max_points: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """3D points of frame t-1 and their flow targets in frame t on a pixel grid.

    HxWx2 flow, HxW depth0 (metres, 0 = unknown), HxW bool usable, 3x3 K -> ((n, 3) float64 camera-0 points,
    (n, 2) float64 pixels in frame t); at most `max_points`, randomly thinned."""
    h, w = depth0.shape
    rows, cols = sample_grid(h, w, step)
    d = depth0[rows, cols]
    keep = (d > 0) & usable[rows, cols]
    rows, cols, d = rows[keep], cols[keep], d[keep]
    target = np.stack([cols, rows], axis=1) + flow[rows, cols].astype(np.float64)
    inside = (target[:, 0] >= 0) & (target[:, 0] <= w - 1) & (target[:, 1] >= 0) & (target[:, 1] <= h - 1)
    rows, cols, d, target = rows[inside], cols[inside], d[inside], target[inside]
    if len(rows) > max_points:
        pick = rng.choice(len(rows), max_points, replace=False)
        rows, cols, d, target = rows[pick], cols[pick], d[pick], target[pick]
    x = (cols - K[0, 2]) / K[0, 0] * d
    y = (rows - K[1, 2]) / K[1, 1] * d
    return np.stack([x, y, d], axis=1).astype(np.float64), target


def reprojection(T: np.ndarray, points: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) points through 4x4 T and K -> ((n, 2) pixels, (n, 3) transformed points)."""
    Y = points @ T[:3, :3].T + T[:3, 3]
    z = np.where(np.abs(Y[:, 2]) < 1e-9, 1e-9, Y[:, 2])
    uv = np.stack([K[0, 0] * Y[:, 0] / z + K[0, 2], K[1, 1] * Y[:, 1] / z + K[1, 2]], axis=1)
    return uv, Y


def msac_cost(T: np.ndarray, points: np.ndarray, pixels: np.ndarray, K: np.ndarray, threshold_px: float) -> float:
    """Mean truncated squared reprojection error (MSAC) of 4x4 T on (n, 3) camera-0 points and (n, 2) frame-1
    pixels, in units of `threshold_px` squared (0 = perfect, 1 = nothing explained); points behind the camera
    count as unexplained."""
    uv, Y = reprojection(T, points, K)
    err2 = ((uv - pixels) ** 2).sum(axis=1) / threshold_px ** 2
    err2 = np.where(Y[:, 2] > 0, np.minimum(err2, 1.0), 1.0)
    return float(err2.mean()) if len(err2) else 1.0


def tightest_explanation(candidates, points: np.ndarray, pixels: np.ndarray, K: np.ndarray,
                         threshold_px: float) -> np.ndarray:
    """The candidate 4x4 motion (camera-0 -> camera-1) with the least MSAC cost at `threshold_px` on (n, 3)
    camera-0 points and their (n, 2) frame-1 pixels; the first candidate wins ties.

    Meant for a tight threshold (a fraction of a pixel), to judge hypotheses RANSAC found at a loose one. RANSAC
    keeps the motion with the most points within its threshold. With a near-still camera and a mover close to it
    (a person at 0.5 m before a wall at 4.5 m) a small camera translation moves the mover's pixels a lot and the
    wall's hardly at all, so a wrong motion keeps the wall within a pixel while absorbing the mover and wins the
    count. The static wall fits the true motion to a tenth of a pixel, which a quarter-pixel threshold sees
    (measured on such a sequence: at 1 px, and averaged over 1/4, 1/2 and 1 px, the wrong motion still won)."""
    costs = [msac_cost(T, points, pixels, K, threshold_px) for T in candidates]
    return candidates[int(np.argmin(costs))]


def refine_pose_tight(T: np.ndarray, points: np.ndarray, pixels: np.ndarray, K: np.ndarray, threshold_px: float,
                      rounds: int = 6, iterations: int = 10, min_points: int = 30) -> np.ndarray:
    """Re-fit 4x4 T (camera-0 -> camera-1) on the correspondences it explains to `threshold_px`, Huber-weighted at
    that threshold (`iterations` Gauss-Newton steps), `rounds` times; kept only when it lowers the MSAC cost at `threshold_px`.

    Why: a motion fitted at a pixel's tolerance is pulled by everything within that pixel - a slow mover, or a
    mover's flow bleeding into the static background. Between close frames translation and rotation trade
    against each other (sideways translation against a turn), so the pull shows as centimetres of translation at a
    few tenths of a pixel of residual (measured: box tuning seed 10, RGB-D, frame 1: 2.3 cm sideways where the
    truth moved 0.3 cm; a quarter-pixel re-fit comes within 0.3 cm of it; it needs the 6 x 10 steps: the valley is flat and the gate
    sheds the pulling points only gradually, 3 x 3 stayed at 2.0 cm). (n, 3) points, (n, 2) pixels."""
    best, best_cost = T, msac_cost(T, points, pixels, K, threshold_px)
    current = T
    for _ in range(rounds):
        uv, Y = reprojection(current, points, K)
        close = (np.linalg.norm(uv - pixels, axis=1) < 2.0 * threshold_px) & (Y[:, 2] > 0)
        if close.sum() < min_points:
            break
        current = refine_pose_huber(current, points[close], pixels[close], K, threshold_px, iterations)
        cost = msac_cost(current, points, pixels, K, threshold_px)
        if cost < best_cost:
            best, best_cost = current, cost
    return best


def pose_jacobian_rows(Y: np.ndarray, fx: float, fy: float) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) camera points (z > 0) -> ((n, 6) d u / d delta, (n, 6) d v / d delta) of their pixels under a left
    pose perturbation T <- exp(delta) T, delta = (rho, omega): d(u,v)/dY @ dY/d(delta) with dY/d(rho) = I,
    dY/d(omega) = -[Y]x. One row block per image axis: two (6, n) @ (n, 6) products build the normal equations,
    ~0.6x the time of one (n, 2, 6) einsum (n = 900)."""
    inv_z = 1.0 / Y[:, 2]
    xz, yz = Y[:, 0] * inv_z, Y[:, 1] * inv_z
    Ju = np.empty((len(inv_z), 6))
    Jv = np.empty((len(inv_z), 6))
    Ju[:, 0], Ju[:, 1], Ju[:, 2] = fx * inv_z, 0.0, -fx * xz * inv_z
    Ju[:, 3], Ju[:, 4], Ju[:, 5] = -fx * xz * yz, fx * (1 + xz * xz), -fx * yz
    Jv[:, 0], Jv[:, 1], Jv[:, 2] = 0.0, fy * inv_z, -fy * yz * inv_z
    Jv[:, 3], Jv[:, 4], Jv[:, 5] = -fy * (1 + yz * yz), fy * xz * yz, fy * xz
    return Ju, Jv


def refine_pose_huber(T: np.ndarray, points: np.ndarray, pixels: np.ndarray, K: np.ndarray,
                      huber_px: float, iterations: int = 6, prior: MotionPrior | None = None) -> np.ndarray:
    """Gauss-Newton on the reprojection error with Huber weights (iteratively reweighted least squares), plus the
    motion prior's quadratic term where one is given.

    4x4 initial T (camera-0 points -> camera-1), (n, 3) points, (n, 2) observed pixels -> refined 4x4 T.
    Left perturbation T <- exp(delta) T, delta = (rho, omega)."""
    T = T.copy()
    points = np.ascontiguousarray(points, dtype=np.float64)
    pixels = np.ascontiguousarray(pixels, dtype=np.float64)
    fx, fy, cx, cy = float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])
    W = prior.information() if prior is not None else None
    for _ in range(iterations):
        H, g, n_front = pose_huber_system(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]), points,
                                          pixels, fx, fy, cx, cy, float(huber_px))
        if n_front < 6:
            break
        if prior is not None:
            H = H + W
            g = g + W @ prior.residual(T)
        delta = -np.linalg.solve(H, g)
        T = se3_exp(delta) @ T
        if np.linalg.norm(delta) < 1e-7:
            break
    return T


def solve_pnp_robust(points: np.ndarray, pixels: np.ndarray, K: np.ndarray, prior: np.ndarray | None,
                     ransac_px: float, iterations: int, min_inliers: int, min_inlier_ratio: float,
                     huber_px: float, motion_prior: MotionPrior | None = None) -> PoseResult:
    """PnP-RANSAC (OpenCV, seeded with the prior when given) then Huber IRLS refinement on the inliers, with
    `motion_prior`'s term where given (RANSAC's choice of inliers stays the pixels' alone).

    (n, 3) camera-0 points, (n, 2) frame-1 pixels -> PoseResult (T_c1_c0 = prior or identity when it fails)."""
    fallback = prior.copy() if prior is not None else np.eye(4)
    n = len(points)
    if n < max(6, min_inliers):
        return PoseResult(fallback, 0.0, False, 0)
    rvec = tvec = None
    use_guess = prior is not None
    if use_guess:
        rvec, _ = cv2.Rodrigues(prior[:3, :3])
        tvec = prior[:3, 3].reshape(3, 1).copy()
    try:
        ok, rvec, tvec, inl = cv2.solvePnPRansac(
            points, pixels, K, None, rvec=rvec, tvec=tvec, useExtrinsicGuess=use_guess,
            iterationsCount=iterations, reprojectionError=ransac_px, confidence=0.999,
            flags=cv2.SOLVEPNP_ITERATIVE if use_guess else cv2.SOLVEPNP_EPNP)
    except cv2.error:
        ok, inl = False, None
    if not ok or inl is None or len(inl) < 6:
        return PoseResult(fallback, 0.0, False, 0)
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = tvec.ravel()
    inl = inl.ravel()
    T = refine_pose_huber(T, points[inl], pixels[inl], K, huber_px, prior=motion_prior)
    uv, Y = reprojection(T, points, K)
    err = np.linalg.norm(uv - pixels, axis=1)
    inliers = (err < ransac_px) & (Y[:, 2] > 0)
    count = int(inliers.sum())
    ratio = count / n
    good = bool(np.isfinite(T).all() and count >= min_inliers and ratio >= min_inlier_ratio)
    return PoseResult(T if good else fallback, ratio, good, count)
