"""The rolling-shutter correction against an exact row-by-row projection of a turning camera."""

import numpy as np
import pytest

from dy3dgs.geometry import so3_exp
from dy3dgs.tracking.rolling_shutter import correct_rolling_shutter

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
