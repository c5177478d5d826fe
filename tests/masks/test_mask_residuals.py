"""Motion residuals: zero for a static scene under the true motion, large on a moving patch."""

from __future__ import annotations

import numpy as np
import pytest

from dy3dgs.geometry import ego_flow, se3_exp
from dy3dgs.masks.base import clean_mask, robust_scale
from dy3dgs.masks.residuals import (depth_consistency, epipolar_residual, fast_ego_flow, gric, model_free_residual,
                                    motion_residual)

K = np.array([[270.0, 0, 159.5], [0, 270.0, 119.5], [0, 0, 1.0]])
T = se3_exp(np.array([0.04, -0.01, 0.02, 0.01, -0.02, 0.005]))


def scene_depth():
    rng = np.random.default_rng(0)
    v, u = np.mgrid[0:240, 0:320]
    return (2.0 + 0.5 * np.sin(u / 40.0) + 0.3 * np.cos(v / 30.0) + 0.01 * rng.random((240, 320))).astype(np.float32)


def test_fast_ego_flow_matches_the_reference():
    depth = scene_depth()
    reference, valid = ego_flow(depth, K, T)
    fast, fast_valid = fast_ego_flow(depth, K, T)
    assert (valid == fast_valid).all()
    assert np.abs(reference - fast)[valid].max() < 1e-3


def test_epipolar_bound_is_zero_for_static_flow_and_positive_off_the_epipolar_line():
    flow, _ = ego_flow(scene_depth(), K, T)
    assert epipolar_residual(flow, K, T).max() < 1e-3
    shifted = flow.copy()
    shifted[100:140, 100:160] += np.array([0.0, 4.0], np.float32)
    r = epipolar_residual(shifted, K, T)
    assert np.median(r[100:140, 100:160]) > 1.0


def test_motion_residual_without_depth_uses_the_epipolar_bound():
    flow, valid = ego_flow(scene_depth(), K, T)
    no_depth = np.zeros_like(valid)
    r = motion_residual(flow, flow, no_depth, K, T)
    assert np.isfinite(r).all() and r.max() < 1e-3


@pytest.mark.parametrize("selection", ["inliers", "gric"])
def test_model_free_residual_flags_a_patch_that_moves_differently(selection):
    flow, _ = ego_flow(scene_depth(), K, T)
    flow[60:120, 200:260] += np.array([5.0, -3.0], np.float32)
    r = model_free_residual(flow, selection=selection)
    # Sampson distance sees only the part of the motion across the epipolar lines
    assert np.median(r[60:120, 200:260]) > 1.0 > 0.3 > np.median(r[150:, :150])


def test_an_unknown_model_selection_is_refused():
    from dy3dgs.errors import ConfigError
    from dy3dgs.masks.flow_mask import FlowMask

    with pytest.raises(ValueError, match="model selection"):
        model_free_residual(np.zeros((40, 40, 2), np.float32), selection="ransac")
    with pytest.raises(ConfigError, match="model_selection"):
        FlowMask(model_selection="ransac")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_nearly_still_camera_does_not_let_the_fundamental_matrix_explain_a_mover(seed):
    """A camera that barely moves (0.2-0.5 px of background flow, some parallax) and a patch of a fifth of the
    view moving 2.5 px: counting inliers at 1 px chose the fundamental matrix, which bent its epipolar lines
    through the patch (residual there 0.005-0.1 px); GRIC picks the homography, and the patch stands out."""
    rng = np.random.default_rng(seed)
    small = se3_exp(np.array([0.002, 0.001, 0.0, 0.0005, -0.0008, 0.0002]) * (1.0 + rng.random()))
    flow, _ = ego_flow(scene_depth(), K, small)
    assert np.median(np.linalg.norm(flow, axis=2)) < 0.6
    direction = rng.normal(size=2)
    flow[40:160, 170:300] += (2.5 * direction / np.linalg.norm(direction)).astype(np.float32)
    counted = model_free_residual(flow, selection="inliers")
    assert np.median(counted[40:160, 170:300]) < 0.5  # the default rule's blind spot
    r = model_free_residual(flow, selection="gric")
    assert np.median(r[40:160, 170:300]) > 1.5
    assert np.median(r[150:, :150]) < 0.3


def test_gric_prefers_the_simpler_model_unless_the_errors_pay_for_the_complex_one():
    n = 500
    exact = np.full(n, 0.1)
    # both fit to the noise: the homography (dimension 2) wins
    assert gric(exact, 0.5, 2, 8) < gric(exact, 0.5, 3, 7)
    # an outlier costs the homography at most 4 noise variances, the fundamental matrix's extra dimension
    # log(4) per point: it wins once the homography misses more than about a third of the points (parallax)
    for missed, fundamental_wins in [(0.25, False), (0.5, True)]:
        parallax = exact.copy()
        parallax[: int(missed * n)] = 3.0
        assert (gric(parallax, 0.5, 2, 8) > gric(exact, 0.5, 3, 7)) == fundamental_wins


def test_depth_consistency_flags_a_patch_that_moved_in_depth():
    d0 = scene_depth()
    flow, _ = ego_flow(d0, K, T)
    from dy3dgs.geometry import backproject, project, transform_points

    pts = transform_points(T, backproject(d0, K))
    uv, z = project(pts, K)
    d1 = np.zeros_like(d0)
    u = np.clip(np.rint(uv[..., 0]).astype(int), 0, 319)
    v = np.clip(np.rint(uv[..., 1]).astype(int), 0, 239)
    d1[v, u] = z
    d1[d1 == 0] = 2.0
    moved = d1.copy()
    moved[80:140, 120:200] *= 0.7
    rel, valid = depth_consistency(d0, moved, K, T)
    assert np.median(rel[valid][:1000]) < 0.02
    assert (rel[valid] > 0.2).sum() > 1000


def test_robust_scale_and_clean_mask():
    rng = np.random.default_rng(1)
    sample = np.concatenate([rng.normal(0, 1, 10000), np.full(3000, 50.0)])
    assert 0.9 < robust_scale(sample) < 1.5
    mask = np.zeros((60, 60), bool)
    mask[10:40, 10:40] = True
    mask[50, 50] = True
    cleaned = clean_mask(mask, 3, 3, 20)
    assert cleaned[25, 25] and not cleaned[50, 50]


@pytest.mark.parametrize("margin", [None, 3.0])
def test_pixels_leaving_the_view_are_not_judged_when_an_exit_margin_is_set(margin):
    """The camera slides right, so the image content moves ~11 px left and the left 11 columns of frame t-1 leave
    the view. There a matcher can only extrapolate (here: zero flow), a strip of large residuals along the
    border. With an exit margin the mask does not judge those pixels (the pose still avoids them); the real mover in
    the middle is flagged either way."""
    from dy3dgs.masks.base import MaskInputs
    from dy3dgs.masks.flow_mask import FlowMask

    depth = np.full((240, 320), 2.0, np.float32)
    T_slide = se3_exp(np.array([-0.08, 0.0, 0.0, 0.0, 0.0, 0.0]))
    ego, valid = fast_ego_flow(depth, K, T_slide)
    assert -12 < np.median(ego[..., 0]) < -10
    flow = ego.copy()
    flow[:, :11] = 0.0  # leaving: the matcher's extrapolation
    flow[100:140, 150:190] += np.array([0.0, 5.0], np.float32)  # a mover
    rgb = np.zeros((240, 320, 3), np.uint8)
    inputs = MaskInputs(rgb, rgb, flow, depth, ego, valid, 1.0, None, T_slide, K)
    result = FlowMask(exit_margin_px=margin)(inputs)
    mask = result.mask
    assert mask[105:135, 155:185].mean() > 0.9
    strip = mask[:, :8].mean()
    assert strip < 0.01 if margin is not None else strip > 0.5
    assert result.unsafe_for_pose[:, :8].mean() > 0.5  # the pose avoids the strip either way


def test_a_negative_exit_margin_is_a_config_error():
    from dy3dgs.errors import ConfigError
    from dy3dgs.masks.flow_mask import FlowMask

    with pytest.raises(ConfigError, match="mask.exit_margin_px"):
        FlowMask(exit_margin_px=-1)


def test_the_exit_cut_at_mask_pixels_equals_the_cut_by_the_whole_view():
    """`without_leaving` judges only the mask's pixels (the tracker's hot path); it must cut exactly what
    `leaving_view` over the whole frame says, with ego flow where valid and the observed flow elsewhere."""
    from dy3dgs.masks.base import MaskInputs
    from dy3dgs.masks.flow_mask import FlowMask

    rng = np.random.default_rng(4)
    depth = np.where(rng.random((240, 320)) < 0.7, 2.0, 0.0).astype(np.float32)
    ego, valid = fast_ego_flow(depth, K, se3_exp(np.array([-0.05, 0.02, 0.0, 0.0, 0.03, 0.0])))
    flow = (ego + rng.normal(0, 3, ego.shape)).astype(np.float32)
    mask = np.zeros((240, 320), bool)
    mask[:, :40] = mask[200:, :] = mask[90:150, 100:220] = True
    rgb = np.zeros((240, 320, 3), np.uint8)
    inputs = MaskInputs(rgb, rgb, flow, depth, ego, valid)
    cue = FlowMask(exit_margin_px=3.0)
    expected = clean_mask(mask & ~cue.leaving_view(inputs), 0, 0, 50)
    assert 0 < (mask & cue.leaving_view(inputs)).sum() < mask.sum()  # the case cuts some, not all
    assert np.array_equal(cue.without_leaving(mask, inputs, 50), expected)
    no_ego = MaskInputs(rgb, rgb, flow)
    assert np.array_equal(cue.without_leaving(mask, no_ego, 50),
                          clean_mask(mask & ~cue.leaving_view(no_ego), 0, 0, 50))
