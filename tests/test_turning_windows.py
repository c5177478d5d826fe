"""results/turning_windows.py: a turn read as a sideways translation shows in its window figures."""

import numpy as np

from dy3dgs.geometry import se3_exp
from results.turning_windows import window_figures


def _path(turn_rad: float, step_m: np.ndarray, n: int = 31) -> np.ndarray:
    """n camera-to-world poses, each step turning by turn_rad about the camera's y axis and moving step_m (3,)
    in the camera's own frame."""
    poses = [np.eye(4)]
    for _ in range(n - 1):
        poses.append(poses[-1] @ se3_exp(np.r_[step_m, 0.0, turn_rad, 0.0]))
    return np.stack(poses)


def test_a_perfect_estimate_has_no_errors_and_its_true_figures():
    gt = _path(np.radians(1.8), np.array([0.0, 0.0, 0.003]))
    rows = window_figures(gt, gt.copy(), 15)
    assert [r["frames"] for r in rows] == ["0-15", "15-30"]
    for r in rows:
        assert abs(r["true_turn_deg"] - 1.8) < 1e-6 and r["rotation_error_deg"] < 1e-5
        assert r["direction_error_deg"] < 1e-3 and r["position_error_cm"] < 1e-9
        assert abs(r["est_step_cm"] - r["true_step_cm"]) < 1e-9


def test_a_turn_partly_read_as_sideways_translation_shows_as_direction_and_rotation_error():
    gt = _path(np.radians(1.8), np.array([0.0, 0.0, 0.003]))
    est = _path(np.radians(1.5), np.array([0.01, 0.0, 0.0]))  # less turn, a sideways step instead of forward
    counts = np.column_stack([np.arange(31), np.full(31, 900), np.full(31, 50), np.full(31, 20.0)])
    rows = window_figures(est, gt, 15, counts)
    assert all(r["direction_error_deg"] > 80 for r in rows)
    assert all(abs(r["rotation_error_deg"] - 0.3) < 0.01 for r in rows)
    assert all(r["est_step_cm"] > 3 * r["true_step_cm"] for r in rows)
    assert rows[0]["mapped"] == 50 and rows[0]["mapped_spread_px"] == 20
