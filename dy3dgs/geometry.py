"""Rigid-body geometry: quaternions, SE(3) helpers, projection and back-projection.

Quaternions are (qx, qy, qz, qw) as in TUM files (Hamilton convention, scalar last); poses are 4x4 float64.
"""

from __future__ import annotations

import numpy as np


def quat_to_rotation(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (qx, qy, qz, qw) -> (..., 3, 3) rotation matrices; q is normalised first."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def rotation_to_quat(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions (qx, qy, qz, qw) with qw >= 0."""
    from scipy.spatial.transform import Rotation

    R = np.asarray(R, dtype=np.float64)
    q = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat()
    q[q[:, 3] < 0] *= -1
    return q.reshape(R.shape[:-2] + (4,))


def pose_from_tq(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(..., 3) translations and (..., 4) quaternions -> (..., 4, 4) poses."""
    t = np.asarray(t, dtype=np.float64)
    T = np.zeros(t.shape[:-1] + (4, 4))
    T[..., :3, :3] = quat_to_rotation(q)
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of (..., 4, 4) rigid transforms."""
    T = np.asarray(T, dtype=np.float64)
    R = T[..., :3, :3]
    t = T[..., :3, 3]
    out = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, t)
    out[..., 3, 3] = 1.0
    return out


def skew(v: np.ndarray) -> np.ndarray:
    """3-vector -> 3x3 cross-product matrix."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def so3_exp(w: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) radians -> 3x3 rotation (Rodrigues)."""
    theta = float(np.linalg.norm(w))
    if theta < 1e-12:
        return np.eye(3) + skew(w)
    k = skew(np.asarray(w) / theta)
    return np.eye(3) + np.sin(theta) * k + (1 - np.cos(theta)) * (k @ k)


def so3_log(R: np.ndarray) -> np.ndarray:
    """3x3 rotation -> rotation vector (3,) radians."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_rotvec()


def se3_exp(xi: np.ndarray) -> np.ndarray:
    """Twist (6,) = (rho, omega) -> 4x4 transform; first-order-exact left Jacobian for the translation."""
    rho, w = np.asarray(xi[:3], dtype=np.float64), np.asarray(xi[3:], dtype=np.float64)
    theta = float(np.linalg.norm(w))
    R = so3_exp(w)
    if theta < 1e-12:
        V = np.eye(3) + 0.5 * skew(w)
    else:
        k = skew(w)
        V = np.eye(3) + (1 - np.cos(theta)) / theta**2 * k + (theta - np.sin(theta)) / theta**3 * (k @ k)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = V @ rho
    return T


def rotation_angle_deg(R: np.ndarray) -> float:
    """Angle of a 3x3 rotation in degrees."""
    c = (np.trace(R) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def pixel_grid(height: int, width: int) -> np.ndarray:
    """(H, W, 2) float32 pixel coordinates (u = column, v = row) of pixel centres."""
    v, u = np.mgrid[0:height, 0:width].astype(np.float32)
    return np.stack([u, v], axis=-1)


def backproject(depth: np.ndarray, K: np.ndarray) -> np.ndarray:
    """HxW depth (metres) -> (H, W, 3) points in the camera frame."""
    h, w = depth.shape
    uv = pixel_grid(h, w)
    x = (uv[..., 0] - K[0, 2]) / K[0, 0] * depth
    y = (uv[..., 1] - K[1, 2]) / K[1, 1] * depth
    return np.stack([x, y, depth], axis=-1)


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform to (..., 3) points."""
    return points @ T[:3, :3].T + T[:3, 3]


def project(points: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 3) camera-frame points -> ((..., 2) pixels, (...,) depth z); pixels are undefined where z <= 0."""
    z = points[..., 2]
    safe = np.where(np.abs(z) < 1e-9, 1e-9, z)
    u = K[0, 0] * points[..., 0] / safe + K[0, 2]
    v = K[1, 1] * points[..., 1] / safe + K[1, 2]
    return np.stack([u, v], axis=-1), z


def ego_flow(depth: np.ndarray, K: np.ndarray, T_c1_c0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flow a static scene would show between two frames: HxW depth of frame 0, the relative pose taking
    frame-0 camera coordinates to frame-1 camera coordinates -> ((H, W, 2) float32 flow, (H, W) bool valid)."""
    pts0 = backproject(depth, K)
    pts1 = transform_points(T_c1_c0, pts0)
    uv1, z1 = project(pts1, K)
    flow = (uv1 - pixel_grid(*depth.shape)).astype(np.float32)
    valid = (depth > 0) & (z1 > 1e-6)
    flow[~valid] = 0.0
    return flow, valid
