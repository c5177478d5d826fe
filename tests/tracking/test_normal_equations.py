"""The compiled normal equations (dy3dgs/tracking/normal_equations.py) against dense numpy least squares.

The bundle adjustment's step eliminates the points by the Schur complement; on the full dense system, with the
same Huber weights and the same Levenberg-Marquardt damping of the diagonal, the step must be the same, since
the elimination is exact.
"""

from __future__ import annotations

import numpy as np
import pytest

from dy3dgs.geometry import se3_exp
from dy3dgs.tracking.normal_equations import (bending_huber_cost, bending_huber_system, bundle_damped_step,
                                              bundle_residuals, pose_huber_system, warm_up)
from dy3dgs.tracking.pose_base import pose_jacobian_rows

K = np.array([[260.0, 0.0, 160.3], [0.0, 255.0, 119.7], [0.0, 0.0, 1.0]])
FX, FY, CX, CY = K[0, 0], K[1, 1], K[0, 2], K[1, 2]


def _project(R, t, p):
    Y = p @ R.T + t
    z = np.maximum(Y[..., 2], 1e-6)
    return np.stack([FX * Y[..., 0] / z + CX, FY * Y[..., 1] / z + CY], axis=-1)


def _numeric_jacobian(f, x, eps=1e-6):
    f0 = f(x)
    J = np.empty((f0.size, x.size))
    for i in range(x.size):
        d = np.zeros_like(x)
        d[i] = eps
        J[:, i] = (f(x + d) - f(x - d)) / (2 * eps)
    return J


@pytest.mark.parametrize("seed", [0, 1])
def test_pose_system_is_the_huber_weighted_gauss_newton_system(seed):
    rng = np.random.default_rng(seed)
    points = np.c_[rng.uniform(-2, 2, 50), rng.uniform(-1.5, 1.5, 50), rng.uniform(2, 6, 50)]
    points[0, 2] = -1.0  # behind the camera: left out
    T = se3_exp(rng.normal(size=6) * 0.05)
    pixels = _project(T[:3, :3], T[:3, 3], points) + rng.normal(size=(50, 2)) * 2.0
    H, g, n_front = pose_huber_system(T[:3, :3].copy(), T[:3, 3].copy(), points, pixels, FX, FY, CX, CY, 1.5)
    front = np.arange(50) > 0
    assert n_front == 49

    def residual(delta):
        Td = se3_exp(delta) @ T
        return (_project(Td[:3, :3], Td[:3, 3], points[front]) - pixels[front]).ravel()

    J = _numeric_jacobian(residual, np.zeros(6))
    r = residual(np.zeros(6)).reshape(-1, 2)
    norm = np.linalg.norm(r, axis=1)
    w = np.repeat(np.where(norm <= 1.5, 1.0, 1.5 / norm), 2)
    # the analytic Jacobian of a first-order exponential agrees with the numerical one to ~1e-5 relative
    np.testing.assert_allclose(H, J.T @ (w[:, None] * J) + 1e-6 * np.eye(6), rtol=1e-4, atol=1e-3)
    np.testing.assert_allclose(g, J.T @ (w * r.ravel()), rtol=1e-4, atol=1e-3)


def _window(rng, n_frames=4, n_pts=40):
    """A window of keyframes (frame 0 fixed) observing world points, each point in 2 or more frames."""
    pts = np.c_[rng.uniform(-2, 2, n_pts), rng.uniform(-1.5, 1.5, n_pts), rng.uniform(2, 6, n_pts)]
    R_frame = np.stack([se3_exp(np.r_[rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.03])[:3, :3]
                        for _ in range(n_frames)])
    t_frame = rng.normal(size=(n_frames, 3)) * 0.1
    frame_index, point_index = [], []
    for f in range(n_frames):
        for p in range(n_pts):
            if rng.uniform() < 0.7 or f < 2:
                frame_index.append(f)
                point_index.append(p)
    frame_index, point_index = np.array(frame_index), np.array(point_index)
    uv = np.array([_project(R_frame[f], t_frame[f], pts[p]) for f, p in zip(frame_index, point_index)])
    uv += rng.normal(size=uv.shape) * 1.0
    uv[:5] += 8.0  # a few outliers, in the Huber tail
    return pts, R_frame, t_frame, frame_index, point_index, uv


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bundle_step_equals_the_dense_damped_normal_equations(seed):
    rng = np.random.default_rng(seed)
    pts, R_frame, t_frame, frame_index, point_index, uv = _window(rng)
    n_frames, n_pts = len(R_frame), len(pts)
    n_pose = n_frames - 1
    obs_slot = frame_index - 1  # frame 0 fixed
    by_point = np.argsort(point_index, kind="stable")
    point_starts = np.r_[np.flatnonzero(np.r_[True, np.diff(point_index[by_point]) != 0]), len(point_index)]
    anchor_w = np.where(rng.uniform(size=n_pts) < 0.5, 3.0, 0.0)
    anchor_xyz = pts + rng.normal(size=pts.shape) * 0.05
    huber, damping = 1.5, 1e-2
    r = bundle_residuals(R_frame, t_frame, pts, frame_index, point_index, uv, FX, FY, CX, CY)
    expected_r = np.array([_project(R_frame[f], t_frame[f], pts[p]) for f, p in zip(frame_index, point_index)]) - uv
    np.testing.assert_allclose(r, expected_r.ravel(), rtol=1e-12, atol=1e-9)

    def residual(x):
        """Reprojection residuals of the parameters x = (free pose increments, points), then the anchor terms."""
        deltas, p = x[: 6 * n_pose].reshape(n_pose, 6), x[6 * n_pose:].reshape(n_pts, 3)
        Rs, ts = R_frame.copy(), t_frame.copy()
        for s in range(n_pose):
            inc = se3_exp(deltas[s])
            Rs[s + 1], ts[s + 1] = inc[:3, :3] @ R_frame[s + 1], inc[:3, :3] @ t_frame[s + 1] + inc[:3, 3]
        reproj = np.array([_project(Rs[f], ts[f], p[q]) for f, q in zip(frame_index, point_index)]) - uv
        return np.r_[reproj.ravel(), (anchor_w[:, None] * (p - anchor_xyz)).ravel()]

    x0 = np.r_[np.zeros(6 * n_pose), pts.ravel()]
    J = _numeric_jacobian(residual, x0)
    res = residual(x0)
    n_reproj = 2 * len(frame_index)
    e = np.abs(res[:n_reproj])
    w = np.r_[np.where(e <= huber, 1.0, huber / e), np.ones(3 * n_pts)]
    Hd = J.T @ (w[:, None] * J)
    Hd += damping * np.diag(np.diag(Hd)) + 1e-9 * np.eye(len(x0))
    expected = -np.linalg.solve(Hd, J.T @ (w * res))
    step = bundle_damped_step(R_frame, t_frame, pts, frame_index, point_index, obs_slot, by_point, point_starts, r,
                              damping, huber, FX, FY, anchor_w, anchor_xyz, n_pose)
    np.testing.assert_allclose(step, expected, rtol=1e-3, atol=1e-6)
    # with every pose fixed only the points move, each by its own 3x3 system
    fixed = bundle_damped_step(R_frame, t_frame, pts, frame_index, point_index, np.full_like(obs_slot, -1), by_point,
                               point_starts, r, damping, huber, FX, FY, anchor_w, anchor_xyz, 0)
    Hp = Hd[6 * n_pose:, 6 * n_pose:]
    expected_fixed = -np.linalg.solve(Hp, (J.T @ (w * res))[6 * n_pose:])
    np.testing.assert_allclose(fixed, expected_fixed, rtol=1e-3, atol=1e-6)


def test_warm_up_runs():
    warm_up()


def _bent(T, b, points, fraction):
    Y = points @ T[:3, :3].T + T[:3, 3]
    return Y + fraction[:, None] * np.cross(b[None, :], Y)


@pytest.mark.parametrize("seed", [0, 1])
def test_bending_system_and_cost_are_the_numpy_formulation(seed):
    """The nine-unknown rolling-shutter system (`rolling_shutter.refine_pose_bending`) against its numpy
    formulation: (n, 6) Jacobian rows at the bent point, the bending's columns the rotation's times the row share."""
    rng = np.random.default_rng(seed)
    n, huber = 60, 1.5
    points = np.c_[rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n), rng.uniform(2, 6, n)]
    points[0, 2] = -3.0  # behind the camera: left out of the system, clamped in the cost
    T = se3_exp(rng.normal(size=6) * 0.05)
    b = rng.normal(size=3) * 1e-3
    fraction = rng.uniform(-0.5, 0.5, n)
    pixels = _project(T[:3, :3], T[:3, 3], points) + rng.normal(size=(n, 2)) * 2.0
    H, g, n_front = bending_huber_system(T[:3, :3].copy(), T[:3, 3].copy(), b, points, pixels, fraction,
                                         FX, FY, CX, CY, huber)
    Z = _bent(T, b, points, fraction)
    front = Z[:, 2] > 1e-6
    assert n_front == front.sum() == n - 1
    Zf, sf = Z[front], fraction[front]
    r = np.stack([FX * Zf[:, 0] / Zf[:, 2] + CX, FY * Zf[:, 1] / Zf[:, 2] + CY], axis=1) - pixels[front]
    Ju, Jv = pose_jacobian_rows(Zf, FX, FY)
    Ju = np.concatenate([Ju, sf[:, None] * Ju[:, 3:6]], axis=1)
    Jv = np.concatenate([Jv, sf[:, None] * Jv[:, 3:6]], axis=1)
    norm = np.linalg.norm(r, axis=1)
    w = np.where(norm <= huber, 1.0, huber / norm)[:, None]
    np.testing.assert_allclose(H, (Ju * w).T @ Ju + (Jv * w).T @ Jv + 1e-6 * np.eye(9), rtol=1e-10, atol=1e-8)
    np.testing.assert_allclose(g, (Ju * w).T @ r[:, 0] + (Jv * w).T @ r[:, 1], rtol=1e-10, atol=1e-8)
    z = np.where(Z[:, 2] > 1e-6, Z[:, 2], 1e-6)
    e = np.linalg.norm(np.stack([FX * Z[:, 0] / z + CX, FY * Z[:, 1] / z + CY], axis=1) - pixels, axis=1)
    expected = np.where(e <= huber, e ** 2, 2 * huber * e - huber ** 2).sum()
    cost = bending_huber_cost(T[:3, :3].copy(), T[:3, 3].copy(), b, points, pixels, fraction, FX, FY, CX, CY, huber)
    assert cost == pytest.approx(expected, rel=1e-12)

