"""Compiled normal equations of the tracker's two least-squares problems (numba, see `dy3dgs.kernels` for why).

- `pose_huber_system`: the Huber-weighted Gauss-Newton system of one pose on reprojection errors
  (`pose_base.refine_pose_huber`), summed point by point instead of built from (n, 6) Jacobian arrays;
- `bending_huber_system` and `bending_huber_cost`: the same for a pose with its rolling-shutter bending (nine
  unknowns, `rolling_shutter.refine_pose_bending`), and that model's Huber cost;
- `bundle_residuals` and `bundle_damped_step`: the local bundle adjustment's reprojection residuals and one
  Levenberg-Marquardt step with the points eliminated by the Schur complement (`bundle_adjustment`), summed
  observation by observation and point by point instead of through dense (pose, 6, point, 3) coupling arrays.

The arithmetic is that of the numpy formulation it replaced; sums run in another order, so results agree to
float rounding, not bit for bit (tests/tracking/test_normal_equations.py compares them with numpy written out).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_JIT = dict(cache=True, nogil=True)


@njit(**_JIT)
def pose_huber_system(R: np.ndarray, t: np.ndarray, points: np.ndarray, pixels: np.ndarray, fx: float, fy: float,
                      cx: float, cy: float, huber_px: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Normal equations of a left pose perturbation T <- exp(delta) T, delta = (rho, omega), on reprojection errors.

    3x3 R and (3,) t of T (camera-0 points -> camera 1), (n, 3) float64 points, (n, 2) float64 observed pixels ->
    (6x6 H = sum w J^T J + 1e-6 I, (6,) g = sum w J^T r, number of points in front, z > 1e-6, which alone enter).
    w = 1 for a point whose reprojection error (px, both axes together) is within `huber_px`, else huber_px / error
    (iteratively reweighted least squares of the Huber loss)."""
    H = np.zeros((6, 6))
    g = np.zeros(6)
    ju = np.zeros(6)
    jv = np.zeros(6)
    n_front = 0
    for k in range(points.shape[0]):
        X, Y, Z = _transform(R, t, points[k])
        if not Z > 1e-6:
            continue
        n_front += 1
        ru = fx * X / Z + cx - pixels[k, 0]
        rv = fy * Y / Z + cy - pixels[k, 1]
        _pose_rows(X, Y, Z, fx, fy, ju, jv)
        _add_huber_weighted(H, g, ju, jv, ru, rv, huber_px)
    _damp_and_mirror(H)
    return H, g, n_front


@njit(**_JIT)
def _transform(R: np.ndarray, t: np.ndarray, p: np.ndarray) -> tuple[float, float, float]:
    """R p + t for a (3,) point p."""
    return (R[0, 0] * p[0] + R[0, 1] * p[1] + R[0, 2] * p[2] + t[0],
            R[1, 0] * p[0] + R[1, 1] * p[1] + R[1, 2] * p[2] + t[1],
            R[2, 0] * p[0] + R[2, 1] * p[1] + R[2, 2] * p[2] + t[2])


@njit(**_JIT)
def _pose_rows(X: float, Y: float, Z: float, fx: float, fy: float, ju: np.ndarray, jv: np.ndarray) -> None:
    """ju[:6], jv[:6] <- d u / d delta and d v / d delta of the pixel of camera point (X, Y, Z), Z > 0, under a left
    pose perturbation delta = (rho, omega) (`pose_base.pose_jacobian_rows` for one point)."""
    inv_z = 1.0 / Z
    xz, yz = X * inv_z, Y * inv_z
    ju[0], ju[1], ju[2] = fx * inv_z, 0.0, -fx * xz * inv_z
    ju[3], ju[4], ju[5] = -fx * xz * yz, fx * (1 + xz * xz), -fx * yz
    jv[0], jv[1], jv[2] = 0.0, fy * inv_z, -fy * yz * inv_z
    jv[3], jv[4], jv[5] = -fy * (1 + yz * yz), fy * xz * yz, fy * xz


@njit(**_JIT)
def _add_huber_weighted(H: np.ndarray, g: np.ndarray, ju: np.ndarray, jv: np.ndarray, ru: float, rv: float,
                        huber_px: float) -> None:
    """H (upper triangle) += w (ju ju^T + jv jv^T), g += w (ju ru + jv rv): one point's Huber-weighted share, w = 1
    within `huber_px` of error (both axes together), huber_px / error beyond."""
    norm = np.sqrt(ru * ru + rv * rv)
    w = 1.0 if norm <= huber_px else huber_px / max(norm, 1e-12)
    n = ju.shape[0]
    for a in range(n):
        g[a] += w * (ju[a] * ru + jv[a] * rv)
        for b in range(a, n):
            H[a, b] += w * (ju[a] * ju[b] + jv[a] * jv[b])


@njit(**_JIT)
def _damp_and_mirror(H: np.ndarray) -> None:
    """H += 1e-6 I, and its lower triangle copied from the upper one."""
    for a in range(H.shape[0]):
        H[a, a] += 1e-6
        for b in range(a):
            H[a, b] = H[b, a]


@njit(**_JIT)
def _bent_point(R: np.ndarray, t: np.ndarray, b: np.ndarray, p: np.ndarray, s: float) -> tuple[float, float, float]:
    """Y = R p + t turned by its row's share s of the bending b (first order: Y + s b x Y)."""
    X, Y, Z = _transform(R, t, p)
    return (X + s * (b[1] * Z - b[2] * Y), Y + s * (b[2] * X - b[0] * Z), Z + s * (b[0] * Y - b[1] * X))


@njit(**_JIT)
def bending_huber_system(R: np.ndarray, t: np.ndarray, b: np.ndarray, points: np.ndarray, pixels: np.ndarray,
                         fraction: np.ndarray, fx: float, fy: float, cx: float,
                         cy: float, huber_px: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Normal equations of a pose and its rolling-shutter bending, delta = (rho, omega, d b), on reprojection
    errors of the bent model (`rolling_shutter.refine_pose_bending`).

    3x3 R, (3,) t of T, (3,) bending b (rad), (n, 3) float64 points, (n, 2) float64 pixels, (n,) row shares
    `fraction` -> (9x9 H = sum w J^T J + 1e-6 I, (9,) g = sum w J^T r, number of points in front). The pose block
    is the left-perturbation Jacobian at the bent point Z (its factor I + s [b]x is left out: b is a thousandth of
    a radian); the bending's three columns are s times the rotation's. Huber weights as `pose_huber_system`."""
    H = np.zeros((9, 9))
    g = np.zeros(9)
    ju = np.zeros(9)
    jv = np.zeros(9)
    n_front = 0
    for k in range(points.shape[0]):
        s = fraction[k]
        X, Y, Z = _bent_point(R, t, b, points[k], s)
        if not Z > 1e-6:
            continue
        n_front += 1
        inv_z = 1.0 / Z
        ru = fx * (X * inv_z) + cx - pixels[k, 0]
        rv = fy * (Y * inv_z) + cy - pixels[k, 1]
        _pose_rows(X, Y, Z, fx, fy, ju, jv)
        for a in range(3):
            ju[6 + a] = s * ju[3 + a]
            jv[6 + a] = s * jv[3 + a]
        _add_huber_weighted(H, g, ju, jv, ru, rv, huber_px)
    _damp_and_mirror(H)
    return H, g, n_front


@njit(**_JIT)
def bending_huber_cost(R: np.ndarray, t: np.ndarray, b: np.ndarray, points: np.ndarray, pixels: np.ndarray,
                       fraction: np.ndarray, fx: float, fy: float, cx: float, cy: float, huber_px: float) -> float:
    """Sum of Huber costs (px^2: e^2 within `huber_px`, 2 huber e - huber^2 beyond) of the bent model's
    reprojection errors, every point (a depth at or behind 1e-6 m is clamped there), arguments as
    `bending_huber_system`."""
    total = 0.0
    for k in range(points.shape[0]):
        X, Y, Z = _bent_point(R, t, b, points[k], fraction[k])
        z = Z if Z > 1e-6 else 1e-6
        du = fx * X / z + cx - pixels[k, 0]
        dv = fy * Y / z + cy - pixels[k, 1]
        e = np.sqrt(du * du + dv * dv)
        total += e * e if e <= huber_px else 2 * huber_px * e - huber_px * huber_px
    return total


@njit(**_JIT)
def _camera_point(R_frame: np.ndarray, t_frame: np.ndarray, f: int, p: np.ndarray) -> tuple[float, float, float]:
    """Point p (3,) in camera f's frame: R_frame[f] @ p + t_frame[f]."""
    return _transform(R_frame[f], t_frame[f], p)


@njit(**_JIT)
def bundle_residuals(R_frame: np.ndarray, t_frame: np.ndarray, pts: np.ndarray, frame_index: np.ndarray,
                     point_index: np.ndarray, obs_uv: np.ndarray, fx: float, fy: float, cx: float,
                     cy: float) -> np.ndarray:
    """Reprojection residuals (2 n_obs,) = (u - u_obs, v - v_obs) per observation, px: (n_frames, 3, 3) R and
    (n_frames, 3) t world -> camera, (n_pts, 3) world points, (n_obs,) frame and point of each observation,
    (n_obs, 2) observed pixels. Depth is clamped at 1e-6 m (a point behind the camera gets a huge residual)."""
    n_obs = frame_index.shape[0]
    r = np.empty(2 * n_obs)
    for o in range(n_obs):
        X, Y, Z = _camera_point(R_frame, t_frame, frame_index[o], pts[point_index[o]])
        z = Z if Z > 1e-6 else 1e-6
        r[2 * o] = fx * X / z + cx - obs_uv[o, 0]
        r[2 * o + 1] = fy * Y / z + cy - obs_uv[o, 1]
    return r


@njit(**_JIT)
def _inverse3(M: np.ndarray) -> np.ndarray:
    """Inverse of a 3x3 matrix by its adjugate (the point blocks are symmetric positive definite, damped)."""
    a, b, c = M[0, 0], M[0, 1], M[0, 2]
    d, e, f = M[1, 0], M[1, 1], M[1, 2]
    g, h, i = M[2, 0], M[2, 1], M[2, 2]
    A, B, C = e * i - f * h, -(d * i - f * g), d * h - e * g
    inv_det = 1.0 / (a * A + b * B + c * C)
    out = np.empty((3, 3))
    out[0, 0], out[0, 1], out[0, 2] = A * inv_det, -(b * i - c * h) * inv_det, (b * f - c * e) * inv_det
    out[1, 0], out[1, 1], out[1, 2] = B * inv_det, (a * i - c * g) * inv_det, -(a * f - c * d) * inv_det
    out[2, 0], out[2, 1], out[2, 2] = C * inv_det, -(a * h - b * g) * inv_det, (a * e - b * d) * inv_det
    return out


@njit(**_JIT)
def bundle_damped_step(R_frame: np.ndarray, t_frame: np.ndarray, pts: np.ndarray, frame_index: np.ndarray,
                       point_index: np.ndarray, obs_slot: np.ndarray, by_point: np.ndarray,
                       point_starts: np.ndarray, r: np.ndarray, damping: float, huber_px: float, fx: float,
                       fy: float, anchor_w: np.ndarray, anchor_xyz: np.ndarray, n_pose: int) -> np.ndarray:
    """One Levenberg-Marquardt step of the Huber-reweighted normal equations -> (6 n_pose + 3 n_pts,) step: pose
    increments delta = (rho, omega) of the free poses (left, T_cw <- exp(delta) T_cw), then point steps (m).

    Arrays as `bundle_residuals`, plus: (n_obs,) obs_slot, the free pose of each observation (-1: a fixed one);
    by_point, the observations sorted by point, and (n_pts + 1,) point_starts, where each point's run begins in
    it; (2 n_obs,) residuals r at the current estimate; (n_pts,) anchor weights (px / m) pulling points towards
    (n_pts, 3) anchor_xyz. Each residual component gets its Huber weight; the damping multiplies the diagonals.
    The points' 3x3 blocks are independent, so they are eliminated (Schur complement) and only a 6 n_pose system
    is solved densely."""
    n_obs, n_pts = frame_index.shape[0], pts.shape[0]
    C = np.zeros((n_pts, 3, 3))
    gp = np.zeros((n_pts, 3))
    A = np.zeros((n_pose, 6, 6))
    gs = np.zeros((n_pose, 6))
    B = np.zeros((n_obs, 6, 3))  # pose-point coupling of each observation on a free pose
    Jp = np.empty((2, 3))
    Js = np.empty((2, 6))
    w = np.empty(2)
    for o in range(n_obs):
        f, p, s = frame_index[o], point_index[o], obs_slot[o]
        X, Y, Z = _camera_point(R_frame, t_frame, f, pts[p])
        z = Z if Z > 1e-6 else 1e-6
        R = R_frame[f]
        # d(u, v)/dY: rows (fx / z, 0, -fx X / z^2) and (0, fy / z, -fy Y / z^2)
        d00, d02 = fx / z, -fx * X / z ** 2
        d11, d12 = fy / z, -fy * Y / z ** 2
        for j in range(3):
            Jp[0, j] = d00 * R[0, j] + d02 * R[2, j]
            Jp[1, j] = d11 * R[1, j] + d12 * R[2, j]
        res = (r[2 * o], r[2 * o + 1])
        for k in range(2):
            e = abs(res[k])
            w[k] = 1.0 if e <= huber_px else huber_px / max(e, 1e-12)
        for k in range(2):
            for a in range(3):
                gp[p, a] += w[k] * Jp[k, a] * res[k]
                for b in range(3):
                    C[p, a, b] += w[k] * Jp[k, a] * Jp[k, b]
        if s < 0:
            continue
        # d(Y)/d(delta) = [I | -skew(Y)], so a pose row is [D | D x Y] per image axis
        Js[0, 0], Js[0, 1], Js[0, 2] = d00, 0.0, d02
        Js[1, 0], Js[1, 1], Js[1, 2] = 0.0, d11, d12
        for k in range(2):
            D0, D1, D2 = Js[k, 0], Js[k, 1], Js[k, 2]
            Js[k, 3] = D2 * Y - D1 * Z
            Js[k, 4] = D0 * Z - D2 * X
            Js[k, 5] = D1 * X - D0 * Y
        for k in range(2):
            for a in range(6):
                gs[s, a] += w[k] * Js[k, a] * res[k]
                for b in range(6):
                    A[s, a, b] += w[k] * Js[k, a] * Js[k, b]
                for b in range(3):
                    B[o, a, b] += w[k] * Js[k, a] * Jp[k, b]
    C_inv = np.empty((n_pts, 3, 3))
    for p in range(n_pts):
        w2 = anchor_w[p] ** 2
        for a in range(3):
            C[p, a, a] += w2
            gp[p, a] += w2 * (pts[p, a] - anchor_xyz[p, a])
        for a in range(3):
            C[p, a, a] += damping * C[p, a, a] + 1e-9
        C_inv[p] = _inverse3(C[p])
    step = np.empty(6 * n_pose + 3 * n_pts)
    if n_pose == 0:
        for p in range(n_pts):
            for a in range(3):
                step[3 * p + a] = -(C_inv[p, a, 0] * gp[p, 0] + C_inv[p, a, 1] * gp[p, 1] + C_inv[p, a, 2] * gp[p, 2])
        return step
    # Schur complement S = A - sum over points of B C^-1 B^T, right-hand side -gs + sum B C^-1 gp
    S = np.zeros((6 * n_pose, 6 * n_pose))
    rhs = np.zeros(6 * n_pose)
    for s in range(n_pose):
        for a in range(6):
            rhs[6 * s + a] = -gs[s, a]
            for b in range(6):
                S[6 * s + a, 6 * s + b] = A[s, a, b]
            S[6 * s + a, 6 * s + a] += damping * A[s, a, a] + 1e-9
    BC = np.empty((6, 3))  # B C^-1 of one observation
    for p in range(n_pts):
        Ci = C_inv[p]
        for i1 in range(point_starts[p], point_starts[p + 1]):
            o1 = by_point[i1]
            s1 = obs_slot[o1]
            if s1 < 0:
                continue
            for a in range(6):
                for b in range(3):
                    BC[a, b] = B[o1, a, 0] * Ci[0, b] + B[o1, a, 1] * Ci[1, b] + B[o1, a, 2] * Ci[2, b]
            for a in range(6):
                rhs[6 * s1 + a] += BC[a, 0] * gp[p, 0] + BC[a, 1] * gp[p, 1] + BC[a, 2] * gp[p, 2]
            for i2 in range(point_starts[p], point_starts[p + 1]):
                o2 = by_point[i2]
                s2 = obs_slot[o2]
                if s2 < 0:
                    continue
                for a in range(6):
                    for b in range(6):
                        S[6 * s1 + a, 6 * s2 + b] -= (BC[a, 0] * B[o2, b, 0] + BC[a, 1] * B[o2, b, 1]
                                                      + BC[a, 2] * B[o2, b, 2])
    ds = np.linalg.solve(S, rhs)
    step[: 6 * n_pose] = ds
    v = np.empty(3)
    for p in range(n_pts):
        v[:] = gp[p]
        for i in range(point_starts[p], point_starts[p + 1]):
            o = by_point[i]
            s = obs_slot[o]
            if s < 0:
                continue
            for a in range(3):
                for b in range(6):
                    v[a] += B[o, b, a] * ds[6 * s + b]
        for a in range(3):
            step[6 * n_pose + 3 * p + a] = -(C_inv[p, a, 0] * v[0] + C_inv[p, a, 1] * v[1] + C_inv[p, a, 2] * v[2])
    return step


def warm_up() -> None:
    """Load (or compile, the first time on this machine) the kernels for the types the tracker passes."""
    R, t = np.eye(3), np.zeros(3)
    points = np.array([[0.0, 0.0, 1.0]] * 6)
    pixels = np.zeros((6, 2))
    pose_huber_system(R, t, points, pixels, 1.0, 1.0, 0.0, 0.0, 1.0)
    fraction = np.zeros(6)
    bending_huber_system(R, t, t, points, pixels, fraction, 1.0, 1.0, 0.0, 0.0, 1.0)
    bending_huber_cost(R, t, t, points, pixels, fraction, 1.0, 1.0, 0.0, 0.0, 1.0)
    R_frame, t_frame = np.stack([np.eye(3)] * 2), np.zeros((2, 3))
    frame_index = np.array([0, 1], dtype=np.int64)
    point_index = np.zeros(2, dtype=np.int64)
    r = bundle_residuals(R_frame, t_frame, points[:1], frame_index, point_index, pixels[:2], 1.0, 1.0, 0.0, 0.0)
    bundle_damped_step(R_frame, t_frame, points[:1], frame_index, point_index, np.array([-1, 0], dtype=np.int64),
                       np.array([0, 1], dtype=np.int64), np.array([0, 2], dtype=np.int64), r, 1e-4, 1.5, 1.0,
                       1.0, np.zeros(1), np.zeros((1, 3)), 1)
