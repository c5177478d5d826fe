"""Pose solvers, two-view initialisation and local bundle adjustment on exact synthetic geometry."""

from __future__ import annotations

import numpy as np
import pytest

from dy3dgs.errors import ConfigError
from dy3dgs.geometry import ego_flow, invert, rotation_angle_deg, se3_exp
from dy3dgs.registry import build
from dy3dgs.tracking.bundle_adjustment import local_bundle_adjustment
from dy3dgs.tracking.keyframes import KeyframePolicy
from dy3dgs.tracking.pose_base import PoseInputs, reprojection, solve_pnp_robust
from dy3dgs.tracking.two_view import two_view_initialise

K = np.array([[270.0, 0, 159.5], [0, 270.0, 119.5], [0, 0, 1.0]])
T_TRUE = se3_exp(np.array([0.03, -0.01, 0.02, 0.01, -0.015, 0.004]))


def room_depth():
    v, u = np.mgrid[0:240, 0:320]
    return (2.0 + 0.8 * np.sin(u / 50.0) * np.cos(v / 45.0)).astype(np.float32)


def test_single_pass_recovers_the_motion_despite_a_moving_third_it_is_told_about():
    depth = room_depth()
    flow, _ = ego_flow(depth, K, T_TRUE)
    moving = np.zeros(depth.shape, bool)
    moving[:, :100] = True
    flow[moving] += np.array([3.0, 1.0], np.float32)
    result = build("pose", "single_pass")(PoseInputs(flow, depth, ~moving, K))
    assert result.ok and result.inlier_ratio > 0.95
    assert np.linalg.norm(result.T_c1_c0[:3, 3] - T_TRUE[:3, 3]) < 1e-3


def test_ransac_rejects_outliers_the_mask_missed():
    rng = np.random.default_rng(0)
    points = rng.uniform([-1.5, -1, 1.5], [1.5, 1, 4], (600, 3))
    pixels, _ = reprojection(T_TRUE, points, K)
    pixels[:180] += rng.uniform(-20, 20, (180, 2))
    result = solve_pnp_robust(points, pixels, K, None, 1.0, 200, 30, 0.2, 1.0)
    assert result.ok and 0.65 < result.inlier_ratio < 0.75
    assert rotation_angle_deg(result.T_c1_c0[:3, :3] @ T_TRUE[:3, :3].T) < 0.05


def test_a_failed_solve_falls_back_to_the_prior():
    depth = np.zeros((240, 320), np.float32)
    prior = se3_exp(np.array([0.01, 0, 0, 0, 0, 0]))
    result = build("pose", "single_pass")(PoseInputs(np.zeros((240, 320, 2), np.float32), depth,
                                                      np.ones((240, 320), bool), K, T_c1_c0_prior=prior))
    assert not result.ok and np.allclose(result.T_c1_c0, prior)


def test_iterative_schedule_decreases_to_the_final_threshold():
    pose = build("pose", {"name": "iterative", "rounds": 4, "start_scale": 2.0, "end_scale": 1.0})
    scales = [pose.threshold_scale(r) for r in range(pose.rounds)]
    assert scales[0] == pytest.approx(2.0) and scales[-1] == pytest.approx(1.0)
    assert all(a > b for a, b in zip(scales, scales[1:]))
    assert build("pose", "single_pass").rounds == 1


@pytest.mark.parametrize("cfg", [{"rounds": 0}, {"start_scale": 0.5, "end_scale": 1.0}])
def test_iterative_rejects_bad_schedules(cfg):
    with pytest.raises(ConfigError):
        build("pose", {"name": "iterative", **cfg})


def test_keyframe_interval_below_one_is_a_config_error():
    with pytest.raises(ConfigError, match="keyframe_every"):
        KeyframePolicy(0)
    policy = KeyframePolicy(10, min_tracked=50)
    assert policy.is_keyframe(0, None) and policy.is_keyframe(20, 10) and not policy.is_keyframe(15, 10, 200)
    assert policy.is_keyframe(15, 10, tracked_points=10)


def two_view_pixels(T: np.ndarray, seed: int, noise0_px: float, noise1_px: float, n: int = 400):
    """Pixels of n points 2-5 m in front of camera 0 in camera 0 and in camera T (T_c1_c0), each with Gaussian
    noise of its own standard deviation (none drawn for 0) -> (uv0, uv1)."""
    rng = np.random.default_rng(seed)
    points = rng.uniform([-2, -1.5, 2], [2, 1.5, 5], (n, 3))
    uv0, _ = reprojection(np.eye(4), points, K)
    uv1, _ = reprojection(T, points, K)
    if noise0_px > 0:
        uv0 = uv0 + rng.normal(0, noise0_px, uv0.shape)
    if noise1_px > 0:
        uv1 = uv1 + rng.normal(0, noise1_px, uv1.shape)
    return uv0, uv1


def test_two_view_recovers_rotation_and_translation_direction():
    T = se3_exp(np.array([0.2, 0.02, 0.05, 0.01, 0.03, 0.0]))
    result = two_view_initialise(*two_view_pixels(T, 1, 0.1, 0.1), K)
    assert result is not None and result.good.mean() > 0.9
    direction = T[:3, 3] / np.linalg.norm(T[:3, 3])
    assert np.dot(result.T_c1_c0[:3, 3], direction) > 0.999
    assert rotation_angle_deg(result.T_c1_c0[:3, :3] @ T[:3, :3].T) < 0.1


def test_two_view_refuses_a_pure_rotation():
    T = se3_exp(np.array([0.0, 0.0, 0.0, 0.0, 0.05, 0.0]))
    assert two_view_initialise(*two_view_pixels(T, 2, 0.0, 0.1), K) is None


def test_local_bundle_adjustment_pulls_perturbed_keyframes_back():
    rng = np.random.default_rng(3)
    points = rng.uniform([-2, -1.5, 2], [2, 1.5, 5], (300, 3))
    true_wc = {k: invert(se3_exp(np.array([0.05 * k, 0.01 * k, 0.0, 0.0, 0.01 * k, 0.0]))) for k in range(4)}
    xyz = np.full((300, 3), np.nan)
    xyz[:] = points + rng.normal(0, 0.01, points.shape)
    observations = {}
    for k, T_wc in true_wc.items():
        uv, _ = reprojection(invert(T_wc), points, K)
        observations[k] = (np.arange(300), uv + rng.normal(0, 0.3, uv.shape))
    start = {k: (T if k == 0 else T @ se3_exp(rng.normal(0, 0.01, 6))) for k, T in true_wc.items()}
    result = local_bundle_adjustment(start, observations, xyz, K, fixed={0}, max_nfev=30, max_points=300)
    assert result is not None and result.cost_after < 0.2 * result.cost_before
    before = max(np.linalg.norm(start[k][:3, 3] - true_wc[k][:3, 3]) for k in range(1, 4))
    after = max(np.linalg.norm(result.poses_wc[k][:3, 3] - true_wc[k][:3, 3]) for k in range(1, 4))
    assert after < 0.5 * before
    assert np.allclose(result.poses_wc[0], start[0])


def test_a_tight_refit_sheds_a_movers_pull_that_a_one_pixel_huber_fit_keeps():
    """30 % of the correspondences follow a mover about 1.4 px off the camera's motion: a Huber fit with a 1 px
    corner is pulled centimetres sideways; the quarter-pixel re-fit comes back to the camera's motion."""
    from dy3dgs.geometry import so3_exp
    from dy3dgs.tracking.pose_base import refine_pose_huber, refine_pose_tight, reprojection

    rng = np.random.default_rng(1)
    K = np.array([[267.0, 0, 160], [0, 267.0, 120], [0, 0, 1]])
    points = np.column_stack([rng.uniform(-2, 2, (600, 2)), rng.uniform(2, 5, 600)])
    camera = np.eye(4)
    camera[:3, 3] = [0.0, 0.003, 0.003]
    mover = np.eye(4)
    mover[:3, 3] = [0.03, 0.0, 0.0]
    mover[:3, :3] = so3_exp(np.array([0.0, -0.003, 0.0]))
    pixels = reprojection(camera, points, K)[0] + rng.normal(0, 0.08, (600, 2))
    moving = rng.random(600) < 0.3
    pixels[moving] = reprojection(mover, points[moving], K)[0] + rng.normal(0, 0.08, (moving.sum(), 2))
    loose = refine_pose_huber(np.eye(4), points, pixels, K, 1.0, 10)
    tight = refine_pose_tight(loose, points, pixels, K, 0.25)
    assert np.linalg.norm(loose[:3, 3] - camera[:3, 3]) > 0.002  # pulled by the mover
    assert np.linalg.norm(tight[:3, 3] - camera[:3, 3]) < 0.001


def test_motion_prior_residual_is_the_departure_from_its_centre():
    from dy3dgs.geometry import so3_log
    from dy3dgs.tracking.pose_base import MotionPrior
    centre = se3_exp(np.array([0.02, 0.0, 0.01, 0.0, 0.01, 0.0]))
    delta = np.array([0.003, -0.001, 0.002, 0.004, -0.002, 0.001])
    prior = MotionPrior(centre, translation_sigma=0.01, rotation_sigma=0.01)
    residual = prior.residual(se3_exp(delta) @ centre)
    assert np.allclose(residual, delta, atol=2e-5)  # first order in delta
    # a large turn away from a turned centre: the rotation part is log(R R_centre^T), the left-perturbation order
    T = se3_exp(np.array([0.1, 0, 0, 0.3, -0.2, 0.5]))
    R_centre = centre[:3, :3]
    assert np.allclose(prior.residual(T)[3:], so3_log(T[:3, :3] @ R_centre.T))
    assert not np.allclose(prior.residual(T)[3:], so3_log(R_centre.T @ T[:3, :3]))


def test_a_translation_prior_pulls_an_ambiguous_solve_to_the_constant_velocity_and_none_leaves_it():
    """Far points seen by a narrow camera: a sideways step and a turn explain their pixels nearly alike. Noisy pixels
    then push the solve along that valley; a prior on the change of translation holds the centre near the
    constant-velocity prediction, and the turn still comes from the pixels."""
    rng = np.random.default_rng(1)
    points = rng.uniform([-1.0, -0.8, 6.0], [1.0, 0.8, 6.5], (300, 3))
    truth = se3_exp(np.array([0.004, 0.0, 0.0, 0.0, 0.002, 0.0]))
    pixels, _ = reprojection(truth, points, K)
    pixels += rng.normal(0, 0.3, pixels.shape)
    pose = build("pose", "single_pass")
    with_prior = build("pose", {"name": "single_pass", "motion_prior_px": 0.05})
    inputs = PoseInputs(np.zeros((240, 320, 2), np.float32), None, np.ones((240, 320), bool), K,
                        T_c1_c0_prior=truth, map_points=points, map_pixels=pixels, constant_velocity=truth)
    free, held = pose(inputs).T_c1_c0, with_prior(inputs).T_c1_c0
    free_error = np.linalg.norm(free[:3, 3] - truth[:3, 3])
    held_error = np.linalg.norm(held[:3, 3] - truth[:3, 3])
    assert held_error < 0.3 * free_error
    # measured: 1.27 cm and 0.12 deg off without the prior, 0.002 cm and 0.035 deg with it
    assert rotation_angle_deg(held[:3, :3] @ truth[:3, :3].T) < 0.5 * rotation_angle_deg(free[:3, :3] @ truth[:3, :3].T)
    # without a constant velocity to centre on, the option does nothing
    inputs.constant_velocity = None
    assert np.allclose(with_prior(inputs).T_c1_c0, free)


def test_a_motion_prior_below_zero_is_a_config_error():
    with pytest.raises(ConfigError, match="motion_prior_px"):
        build("pose", {"name": "single_pass", "motion_prior_px": 0.0})
