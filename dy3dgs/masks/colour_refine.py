"""Snapping a dynamic mask's boundary to the frame's colours (a band-limited two-class colour model).

Every mask strategy outlines movers from the dense flow, and a dense flow is smooth across an object's edge: the
mask comes out a few pixels too wide where the mover's motion bleeds onto the background (a halo) and too narrow
on thin parts the flow smoothed away (limbs). The frame's colours know where the edge is. Here the pixels within
`band_px` of the mask's boundary, on either side, are re-labelled by a colour model of two classes:

- the mover's colours: a histogram of the mask's interior (the mask eroded by `band_px`, which the halo does not
  reach; the whole mask when its interior is too small);
- the background's colours: a histogram of a ring outside the band (from `band_px` to about `3 band_px` beyond
  the mask), the background next to the movers rather than the whole frame's;

and a band pixel is dynamic where its colour is likelier under the first (likelihood ratio above 1; both
histograms Laplace-smoothed). Pixels deeper inside or farther out than the band are left as they are, so the
refinement moves a boundary by at most `band_px` per iteration: where mover and background share colours (real
clothes against a real wall) it can be wrong only within that band. `iterations` repeats the step from the new
boundary (a halo wider than the band needs two).

Measured on the generator's tuning seeds (`results/mask_colour_refine.md`).
"""

from __future__ import annotations

import cv2
import numpy as np

from dy3dgs import kernels

MIN_SAMPLE_PX = 30  # fewer pixels make no histogram worth trusting: the mask is left as it is


def _disc(radius: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


def colour_codes(rgb: np.ndarray, bins: int) -> np.ndarray:
    """HxWx3 uint8 -> HxW int32 index of each pixel's colour in a bins^3 RGB histogram (bins a power of 2): the
    top log2(bins) bits of red, green and blue (one compiled pass, `kernels.colour_codes`)."""
    return kernels.colour_codes(np.asarray(rgb, dtype=np.uint8), int(np.log2(bins)))


def refine_by_colour(mask: np.ndarray, rgb: np.ndarray, band_px: int, iterations: int = 1,
                     bins: int = 8) -> np.ndarray:
    """HxW bool dynamic mask, the HxWx3 uint8 frame it outlines -> the mask with the pixels within `band_px` of
    its boundary re-labelled by colour (module docstring); unchanged when `band_px` is 0, the mask is empty, or
    either class has fewer than MIN_SAMPLE_PX pixels to learn from."""
    if band_px <= 0 or iterations <= 0 or not mask.any():
        return mask
    if bins < 2 or bins > 256 or bins & (bins - 1):
        raise ValueError(f"bins={bins} must be a power of 2 in [2, 256]")
    # everything happens within the ring's reach of the mask: work on that crop of the frame only
    reach = 3 * band_px * iterations + 2
    rows, cols = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
    top, bottom = max(rows[0] - reach, 0), min(rows[-1] + reach + 1, mask.shape[0])
    left, right = max(cols[0] - reach, 0), min(cols[-1] + reach + 1, mask.shape[1])
    crop = (slice(top, bottom), slice(left, right))
    codes = colour_codes(rgb[crop], bins)
    refined = np.ascontiguousarray(mask[crop])  # OpenCV then sees the crop alone, as a copy of its own
    for _ in range(iterations):
        refined = _refine_once(refined, codes, band_px, bins ** 3)
    out = mask.copy()
    out[crop] = refined
    return out


def _refine_once(mask: np.ndarray, codes: np.ndarray, band_px: int, n_colours: int) -> np.ndarray:
    """One re-labelling of the HxW bool `mask`'s band by the HxW int32 colour `codes` (module docstring)."""
    # bool masks pass to OpenCV as uint8 views and come back as bool views: 0/1 stays 0/1 under erosion,
    # dilation and opening, so no converting copies are needed
    m8 = mask.view(np.uint8)
    inner = cv2.erode(m8, _disc(band_px)).view(bool)
    outer = cv2.dilate(m8, _disc(band_px)).view(bool)
    # the background sample: a square ring 2 bands wide around the band (a square kernel dilates in O(1) per pixel)
    ring = cv2.dilate(outer.view(np.uint8), np.ones((4 * band_px + 1, 4 * band_px + 1), np.uint8)).view(bool) & ~outer
    mover = inner if np.count_nonzero(inner) >= MIN_SAMPLE_PX else mask
    if np.count_nonzero(mover) < MIN_SAMPLE_PX or np.count_nonzero(ring) < MIN_SAMPLE_PX:
        return mask
    # both histograms in one compiled pass (np.bincount over codes[mover] and codes[ring]: the same counts)
    mover_counts, ring_counts = kernels.masked_histograms(codes, mover, ring, n_colours)
    p_mover = mover_counts + 0.5
    p_background = ring_counts + 0.5
    likelier = (p_mover / p_mover.sum()) > (p_background / p_background.sum())
    # the band (outer, not inner) takes the likelier class of its colour
    refined = kernels.relabel_band(mask, inner, outer, codes, likelier)
    # an opening drops the single stray pixels of a mover's colour the band leaves in the background
    return cv2.morphologyEx(refined.view(np.uint8), cv2.MORPH_OPEN, _disc(1)).view(bool)
