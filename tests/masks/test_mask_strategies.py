"""The mask strategies on exact two-frame geometry (the ray-cast box room, true relative pose): each cue finds
the moving sphere, the Bayesian fusion beats both, and the configuration errors are one clear line."""

from __future__ import annotations

import numpy as np
import pytest

from dy3dgs.errors import ConfigError
from dy3dgs.eval.masks import mask_scores
from dy3dgs.geometry import invert
from dy3dgs.masks.base import MaskInputs
from dy3dgs.masks.fused import beta_likelihood_ratio, object_posterior
from dy3dgs.masks.residuals import fast_ego_flow
from dy3dgs.registry import build
from repo_testing import CONF

from box_room_scene import BoxRoomScene  # noqa: E402  (on the path by tests/masks/conftest.py)


@pytest.fixture(scope="module")
def pair(box_room_pair):
    """MaskInputs for frames 10 -> 11 of the box room with the true relative pose, plus the true mask."""
    p = box_room_pair
    ego, valid = fast_ego_flow(p.frame0.depth, p.K, p.T_c1_c0)
    return MaskInputs(p.frame0.rgb, p.frame1.rgb, p.flow, p.frame0.depth, ego, valid, 1.0, p.frame1.depth,
                      p.T_c1_c0, p.K), p.truth


def iou(name: str, inputs: MaskInputs, truth: np.ndarray) -> float:
    return mask_scores(build("mask", name)(inputs).mask, truth).iou


def test_none_marks_nothing(pair):
    inputs, _ = pair
    assert not build("mask", "none")(inputs).mask.any()


def test_flow_mask_finds_the_moving_sphere(pair):
    inputs, truth = pair
    assert iou("flow", inputs, truth) > 0.7


def test_fused_beats_flow_and_depth(pair):
    inputs, truth = pair
    fused = iou("fused", inputs, truth)
    assert fused > 0.85
    assert fused > iou("flow", inputs, truth) and fused > iou("depth", inputs, truth)


def test_masks_are_empty_on_a_static_pair():
    scene = BoxRoomScene(spheres=())
    (f0, _, T0), (f1, _, T1) = scene.frames(2)
    K = scene.intrinsics.K
    T = invert(T1) @ T0
    flow = build("flow", "dis")(f0.rgb, f1.rgb)
    ego, valid = fast_ego_flow(f0.depth, K, T)
    inputs = MaskInputs(f0.rgb, f1.rgb, flow, f0.depth, ego, valid, 1.0, f1.depth, T, K)
    for name in ("flow", "depth", "fused"):
        assert build("mask", name)(inputs).mask.mean() < 0.02, name


def test_without_any_pose_every_mask_still_answers(pair):
    inputs, truth = pair
    bare = MaskInputs(inputs.rgb0, inputs.rgb1, inputs.flow)
    for name in ("none", "flow", "depth", "fused"):
        result = build("mask", name)(bare)
        assert result.mask.shape == truth.shape and result.mask.dtype == bool


def test_depth_mask_needs_depth_of_both_frames(pair):
    inputs, _ = pair
    bare = MaskInputs(inputs.rgb0, inputs.rgb1, inputs.flow, inputs.depth0, inputs.ego_flow, inputs.ego_valid,
                      1.0, None, inputs.T_c1_c0, inputs.K)
    result = build("mask", "depth")(bare)
    assert result.depth_mask is None and not result.mask.any()


def test_posterior_grows_with_each_cue_and_a_silent_cue_does_not_veto():
    f = np.array([0.1, 0.5, 0.9])
    post = object_posterior(f, None, 0.5, 3.0, 3.0, 0.2, 0.6, 6.0, 12.0)
    assert np.all(np.diff(post) > 0)
    with_depth = object_posterior(np.array([0.9]), np.array([0.9]), 0.5, 3.0, 3.0, 0.2, 0.6, 6.0, 12.0)
    silent_depth = object_posterior(np.array([0.9]), np.array([0.0]), 0.5, 3.0, 3.0, 0.2, 0.6, 6.0, 12.0)
    assert with_depth[0] > post[2] > 0.95
    assert silent_depth[0] > 0.95  # depth's miss rate: a lateral mover is still dynamic
    assert beta_likelihood_ratio(np.array([0.0]), 3.0, 12.0, 0.6)[0] == pytest.approx(0.6, abs=1e-3)


@pytest.mark.parametrize("threshold", [0.0, 1.0, 1.5, -0.2])
def test_fused_threshold_outside_the_open_unit_interval_is_a_config_error(threshold):
    with pytest.raises(ConfigError, match="threshold"):
        build("mask", {"name": "fused", "threshold": threshold})


def test_mask_configs_build():
    import yaml

    for path in sorted((CONF / "mask").glob("*.yaml")):
        build("mask", yaml.safe_load(path.read_text()))
