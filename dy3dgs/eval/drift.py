"""A drift figure that needs no ground truth: how far the camera centres of a ground robot leave one plane.

A camera fixed on a robot that drives on a flat floor moves in a plane (its height above the floor and its tilt
stay constant), so the centres of a perfect trajectory lie on a plane; an estimate that drifts in tilt or
height bends away from it. The figure is

    plane_drift = RMS distance of the centres from their best-fit (least-squares) plane
                  / RMS spread of the centres along the path's main axis,

both from one SVD of the centred positions (singular values s0 >= s1 >= s2 over sqrt(N)), so it is s2 / s0.
The spread along the main axis grows with the path's length, while frame-to-frame jitter barely adds to it
(jitter adds in quadrature to a spread that is already large), so a jittery but planar estimate still scores
near 0. Being a ratio of lengths it is unchanged by the unknown scale, rotation and offset of a monocular
trajectory. It assumes the robot's floor is flat and the camera rigidly mounted: on a handheld sequence it
measures the hand's height changes, not drift.
"""

from __future__ import annotations

import numpy as np

from dy3dgs.errors import Dy3dgsError


class DriftError(Dy3dgsError):
    """The trajectory is too short or too still to fit a plane to."""


def plane_fit(centres: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best-fit plane of (N, 3) points (metres or any unit), N >= 3.

    Returns (centroid (3,), unit normal (3,), RMS extents (3,) along the principal axes, largest first, in the
    points' unit; the last is the RMS distance from the plane)."""
    points = np.asarray(centres, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise DriftError(f"camera centres have shape {points.shape}, expected (N, 3)")
    if len(points) < 3:
        raise DriftError(f"{len(points)} camera centres cannot define a plane; track at least 3 frames")
    if not np.isfinite(points).all():
        raise DriftError("camera centres hold NaN/infinite values; the trajectory is broken")
    centroid = points.mean(axis=0)
    _, singular, vt = np.linalg.svd(points - centroid, full_matrices=False)
    return centroid, vt[2], singular / np.sqrt(len(points))


def plane_drift(centres: np.ndarray) -> float:
    """RMS distance of (N, 3) camera centres from their best-fit plane over their RMS spread along the main
    axis (dimensionless; 0 = perfectly planar). Raises DriftError when the centres do not move (no extent)."""
    _, _, extents = plane_fit(centres)
    if not extents[0] > 1e-9 * max(1.0, float(np.abs(centres).max())):
        raise DriftError("the camera centres do not move (zero extent): a plane drift figure needs a moving "
                         "camera")
    return float(extents[2] / extents[0])


def trajectory_plane_drift(poses: np.ndarray) -> float:
    """plane_drift of the centres of (N, 4, 4) camera-to-world poses."""
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise DriftError(f"poses have shape {poses.shape}, expected (N, 4, 4) camera-to-world matrices")
    return plane_drift(poses[:, :3, 3])
