"""Rolling-shutter correction of image observations: where a global-shutter camera at the frame's instant would
have seen them.

A rolling-shutter sensor reads its rows top to bottom over `readout_s`. The middle row sees the frame's instant
(its timestamp); row v is read tau(v) = (v / (H - 1) - 1/2) * readout_s later. A camera turning at angular
velocity w therefore bends every frame: the point seen at row v was seen by the camera rotated by exp(w tau(v)).
Over a readout of 20 ms a hand's shake (~0.07 rad/s) turns the camera by about 0.04 degrees, a few tenths of a
pixel at the processing resolution, and the error is different in every frame.

The correction here is rotation-only (a camera's translation over 20 ms moves near points by far less) and
first-order in time: the rotation over the readout is the fraction tau / frame_dt of the frame-to-frame rotation
(the constant-velocity prior of the pose solve). Only the geometry uses corrected positions; LK keeps measuring
raw image positions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dy3dgs.geometry import se3_exp, so3_log
from dy3dgs.tracking.normal_equations import bending_huber_cost, bending_huber_system


def correct_rolling_shutter(uv: np.ndarray, K: np.ndarray, height: int, R_c1_c0: np.ndarray, readout_s: float,
                            frame_dt_s: float) -> np.ndarray:
    """(n, 2) pixel positions observed by a rolling shutter -> (n, 2) positions a global shutter at the frame's
    instant would see, float64.

    K: 3x3 intrinsics of those pixels; height: image rows (the readout spans rows 0..height-1); R_c1_c0: the
    camera's rotation over one frame interval (points from the previous camera to this one, X_c1 = R X_c0);
    readout_s: top-to-bottom readout time (s; 0 returns uv unchanged); frame_dt_s: the frame interval (s)."""
    uv = np.asarray(uv, dtype=np.float64)
    if readout_s <= 0 or len(uv) == 0:
        return uv.copy()
    if frame_dt_s <= 0:
        raise ValueError(f"frame_dt_s={frame_dt_s} must be > 0")
    w_per_frame = so3_log(R_c1_c0)  # rotation vector over one frame (rad)
    if not np.isfinite(w_per_frame).all() or float(np.linalg.norm(w_per_frame)) < 1e-12:
        return uv.copy()
    # at constant velocity the readout turns the points by its share of the frame interval's rotation
    return unbend(uv, K, height, w_per_frame, readout_s / frame_dt_s)


def row_fraction(v: np.ndarray, height: int) -> np.ndarray:
    """(n,) pixel rows -> (n,) fraction of the readout between the middle row and each row, in [-1/2, 1/2]."""
    return np.asarray(v, dtype=np.float64) / max(height - 1, 1) - 0.5


def unbend(uv: np.ndarray, K: np.ndarray, height: int, bending: np.ndarray, share: float = 1.0) -> np.ndarray:
    """(n, 2) pixel positions seen by a rolling shutter -> (n, 2) positions at the middle row's instant, float64.

    bending: (3,) rotation vector (rad) the scene's points turn by in camera coordinates over the whole readout,
    top row to bottom row, times `share` (`refine_pose_bending` estimates it, share 1; `correct_rolling_shutter`
    passes a frame interval's rotation and the readout's share of that interval). First order, rotation only."""
    uv = np.asarray(uv, dtype=np.float64)
    bending = np.asarray(bending, dtype=np.float64)
    if len(uv) == 0 or not np.isfinite(bending).all() or float(np.abs(bending).max()) < 1e-12:
        return uv.copy()
    fraction = row_fraction(uv[:, 1], height) * share
    rays = np.concatenate([uv, np.ones((len(uv), 1))], axis=1) @ np.linalg.inv(K).T
    # X_row = R_f X_mid with R_f = exp(f b): the mid-row camera sees R_f^T X_row. For the small angles involved
    # R_f^T x ~ x - f (b x x), one cross product per point instead of one matrix exponential
    corrected = rays - fraction[:, None] * np.cross(bending[None, :], rays)
    z = np.where(np.abs(corrected[:, 2]) < 1e-12, 1e-12, corrected[:, 2])
    return ((corrected / z[:, None]) @ K.T)[:, :2]


@dataclass
class BendingSolve:
    """T_c1_c0: 4x4 pose of the frame's middle row; bending: (3,) rad over the readout (`unbend`'s argument);
    significance: the fit's gain from the bending, in units of its residual variance - about chi-square with 3
    degrees of freedom where the frame has no bending to see (16 is its 0.1 % tail)."""

    T_c1_c0: np.ndarray
    bending: np.ndarray
    significance: float


def refine_pose_bending(T: np.ndarray, points: np.ndarray, pixels: np.ndarray, K: np.ndarray, height: int,
                        huber_px: float, prior_sigma_rad: float, iterations: int = 3) -> BendingSolve:
    """A rolling-shutter pose solve: the frame's pose and its bending from the frame's own correspondences.

    4x4 T (camera-0 points -> the frame's middle-row camera, e.g. a global-shutter solve's), (n, 3) camera-0
    points, (n, 2) pixels where the frame saw them -> BendingSolve.

    Model: the point Y = T X is seen at row v through the camera turned by s(v) b (s = `row_fraction`), so its
    pixel is pi(Y + s(v) b x Y). Nine unknowns by Gauss-Newton with Huber weights at `huber_px` (left pose
    perturbation and Jacobian as `pose_base.refine_pose_huber`; from a converged global-shutter pose one step nearly
    suffices), and a zero-mean Gaussian prior on b of `prior_sigma_rad`, weighed against the residuals' own
    variance. Why from the frame itself: the rate a hand turns at changes within a frame interval, so the step
    before the frame (the motion prior) mispredicts it by as much as it is (results/rolling_shutter_notes.md);
    the bending of one frame is a few tenths of a pixel between its middle and its edge rows, against LK's
    ~0.05 px on hundreds of tracks."""
    T = T.copy()
    b = np.zeros(3)
    points = np.ascontiguousarray(points, dtype=np.float64)
    pixels = np.ascontiguousarray(pixels, dtype=np.float64)
    if len(points) < 12:
        return BendingSolve(T, b, 0.0)
    fraction = np.ascontiguousarray(row_fraction(pixels[:, 1], height), dtype=np.float64)
    intrinsics = (float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]))

    def cost(T, b):
        return bending_huber_cost(T[:3, :3].copy(), T[:3, 3].copy(), b, points, pixels, fraction, *intrinsics,
                                  huber_px)

    cost_start = cost(T, b)
    dof = 2 * len(points) - 9
    # the prior in the units of the data term: the global-shutter fit's residual variance per coordinate
    prior = max(cost_start / dof, 1e-4) / prior_sigma_rad ** 2
    for _ in range(iterations):
        # compiled (normal_equations.py): the nine-unknown Huber system summed point by point
        H, g, n_front = bending_huber_system(T[:3, :3].copy(), T[:3, 3].copy(), b, points, pixels, fraction,
                                             *intrinsics, huber_px)
        if n_front < 12:
            break
        H[6:, 6:] += prior * np.eye(3)
        g[6:] += prior * b
        delta = -np.linalg.solve(H, g)
        T = se3_exp(delta[:6]) @ T
        b = b + delta[6:]
        if np.linalg.norm(delta) < 1e-8:
            break
    cost_end = cost(T, b)
    significance = (cost_start - cost_end) / max(cost_end / dof, 1e-12)
    return BendingSolve(T, b, float(significance))
