"""The depth cue D_m with a monocular network depth: the network's depth of frame t-1 against the static map's
depth it was aligned to (`MapAlignedDepth.reference_for`). On the box room: the moving sphere stands in front of
the map's points and is found whole, with or without motion along the ray; a static frame gives nothing; the
fused mask takes the cue; a source without map references (sensor depth) leaves the mask unchanged."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from dy3dgs.depth.map_aligned import MapAlignedDepth
from dy3dgs.eval.masks import mask_scores
from dy3dgs.masks.base import MaskInputs
from dy3dgs.masks.depth_mask import DepthMask
from dy3dgs.masks.fused import FusedMask
from dy3dgs.masks.residuals import fast_ego_flow

from box_room_scene import BoxRoomScene  # noqa: E402  (on the path by tests/masks/conftest.py)


def network_like(depth: np.ndarray) -> np.ndarray:
    """What a 128x96 network upsampled to 320x240 sees: the depth blurred over its internal pixels, with a
    smooth 5 % error across the view (the alignment is never exact)."""
    h, w = depth.shape
    small = cv2.resize(depth, (128, 96), interpolation=cv2.INTER_AREA)
    up = cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)
    return (up * (1.0 + 0.05 * np.linspace(-1, 1, w)[None, :])).astype(np.float32)


def sparse_points(depth: np.ndarray, step: int = 6) -> np.ndarray:
    """The map as the tracker splats it: known only on a sparse grid of points."""
    out = np.zeros_like(depth)
    out[::step, ::step] = depth[::step, ::step]
    return out


class RememberingSource(MapAlignedDepth):
    """A network source whose last output was `aligned`, aligned to the map depth `reference`."""

    def __init__(self, aligned: np.ndarray, reference: np.ndarray) -> None:
        super().__init__()
        self._recent = [(aligned.copy(), reference)]


@pytest.fixture(scope="module")
def network_pair(box_room_pair):
    p = box_room_pair
    depth0, depth1 = network_like(p.frame0.depth), network_like(p.frame1.depth)
    static_map = sparse_points(BoxRoomScene(spheres=()).render(p.frame0.timestamp)[1])
    ego, valid = fast_ego_flow(depth0, p.K, p.T_c1_c0)
    inputs = MaskInputs(p.frame0.rgb, p.frame1.rgb, p.flow, depth0, ego, valid, 1.0, depth1, p.T_c1_c0, p.K)
    return inputs, static_map, p.truth


def test_the_mover_in_front_of_the_map_is_found_whole(network_pair):
    inputs, static_map, truth = network_pair
    alone = DepthMask()(inputs)
    cue = DepthMask()
    cue.attach_depth_source(RememberingSource(inputs.depth0, static_map))
    with_map = cue(inputs)
    assert mask_scores(with_map.mask, truth).iou > 0.8
    assert mask_scores(with_map.mask, truth).iou > mask_scores(alone.mask, truth).iou + 0.3


def test_a_depth_the_source_did_not_produce_gets_no_map_cue(network_pair):
    inputs, static_map, _ = network_pair
    cue = DepthMask()
    cue.attach_depth_source(RememberingSource(inputs.depth0 + 0.01, static_map))  # another frame's output
    assert cue.nearer_than_map(inputs) is None


def test_a_scene_that_agrees_with_its_map_gives_nothing(network_pair):
    inputs, _, _ = network_pair
    cue = DepthMask()
    # the map has points on the sphere too (a static sphere): nothing stands in front of the map
    cue.attach_depth_source(RememberingSource(inputs.depth0, sparse_points(inputs.depth0)))
    in_front, known = cue.nearer_than_map(inputs)
    assert known.sum() > 1000 and in_front.mean() < 0.005


def test_the_fused_mask_takes_the_network_cue(network_pair):
    inputs, static_map, truth = network_pair
    fused = FusedMask()
    fused.attach_depth_source(RememberingSource(inputs.depth0, static_map))
    result = fused(inputs)
    assert result.depth_mask is not None and result.depth_mask.any()
    assert mask_scores(result.mask, truth).iou > 0.8


def test_a_source_without_map_references_leaves_the_mask_as_it_was(network_pair):
    inputs, _, _ = network_pair
    cue = DepthMask()
    cue.attach_depth_source(object())  # e.g. SensorDepth: no reference_for
    assert cue.depth_source is None
    assert np.array_equal(cue(inputs).mask, DepthMask()(inputs).mask)


def test_a_network_depth_is_not_used_to_snap_the_mask(network_pair, monkeypatch):
    """A network's depth is smooth across object edges (it runs at 128x96): its depth segments leak into the
    background, and snapping the mask to them dropped most of the object (generated box scene, tuning seeds
    10-11: fused IoU 0.26 snapped, 0.67 not). With a network source the mask is shrunk by `halo_px` instead;
    a sensor's depth (no source attached) is still snapped to."""
    inputs, static_map, truth = network_pair
    snapped = []
    original = FusedMask._snap_to_segments
    monkeypatch.setattr(FusedMask, "_snap_to_segments",
                        lambda self, *a: snapped.append(True) or original(self, *a))
    fused = FusedMask()
    fused.attach_depth_source(RememberingSource(inputs.depth0, static_map))
    assert mask_scores(fused(inputs).mask, truth).iou > 0.8 and not snapped
    FusedMask()(inputs)
    assert snapped
