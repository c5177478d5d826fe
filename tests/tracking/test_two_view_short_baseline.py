"""Two-view initialisation on a short baseline. (The case where one RANSAC run of the essential matrix picks a
near-degenerate solution is covered end to end by the TUM-layout run in tests/integration/test_pipeline_runs.py,
which never initialised in 45 frames before `essential_pose` drew several hypotheses.)"""

from __future__ import annotations

import numpy as np

from dy3dgs.tracking.two_view import essential_pose, two_view_initialise


def short_baseline_pair(seed: int, baseline_m: float = 0.02, noise_px: float = 0.3):
    """Points 2-5 m away seen by two cameras `baseline_m` apart sideways and down (TUM-like intrinsics)."""
    rng = np.random.default_rng(seed)
    K = np.array([[535.4, 0, 320.1], [0, 539.2, 247.6], [0, 0, 1.0]])
    X = np.column_stack([rng.uniform(-2, 2, 600), rng.uniform(-1.5, 1.5, 600), rng.uniform(2, 5, 600)])
    t = np.array([0.6, -0.75, 0.2])
    t = baseline_m * t / np.linalg.norm(t)
    X1 = X + t  # camera 1 = camera 0 moved by -t, no rotation
    uv0 = X[:, :2] / X[:, 2:] * [K[0, 0], K[1, 1]] + K[:2, 2] + rng.normal(0, noise_px, (600, 2))
    uv1 = X1[:, :2] / X1[:, 2:] * [K[0, 0], K[1, 1]] + K[:2, 2] + rng.normal(0, noise_px, (600, 2))
    return uv0, uv1, K, t / np.linalg.norm(t)


def test_essential_pose_returns_the_hypothesis_with_points_in_front():
    uv0, uv1, K, direction = short_baseline_pair(0, baseline_m=0.06)
    count, R, t, in_front = essential_pose(uv0, uv1, K, 1.0)
    assert count == int((in_front > 0).sum()) and count > 0.5 * len(uv0)
    assert abs(float(t.ravel() @ direction)) > 0.95 and np.allclose(R, np.eye(3), atol=0.01)


def test_two_view_initialise_recovers_the_short_baseline_motion():
    uv0, uv1, K, direction = short_baseline_pair(0, baseline_m=0.06)
    init = two_view_initialise(uv0, uv1, K, 1.0, 60, 0.3)
    assert init is not None
    assert float(init.T_c1_c0[:3, 3] @ direction) > 0.95


def test_halves_of_the_tracks_agree_on_a_determined_direction_and_not_on_noise():
    """direction_spread_deg: on a 6 cm baseline (1.1-1.4 degrees of parallax) halves of 600 tracks give the
    same direction to a few degrees; on 5 mm, which the 0.5 px noise buries, they point anywhere."""
    from dy3dgs.tracking.two_view import direction_spread_deg

    for seed in range(3):
        T = np.eye(4)
        uv0, uv1, K, T[:3, 3] = short_baseline_pair(seed, baseline_m=0.06)
        assert direction_spread_deg(T, uv0, uv1, K, 1.0) < 10.0
        uv0, uv1, K, T[:3, 3] = short_baseline_pair(seed, baseline_m=0.005, noise_px=0.5)
        assert direction_spread_deg(T, uv0, uv1, K, 1.0) > 30.0


def test_two_view_initialise_waits_while_the_direction_is_undetermined():
    uv0, uv1, K, _ = short_baseline_pair(0, baseline_m=0.005, noise_px=0.5)
    assert two_view_initialise(uv0, uv1, K, 1.0, 60, 0.0, max_direction_spread_deg=10.0) is None
    uv0, uv1, K, direction = short_baseline_pair(0, baseline_m=0.06)
    init = two_view_initialise(uv0, uv1, K, 1.0, 60, 0.3, max_direction_spread_deg=10.0)
    assert init is not None and float(init.T_c1_c0[:3, 3] @ direction) > 0.95
