"""The rolling-shutter correction and the bending solve against an exact row-by-row projection of a turning camera."""

import numpy as np
import pytest

from dy3dgs.geometry import se3_exp, so3_exp
from dy3dgs.tracking.pose_base import refine_pose_huber
from dy3dgs.tracking.rolling_shutter import correct_rolling_shutter, refine_pose_bending, unbend
from dy3dgs.tracking.tracker import BENDING_SIGNIFICANCE

K = np.array([[267.5, 0.0, 159.5], [0.0, 267.5, 119.5], [0.0, 0.0, 1.0]])
HEIGHT, FRAME_DT, READOUT = 240, 1 / 30, 0.02


def _rolling_shutter_view(points: np.ndarray, w_rad_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) points in the camera at the frame's instant, the camera turning at w (rad/s, X(t + tau) =
    exp(w tau) X(t)) -> ((n, 2) global-shutter pixels, (n, 2) pixels as each one's row reads them)."""

    def project(X: np.ndarray) -> np.ndarray:
        return ((X / X[:, 2:]) @ K.T)[:, :2]

    global_uv = project(points)
    uv = global_uv.copy()
    for _ in range(20):  # a point's row sets its readout time, which moves it: iterate to the fixed point
        tau = (uv[:, 1] / (HEIGHT - 1) - 0.5) * READOUT
        uv = project(np.stack([so3_exp(w_rad_s * t) @ x for t, x in zip(tau, points)]))
    return global_uv, uv


@pytest.fixture
def scene() -> np.ndarray:
    rng = np.random.default_rng(3)
    return np.c_[rng.uniform(-2, 2, 400), rng.uniform(-1.5, 1.5, 400), rng.uniform(2, 6, 400)]


def test_correction_recovers_the_global_shutter_view(scene):
    w = np.array([0.4, -0.6, 0.25])  # rad/s, a brisk turn: several pixels of bending at 20 ms
    global_uv, observed = _rolling_shutter_view(scene, w)
    R_c1_c0 = so3_exp(w * FRAME_DT)
    corrected = correct_rolling_shutter(observed, K, HEIGHT, R_c1_c0, READOUT, FRAME_DT)
    assert np.abs(observed - global_uv).max() > 2.0
    assert np.abs(corrected - global_uv).max() < 0.02


def test_wrong_direction_of_turn_makes_it_worse(scene):
    w = np.array([0.0, 0.5, 0.0])
    global_uv, observed = _rolling_shutter_view(scene, w)
    backwards = correct_rolling_shutter(observed, K, HEIGHT, so3_exp(-w * FRAME_DT), READOUT, FRAME_DT)
    assert np.abs(backwards - global_uv).mean() > np.abs(observed - global_uv).mean()


def test_global_shutter_and_still_camera_leave_positions_alone(scene):
    _, observed = _rolling_shutter_view(scene, np.zeros(3))
    assert np.array_equal(correct_rolling_shutter(observed, K, HEIGHT, so3_exp([0.01, 0, 0]), 0.0, FRAME_DT),
                          observed)
    assert np.allclose(correct_rolling_shutter(observed, K, HEIGHT, np.eye(3), READOUT, FRAME_DT), observed)


def test_bad_frame_interval_is_refused():
    with pytest.raises(ValueError, match="frame_dt_s"):
        correct_rolling_shutter(np.zeros((3, 2)), K, HEIGHT, so3_exp([0.01, 0, 0]), READOUT, 0.0)


def _moved(points: np.ndarray, T: np.ndarray) -> np.ndarray:
    return points @ T[:3, :3].T + T[:3, 3]


def _project(points: np.ndarray) -> np.ndarray:
    return ((points / points[:, 2:]) @ K.T)[:, :2]


T_STEP = se3_exp(np.array([0.004, -0.002, 0.006, 0.002, -0.003, 0.001]))


def test_bending_solve_reads_the_rate_from_one_frame(scene):
    """A hand's shake (0.1 rad/s: ~0.5 px of bending at the edge rows), LK-like noise: the nine-unknown solve
    recovers the rotation over the readout, finds it significant, and poses the frame closer to the truth than
    the global-shutter solve does."""
    rng = np.random.default_rng(5)
    w = np.array([0.06, -0.08, 0.03])  # rad/s
    _, observed = _rolling_shutter_view(_moved(scene, T_STEP), w)
    observed = observed + rng.normal(0, 0.05, observed.shape)
    start = refine_pose_huber(np.eye(4), scene, observed, K, 1.0, 10)
    solve = refine_pose_bending(start, scene, observed, K, HEIGHT, 1.0, 0.003)
    truth = w * READOUT
    assert np.linalg.norm(solve.bending - truth) < 0.2 * np.linalg.norm(truth)
    assert solve.significance > 100
    assert (np.linalg.norm(solve.T_c1_c0[:3, 3] - T_STEP[:3, 3])
            < 0.5 * np.linalg.norm(start[:3, 3] - T_STEP[:3, 3]))
    global_uv = _project(_moved(scene, T_STEP))
    assert (np.abs(unbend(observed, K, HEIGHT, solve.bending) - global_uv).mean()
            < 0.5 * np.abs(observed - global_uv).mean())


def test_bending_solve_finds_nothing_in_a_global_shutter(scene):
    """No bending to see: the estimate stays near 0 and its significance in the chi-square bulk, below the
    tracker's threshold."""
    rng = np.random.default_rng(6)
    observed = _project(_moved(scene, T_STEP)) + rng.normal(0, 0.05, (len(scene), 2))
    solve = refine_pose_bending(T_STEP, scene, observed, K, HEIGHT, 1.0, 0.003)
    assert np.linalg.norm(solve.bending) < 0.2 * np.linalg.norm(np.array([0.06, -0.08, 0.03]) * READOUT)
    assert solve.significance < BENDING_SIGNIFICANCE


def test_a_narrow_prior_holds_the_bending_at_zero(scene):
    """The tracker narrows the prior to the recent steps' rotation: a still camera's prior keeps it at ~0."""
    rng = np.random.default_rng(7)
    _, observed = _rolling_shutter_view(_moved(scene, T_STEP), np.array([0.06, -0.08, 0.03]))
    observed = observed + rng.normal(0, 0.05, observed.shape)
    solve = refine_pose_bending(T_STEP, scene, observed, K, HEIGHT, 1.0, 1e-6)
    assert np.linalg.norm(solve.bending) < 1e-4 * READOUT


def test_unbend_leaves_positions_alone_without_bending(scene):
    uv = _project(scene)
    assert np.array_equal(unbend(uv, K, HEIGHT, np.zeros(3)), uv)
