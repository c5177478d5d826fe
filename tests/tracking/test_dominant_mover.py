"""A mover that fills much of the view of a still camera: the ego-motion guess and the flow mask must not follow it.

The scene of synth static_camera_person: a person 0.5 m from a nearly still camera, covering 40 % of the view,
before a wall 4.5 m away. Before these fixes the RGB-D tracker took the person's walk for a camera motion of
about 1 cm per frame (7.3 cm ATE on tuning seed 10, where the monocular run, which never moved, scored 2.3).
"""

from __future__ import annotations

import numpy as np

from dy3dgs.geometry import se3_exp
from dy3dgs.masks.base import robust_scale
from dy3dgs.masks.flow_mask import residual_threshold
from dy3dgs.tracking.pose_base import reprojection, solve_pnp_robust, tightest_explanation

K = np.array([[270.0, 0, 159.5], [0, 270.0, 119.5], [0, 0, 1.0]])


def near_person_scene(rng: np.random.Generator):
    """Camera-0 points of a room 1.5-4.7 m deep (60 %) and a walking person at 0.5 m (40 %) whose parts move
    4-11 mm to the side (2-6 px: limbs swing, a walker is not rigid); the camera does not move. -> (points,
    frame-1 pixels with 0.08 px noise, person flags)."""
    n_wall, n_person = 300, 200
    u = rng.uniform(0, 319, n_wall + n_person)
    v = rng.uniform(0, 239, n_wall + n_person)
    z = np.concatenate([rng.uniform(1.5, 4.7, n_wall), rng.uniform(0.45, 0.55, n_person)])
    points = np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=1)
    person = np.arange(len(points)) >= n_wall
    moved = points.copy()
    moved[person, 0] += rng.uniform(0.004, 0.011, n_person)
    pixels, _ = reprojection(np.eye(4), moved, K)
    return points, pixels + rng.normal(0, 0.08, pixels.shape), person


def test_a_still_camera_is_the_tightest_explanation_where_ransac_follows_the_near_person():
    points, pixels, _ = near_person_scene(np.random.default_rng(0))
    # the camera stepping 7.5 mm the other way explains much of the person and keeps most of the room within 1 px
    wrong = se3_exp(np.array([0.0075, 0.0, 0.0, 0.0, 0.0, 0.0]))
    still = np.eye(4)
    # the failure being guarded against: at a 1 px threshold the wrong motion explains more points
    uv_wrong, _ = reprojection(wrong, points, K)
    uv_still, _ = reprojection(still, points, K)
    count = lambda uv: int((np.linalg.norm(uv - pixels, axis=1) < 1.0).sum())  # noqa: E731
    assert count(uv_wrong) > count(uv_still)
    chosen = tightest_explanation((wrong, still), points, pixels, K, 0.25)
    assert chosen is still
    # and RANSAC's own answer, seeded with the still prior, loses to the still camera as well
    ransac = solve_pnp_robust(points, pixels, K, still, 1.0, 60, 30, 0.2, 1.0)
    best = tightest_explanation((ransac.T_c1_c0, still), points, pixels, K, 0.25)
    assert np.linalg.norm(best[:3, 3]) < 1e-3


def test_a_moving_camera_still_wins_over_the_still_hypothesis():
    rng = np.random.default_rng(1)
    points = rng.uniform([-1.5, -1, 1.5], [1.5, 1, 4], (500, 3))
    T_true = se3_exp(np.array([0.02, -0.01, 0.01, 0.004, -0.006, 0.002]))
    pixels, _ = reprojection(T_true, points, K)
    pixels += rng.normal(0, 0.2, pixels.shape)
    chosen = tightest_explanation((np.eye(4), T_true), points, pixels, K, 0.25)
    assert chosen is T_true


def rayleigh(rng: np.random.Generator, sigma: float, shape) -> np.ndarray:
    return np.hypot(rng.normal(0, sigma, shape), rng.normal(0, sigma, shape)).astype(np.float32)


def test_flow_threshold_stays_on_the_static_noise_when_movers_fill_most_of_the_view():
    rng = np.random.default_rng(2)
    residual = rayleigh(rng, 0.1, (240, 320))
    residual[:, :190] = 4.0 + rayleigh(rng, 0.3, (240, 190))  # 59 % of the view moves by 4 px
    flow = np.zeros((240, 320, 2), np.float32)
    threshold = residual_threshold(residual, flow, 3.0, 0.5, 0.0, 1.0)
    assert float(threshold.max()) < 1.0  # the movers (4 px) are flagged
    sample = residual[::4, ::4].ravel()
    assert np.median(sample) + 3.0 * robust_scale(sample) > 4.0  # the median + 3 MAD alone flags none of them


def test_flow_threshold_on_pure_noise_is_the_median_plus_mad_one():
    rng = np.random.default_rng(3)
    residual = rayleigh(rng, 0.4, (240, 320))
    flow = np.zeros((240, 320, 2), np.float32)
    threshold = float(residual_threshold(residual, flow, 3.0, 0.1, 0.0, 1.0).max())
    sample = residual[::4, ::4].ravel()
    old = float(np.median(sample) + 3.0 * robust_scale(sample))
    assert abs(threshold - old) / old < 0.05
