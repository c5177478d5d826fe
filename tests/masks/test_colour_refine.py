"""The colour refinement of a mask's boundary (dy3dgs/masks/colour_refine.py)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from dy3dgs.masks.colour_refine import colour_codes, refine_by_colour


def _disc_scene(seed: int = 0):
    """A 120x160 frame: a plain blue disc (the mover, radius 25 px) on a background of random warm-coloured
    2x2 blocks (a texture whose colours the ring around the disc samples well) -> (HxWx3 uint8 frame, HxW bool
    true mask)."""
    rng = np.random.default_rng(seed)
    blocks = rng.integers(0, 256, (60, 80, 3)).astype(np.uint8)
    blocks[..., 2] //= 4  # the background has little blue
    rgb = cv2.resize(blocks, (160, 120), interpolation=cv2.INTER_NEAREST)
    truth = np.zeros((120, 160), np.uint8)
    cv2.circle(truth, (80, 60), 25, 1, -1)
    rgb[truth.astype(bool)] = (40, 60, 220)
    return rgb, truth.astype(bool)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def _grown(mask: np.ndarray, px: int) -> np.ndarray:
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * px + 1, 2 * px + 1))
    return cv2.dilate(mask.astype(np.uint8), kernel).astype(bool)


def _shrunk(mask: np.ndarray, px: int) -> np.ndarray:
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * px + 1, 2 * px + 1))
    return cv2.erode(mask.astype(np.uint8), kernel).astype(bool)


@pytest.mark.parametrize("seed", [0, 1])
def test_a_halo_is_cut_back_to_the_objects_edge(seed):
    rgb, truth = _disc_scene(seed)
    haloed = _grown(truth, 4)
    refined = refine_by_colour(haloed, rgb, band_px=3, iterations=2)
    assert _iou(haloed, truth) < 0.8
    assert _iou(refined, truth) > 0.95


def test_a_mask_that_falls_short_of_the_edge_grows_to_it():
    rgb, truth = _disc_scene()
    short = _shrunk(truth, 3)
    refined = refine_by_colour(short, rgb, band_px=3, iterations=1)
    assert _iou(refined, truth) > _iou(short, truth) + 0.1
    assert _iou(refined, truth) > 0.95


def test_the_boundary_moves_by_at_most_the_band_per_iteration():
    rgb, truth = _disc_scene()
    # a mask that is wrong by a lot: a square over the disc and the background beside it
    square = np.zeros_like(truth)
    square[20:100, 40:140] = True
    for band, iterations in [(2, 1), (3, 2)]:
        refined = refine_by_colour(square, rgb, band_px=band, iterations=iterations)
        reach = band * iterations
        far_inside, far_outside = _shrunk(square, reach + 1), ~_grown(square, reach + 1)
        assert refined[far_inside].all() and not refined[far_outside].any()
        assert (refined != square).any()


def test_off_empty_and_unlearnable_masks_are_returned_unchanged():
    rgb, truth = _disc_scene()
    haloed = _grown(truth, 4)
    assert refine_by_colour(haloed, rgb, band_px=0) is haloed
    empty = np.zeros_like(truth)
    assert not refine_by_colour(empty, rgb, band_px=3).any()
    speck = np.zeros_like(truth)
    speck[60:63, 80:83] = True  # 9 pixels: too few to learn the mover's colours from
    assert np.array_equal(refine_by_colour(speck, rgb, band_px=3), speck)


def test_colour_codes_index_a_bins_cubed_histogram_and_bad_bins_are_refused():
    rgb = np.array([[[0, 0, 0], [255, 255, 255], [255, 0, 0]]], np.uint8)
    assert colour_codes(rgb, 8).tolist() == [[0, 511, 7 * 64]]
    with pytest.raises(ValueError, match="power of 2"):
        refine_by_colour(np.ones((4, 4), bool), np.zeros((4, 4, 3), np.uint8), band_px=1, bins=6)


def _tracker(band_px: int):
    from dy3dgs.registry import build
    from dy3dgs.tracking.tracker import Tracker
    from dy3dgs.types import Intrinsics

    return Tracker(Intrinsics(150.0, 150.0, 79.5, 59.5, 160, 120), build("flow", "dis"), build("depth", "map"),
                   build("mask", "fused"), build("pose", "single_pass"), mask_colour_band_px=band_px,
                   process_width=160, process_height=120)


def test_the_tracker_carries_the_refined_mask_and_keeps_what_it_added_out_of_the_pose():
    from dy3dgs.masks.base import MaskResult

    rgb, truth = _disc_scene()
    haloed, still = _grown(truth, 4), np.zeros(truth.shape + (2,), np.float32)
    assert np.array_equal(_tracker(0)._carried_mask(haloed, still, rgb), haloed)
    refined = _tracker(3)._carried_mask(haloed, still, rgb)
    assert _iou(refined, truth) > 0.95
    # a refinement that grows the mask (a strategy's mask short of the edge) must not hand those pixels to the pose
    short = _shrunk(truth, 3)
    grown = _tracker(3)._carried_mask(short, still, rgb)
    unsafe = _tracker(3)._carry_unsafe(MaskResult(mask=short, pose_exclude=short), still, grown)
    assert (grown & ~short).any() and unsafe[grown].all()
