"""The fused mask's monocular pieces: a map-rendered depth is never used to outline movers, the temporal
(HMM) prior, texture-weighted flow evidence, and the pose exclusion that is a superset of the mask."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from dy3dgs.errors import ConfigError
from dy3dgs.eval.masks import mask_scores
from dy3dgs.masks.base import MaskInputs, MaskResult
from dy3dgs.masks.fused import FusedMask
from dy3dgs.masks.residuals import fast_ego_flow
from dy3dgs.registry import build

from box_room_scene import BoxRoomScene  # noqa: E402  (on the path by tests/masks/conftest.py)


@pytest.fixture(scope="module")
def scene_pair(box_room_pair):
    """(MaskInputs of frames 10 -> 11 as a monocular tracker sees them: true pose, the depth a map of the static
    scene renders for frame 10 (no sphere) as depth0, no depth of frame 11; the true mask)."""
    p = box_room_pair
    static_depth = BoxRoomScene(spheres=()).render(p.frame0.timestamp)[1]
    ego, valid = fast_ego_flow(static_depth, p.K, p.T_c1_c0)
    return MaskInputs(p.frame0.rgb, p.frame1.rgb, p.flow, static_depth, ego, valid, 1.0, None, p.T_c1_c0, p.K), p.truth


def test_a_map_depth_is_not_used_to_outline_movers(scene_pair, monkeypatch):
    inputs, truth = scene_pair
    fused = FusedMask()

    def no_snapping(*_args, **_kwargs):
        raise AssertionError("snapped to the segments of a depth that cannot show the mover")

    monkeypatch.setattr(fused, "_snap_to_segments", no_snapping)
    result = fused(replace(inputs, depth0_from_map=True))
    assert mask_scores(result.mask, truth).iou > 0.6
    # the same depth taken for an observation is snapped to: the sphere has no segment of its own there, and
    # the mask is cut back to the background's segments (the bug this flag fixes)
    with pytest.raises(AssertionError, match="snapped"):
        fused(replace(inputs, depth0_from_map=False))


def test_the_pose_exclusion_covers_the_mask_and_every_flow_flagged_pixel(scene_pair):
    inputs, _ = scene_pair
    result = FusedMask()(replace(inputs, depth0_from_map=True))
    assert result.pose_exclude is not None
    assert not (result.mask & ~result.pose_exclude).any()
    assert not (result.flow_mask & ~result.pose_exclude).any()
    plain = MaskResult(mask=result.mask)
    assert plain.unsafe_for_pose is plain.mask


def temporal_prior(fused: FusedMask, previous: np.ndarray) -> np.ndarray:
    """Prior of one object covering a 4x4 image whose previous P(dynamic) map is `previous`."""
    rows, cols = np.nonzero(np.ones((4, 4), bool))
    inputs = MaskInputs(np.zeros((4, 4, 3), np.uint8), np.zeros((4, 4, 3), np.uint8), np.zeros((4, 4, 2), np.float32),
                        previous_probability=previous)
    labels = np.zeros(len(rows), np.int64)
    return fused._temporal_prior(inputs, labels, rows, cols, np.array([16.0]), (slice(None), slice(None)))


def test_the_temporal_prior_is_the_hmm_prediction_with_asymmetric_transitions():
    fused = FusedMask(prior=0.5, stay=0.9)
    assert temporal_prior(fused, np.full((4, 4), 1.0, np.float32))[0] == pytest.approx(0.9)
    assert temporal_prior(fused, np.full((4, 4), 0.2, np.float32))[0] == pytest.approx(0.9 * 0.2 + 0.5 * 0.8)
    # judged static before: no memory of it, the prior never drops far below a new object's
    assert temporal_prior(fused, np.full((4, 4), 0.01, np.float32))[0] > 0.49
    # not seen before (no candidate there): a new object
    assert temporal_prior(fused, np.zeros((4, 4), np.float32))[0] == pytest.approx(0.5)


def test_a_slow_mover_is_accepted_once_its_evidence_accumulates(scene_pair):
    """Weak evidence every frame (flow threshold tripled, so only part of the sphere is flagged): rejected at
    first sight, accepted once the same evidence has been carried as the prior; without memory (stay = prior)
    never."""
    inputs, truth = scene_pair
    weak = replace(inputs, depth0_from_map=True, threshold_scale=3.0)

    def ious(fused: FusedMask) -> list[float]:
        results = [fused(weak)]
        for _ in range(4):
            results.append(fused(replace(weak, previous_probability=results[-1].probability)))
        return [mask_scores(r.mask, truth).iou for r in results]

    filtered = ious(FusedMask())
    assert filtered[0] < 0.1 and filtered[-1] > 0.6
    assert max(ious(FusedMask(stay=0.5))) < 0.1


def test_texture_weights_plain_areas_down_and_can_be_switched_off():
    rng = np.random.default_rng(0)
    rgb = np.full((60, 80, 3), 128, np.uint8)
    rgb[:, 40:] = rng.integers(0, 255, (60, 40, 3), dtype=np.uint8)
    weight = FusedMask()._texture_weight(rgb)
    assert weight[:, 5:30].max() == pytest.approx(0.05)
    assert np.median(weight[:, 50:75]) > 0.9
    assert (FusedMask(texture_percentile=None)._texture_weight(rgb) == 1).all()


@pytest.mark.parametrize("options", [{"stay": 0.4}, {"stay": 1.0}, {"texture_percentile": 0}, {"texture_percentile": 101},
                                     {"split_by_region": "yes"}, {"texture_tempered_flow": True}])
def test_bad_temporal_or_texture_options_are_config_errors(options):
    with pytest.raises(ConfigError, match="mask."):
        build("mask", {"name": "fused", **options})


def test_the_depth_gate_drops_the_background_in_an_objects_halo_and_keeps_the_object():
    """A walker 1 m away whose mask bled 6 px onto the wall 3 m behind (the flow's halo): the gate cuts the
    halo at the object's own depth; a second, farther object keeps its pixels (each object its own depth)."""
    h, w = 120, 160
    depth = np.full((h, w), 3.0, np.float32)
    depth[30:90, 30:60] = 1.0  # the near walker
    depth[40:80, 110:130] = 2.5  # a walker farther away, in front of the same wall
    truth = depth < 2.9
    grown = cv2.dilate(truth.astype(np.uint8), np.ones((13, 13), np.uint8)).astype(bool)  # + 6 px of halo
    core = cv2.erode(truth.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)  # what the flow flagged
    gated = FusedMask(depth_gate_rel=0.15)._gate_by_depth(grown, core, depth)
    assert (gated & truth).sum() >= 0.97 * truth.sum()
    assert (gated & ~truth).sum() <= 0.05 * (grown & ~truth).sum()


@pytest.mark.parametrize("per_object", [True, False])
def test_two_touching_movers_are_each_gated_against_their_own_depth(per_object):
    """A ball 1 m away whose outline touches a walker 2 m away, before a wall 4 m away: one connected region of
    the mask. Gated as one region, the walker lies beyond the ball's depth limit and is cut away whole; gated per
    K-means object (the objects the posterior judged), each keeps its pixels and only the wall halo goes."""
    h, w = 120, 160
    depth = np.full((h, w), 4.0, np.float32)
    depth[60:110, 20:70] = 1.0  # the ball (its core is the larger part of the region: its depth is the median)
    depth[30:100, 70:90] = 2.0  # the walker, touching it
    truth = depth < 3.9
    grown = cv2.dilate(truth.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)  # + 4 px of halo
    core = cv2.erode(truth.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    objects = np.zeros((h, w), np.int32)  # the K-means objects: nearest of the two centres
    cols = np.arange(w)[None, :].repeat(h, 0)
    objects[grown] = np.where(cols[grown] < 70, 1, 2)
    gated = FusedMask(depth_gate_rel=0.25)._gate_by_depth(grown, core, depth, objects if per_object else None)
    walker = depth == 2.0
    if per_object:
        assert (gated & walker).sum() >= 0.95 * walker.sum()
        assert (gated & truth).sum() >= 0.95 * truth.sum()
    else:
        assert (gated & walker).sum() <= 0.05 * walker.sum()
    assert (gated & ~truth).sum() <= 0.05 * (grown & ~truth).sum()


def test_the_fused_mask_cuts_pixels_leaving_the_view_but_the_pose_still_avoids_them():
    """The camera slides right: the left 11 columns of frame t-1 leave the view and their flow is the matcher's
    extrapolation (zero), a strip of large residuals. The fused mask keeps the real mover and not the strip; the
    pose's exclusion keeps both (the setting null keeps the strip in the mask too)."""
    from dy3dgs.geometry import se3_exp

    K = np.array([[270.0, 0, 159.5], [0, 270.0, 119.5], [0, 0, 1.0]])
    depth = np.full((240, 320), 2.0, np.float32)
    T_slide = se3_exp(np.array([-0.08, 0.0, 0.0, 0.0, 0.0, 0.0]))
    ego, valid = fast_ego_flow(depth, K, T_slide)
    flow = ego.copy()
    flow[:, :11] = 0.0
    flow[100:140, 150:190] += np.array([0.0, 5.0], np.float32)
    rgb = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    inputs = MaskInputs(rgb, rgb, flow, depth, ego, valid, 1.0, None, T_slide, K, depth0_from_map=True)
    cut = FusedMask(halo_px=0)(inputs)
    kept = FusedMask(halo_px=0, flow={"exit_margin_px": None})(inputs)
    assert cut.mask[105:135, 155:185].mean() > 0.9
    assert cut.mask[:, :8].mean() < 0.01 < 0.5 < kept.mask[:, :8].mean()
    assert cut.unsafe_for_pose[:, :8].mean() > 0.5


def plain_strip_with_flow_noise(inputs: MaskInputs, truth: np.ndarray) -> MaskInputs:
    """The scene pair with a plain grey strip painted along the top of frame t-1, where the flow is given a
    3 px jitter that no camera motion explains: what DIS does on a textureless ceiling."""
    rgb0, flow = inputs.rgb0.copy(), inputs.flow.copy()
    strip = np.zeros(truth.shape, bool)
    strip[2:40, 10:-10] = True
    assert not (strip & truth).any()
    rgb0[strip] = 128
    jitter = np.random.default_rng(0).normal(0.0, 3.0, (int(strip.sum()), 2)).astype(np.float32)
    flow[strip] += jitter
    return replace(inputs, rgb0=rgb0, flow=flow, depth0_from_map=True)


def test_a_plain_strip_of_flow_noise_is_its_own_object_and_is_not_judged_moving(scene_pair):
    """A textureless strip whose flow is noise, apart from the moving sphere. Cut into its own object by the
    connected candidate regions and with its flow evidence tempered by its texture, it is left out and the sphere
    kept; judged together with the sphere (one K-means object) it shares the sphere's verdict."""
    inputs, truth = scene_pair
    noisy = plain_strip_with_flow_noise(inputs, truth)
    top = np.zeros(truth.shape, bool)
    top[:42] = True
    split = FusedMask(split_by_region="always", texture_tempered_flow="always", objects=1)(noisy)
    assert not (split.mask & top).any()
    assert mask_scores(split.mask, truth).iou > 0.6
    assert (split.pose_exclude & top).any()  # the pose still keeps away from what the flow cue flagged
    merged = FusedMask(objects=1, split_by_region="never", texture_tempered_flow="never")(noisy)
    assert (merged.mask & top).sum() > 100


def test_the_region_and_texture_options_apply_by_default_only_with_a_network_depth():
    class NetworkSource:
        def reference_for(self, depth):
            return None

    fused = FusedMask()
    assert not fused._applies(fused.split_by_region) and not fused._applies(fused.texture_tempered_flow)
    fused.attach_depth_source(NetworkSource())
    assert fused._applies(fused.split_by_region) and fused._applies(fused.texture_tempered_flow)
    assert FusedMask(split_by_region="always")._applies("always")
    assert not FusedMask()._applies("never")


def test_the_depth_gate_spares_what_both_cues_flag():
    """Two movers touching in the image, one object: the farther one lies beyond the nearer one's depth limit. Cut
    away by the gate unless both cues flagged it."""
    depth = np.full((40, 60), 4.0, np.float32)  # the wall
    mask = np.zeros((40, 60), bool)
    mask[10:30, 10:30] = True  # the nearer mover, 1.5 m
    mask[12:28, 30:45] = True  # the farther one, 2.5 m, touching it
    depth[10:30, 10:30] = 1.5
    depth[12:28, 30:45] = 2.5
    flow_flags = mask.copy()
    flow_flags[:, 30:] = False  # the flow cue's core is the nearer mover: its depth sets the limit
    both = np.zeros_like(mask)
    both[12:28, 30:45] = True
    fused = FusedMask(min_object_frac=0.01)
    cut = fused._gate_by_depth(mask, flow_flags, depth)
    assert not cut[12:28, 32:45].any() and cut[12:28, 12:28].all()
    kept = fused._gate_by_depth(mask, flow_flags, depth, spared=both)
    assert kept[13:27, 31:44].all() and kept[12:28, 12:28].all()


def test_a_sparse_observed_depth_without_a_depth_cue_is_gated_without_error(scene_pair):
    """An observed depth too sparse to segment (a sensor's with dropouts) and no depth for frame t: no depth cue,
    so the gate has nothing to spare and must still run."""
    inputs, truth = scene_pair
    sparse = inputs.depth0.copy()
    sparse[np.arange(len(sparse)) % 3 != 0] = 0.0  # two rows in three unknown: below the 50 % depth segments need
    result = FusedMask()(replace(inputs, depth0=sparse, depth1=None, depth0_from_map=False))
    assert result.depth_mask is None
    assert mask_scores(result.mask, truth).iou > 0.3
