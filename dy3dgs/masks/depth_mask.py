"""Depth-only dynamic mask D_m (`mask=depth`).

Choice: depth consistency under the camera motion, grown to depth segments. The depth of frame t-1 is carried
into frame t by the current pose estimate and compared with the depth frame t shows at that place
(`residuals.depth_consistency`): static surfaces agree up to the sensor's noise (a few per cent), a moving object
leaves a disagreement where it was or where it went. That test alone marks only the parts of an object that
changed place, so frame t-1's depth is cut into segments at depth discontinuities (a person stands apart from
the wall behind), and a segment whose fraction of inconsistent pixels exceeds `segment_fraction` is marked as a
whole. The test needs no flow at all, which is what makes it a second, independent cue for the fused mask.

With a monocular depth network (`depth=learned`, `depth_anything_v2`) a second test joins it: the network's depth
of frame t-1 against the static map's depth at the same pixels (the map points it was aligned to, which the
source remembers: `MapAlignedDepth.reference_for`; the pipeline attaches the source, `attach_depth_source`). A
mover stands in front of the map's points where it is, so the network sees it nearer than the map by more than
the frame's own network-vs-map spread, whichever way it moves - the case the consistency test is weakest at
(motion across the view only shows at an object's rim). A segment most of whose map-covered pixels are such is
marked as a whole. Static surfaces agree with the map (it was fitted to them); a static object the map has no
points on yet, in front of mapped ones, is this test's false positive.

It needs depth for both frames (sensor or network depth); with a map-only depth (monocular, no network) it has
nothing to compare and returns an empty mask with `depth_mask=None`.
"""

from __future__ import annotations

import cv2
import numpy as np

from dy3dgs.errors import ConfigError
from dy3dgs.masks.base import MaskInputs, MaskResult, MaskStrategy, clean_mask, robust_scale
from dy3dgs.masks.residuals import depth_consistency
from dy3dgs.registry import register


def depth_segments(depth: np.ndarray, edge_rel: float, step_px: int = 1) -> tuple[int, np.ndarray]:
    """Cut HxW depth (0 = unknown) at discontinuities larger than `edge_rel` (relative step between pixels
    `step_px` apart: 1 = neighbours, more for a depth that is smooth across edges, as an upsampled network's is)
    -> (number of labels, HxW int32 labels; 0 = edge or unknown)."""
    d = depth.astype(np.float32)
    valid = d > 0
    s = max(1, int(step_px))
    step_x = np.zeros_like(d)
    step_y = np.zeros_like(d)
    step_x[:, s:] = np.abs(d[:, s:] - d[:, :-s]) / np.maximum(np.minimum(d[:, s:], d[:, :-s]), 1e-6)
    step_y[s:, :] = np.abs(d[s:, :] - d[:-s, :]) / np.maximum(np.minimum(d[s:, :], d[:-s, :]), 1e-6)
    edge = (step_x > edge_rel) | (step_y > edge_rel)
    edge = cv2.dilate(edge.astype(np.uint8), np.ones((2, 2), np.uint8)).astype(bool)
    body = (valid & ~edge).astype(np.uint8)
    count, labels = cv2.connectedComponents(body, connectivity=4)
    return count, labels


@register("mask", "depth")
class DepthMask(MaskStrategy):
    """Depth-consistency motion segmentation D_m, grown to depth segments.

    rel_threshold: relative depth disagreement |d1 - z| / z above which a pixel is inconsistent (before the
        frame's noise adaptation: the threshold is max(rel_threshold, median + k_sigma x robust scale));
    k_sigma: robust standard deviations of the frame's disagreement added to its median;
    edge_rel: relative depth step between neighbours that separates two segments;
    segment_fraction: fraction of a segment's pixels that must be inconsistent for the whole segment to count;
    max_segment_frac: segments larger than this fraction of the image (the static background) never count;
    close_px: closing kernel in pixels; min_area_frac: blobs smaller than this fraction of the image are dropped;
    map_rel_threshold: with a network depth source attached, the smallest relative amount by which the network
        must see a pixel nearer than the static map to disagree (before the frame's noise adaptation, as above);
    map_segment_fraction: fraction of a segment's map-covered pixels that must disagree for the whole segment to
        count; map_min_pixels: fewest map-covered pixels a segment needs to be judged by the map at all;
    map_vote_px: the map is sparse (splatted points): a pixel is in front of the map where more than half of
        the map-covered pixels in this window around it are;
    network_edge_step_px: with a network source, depth edges are measured between pixels this far apart (its
        depth is smooth across an edge over about the upsampling factor; `depth_segments`).
    """

    def __init__(self, rel_threshold: float = 0.03, k_sigma: float = 3.0, edge_rel: float = 0.06,
                 segment_fraction: float = 0.1, max_segment_frac: float = 0.4, close_px: int = 5,
                 min_area_frac: float = 0.002, map_rel_threshold: float = 0.15, map_segment_fraction: float = 0.5,
                 map_min_pixels: int = 30, map_vote_px: int = 11, network_edge_step_px: int = 3) -> None:
        if rel_threshold <= 0 or edge_rel <= 0:
            raise ConfigError(f"mask.rel_threshold={rel_threshold} and mask.edge_rel={edge_rel} must be > 0")
        if not 0 < segment_fraction <= 1 or not 0 < max_segment_frac <= 1:
            raise ConfigError(f"mask.segment_fraction={segment_fraction} and mask.max_segment_frac="
                              f"{max_segment_frac} must be in (0, 1]")
        self.rel_threshold, self.k_sigma, self.edge_rel = rel_threshold, k_sigma, edge_rel
        self.segment_fraction, self.max_segment_frac = segment_fraction, max_segment_frac
        self.close_px, self.min_area_frac = close_px, min_area_frac
        if map_rel_threshold <= 0 or not 0 < map_segment_fraction <= 1:
            raise ConfigError(f"mask.map_rel_threshold={map_rel_threshold} must be > 0 and mask.map_segment_fraction="
                              f"{map_segment_fraction} in (0, 1]")
        self.map_rel_threshold, self.map_segment_fraction = map_rel_threshold, map_segment_fraction
        self.map_min_pixels, self.map_vote_px = map_min_pixels, map_vote_px
        self.network_edge_step_px = network_edge_step_px
        self.depth_source = None

    @property
    def edge_step_px(self) -> int:
        """Pixel distance over which depth edges are measured: wider for a network's smooth depth."""
        return self.network_edge_step_px if self.depth_source is not None else 1

    def attach_depth_source(self, source) -> None:
        """Use the map depth a network depth source aligned its output to (`reference_for(depth)`), when it has
        one; sources without it (sensor, map) leave the mask as it was."""
        self.depth_source = source if hasattr(source, "reference_for") else None

    def nearer_than_map(self, inputs: MaskInputs) -> tuple[np.ndarray, np.ndarray] | None:
        """(HxW bool pixels of frame t-1 the network sees nearer than the static map, HxW bool pixels the map
        covers), or None without an attached network source that knows frame t-1's map depth."""
        if self.depth_source is None or inputs.depth0 is None or inputs.depth0_from_map:
            return None
        reference = self.depth_source.reference_for(inputs.depth0)
        if reference is None:
            return None
        known = (reference > 0) & (inputs.depth0 > 0)
        if known.sum() < 100:
            return None
        # log(map / network) > 0 where the network sees something in front of the map
        log_ratio = np.zeros(known.shape, np.float32)
        log_ratio[known] = np.log(reference[known] / inputs.depth0[known])
        sample = log_ratio[known][::5]
        threshold = inputs.threshold_scale * max(np.log1p(self.map_rel_threshold),
                                                 float(np.median(sample)) + self.k_sigma * robust_scale(sample))
        return known & (log_ratio > threshold), known

    def map_vote(self, in_front: np.ndarray, known: np.ndarray) -> np.ndarray:
        """HxW bool: more than half of the map-covered pixels within `map_vote_px` are in front of the map (the
        sparse map test made dense)."""
        size = (self.map_vote_px, self.map_vote_px)
        votes = cv2.boxFilter(in_front.astype(np.float32), -1, size, normalize=False)
        covered = cv2.boxFilter(known.astype(np.float32), -1, size, normalize=False)
        return (covered >= 3) & (votes > 0.5 * covered)

    def inconsistent(self, inputs: MaskInputs) -> np.ndarray | None:
        """HxW bool pixels whose depth disagrees with the pose, or None without depth for both frames."""
        if inputs.depth0 is None or inputs.depth1 is None or inputs.T_c1_c0 is None or inputs.K is None:
            return None
        ego = (inputs.ego_flow, inputs.ego_valid) if inputs.ego_flow is not None and inputs.ego_valid is not None else None
        rel, valid = depth_consistency(inputs.depth0, inputs.depth1, inputs.K, inputs.T_c1_c0, ego)
        if valid.sum() < 100:
            return None
        sample = rel[valid][::7]
        threshold = inputs.threshold_scale * max(self.rel_threshold,
                                                 float(np.median(sample)) + self.k_sigma * robust_scale(sample))
        return valid & (rel > threshold)

    def __call__(self, inputs: MaskInputs, segments: tuple[int, np.ndarray] | None = None) -> MaskResult:
        """inputs -> MaskResult; `segments`: frame t-1's `depth_segments` when the caller has them already."""
        h, w = inputs.flow.shape[:2]
        bad = self.inconsistent(inputs)
        nearer = self.nearer_than_map(inputs)
        if bad is None and nearer is None:
            return MaskResult(mask=np.zeros((h, w), dtype=bool), depth_mask=None)
        count, labels = segments if segments is not None else depth_segments(inputs.depth0, self.edge_rel,
                                                                             self.edge_step_px)
        flat = labels.ravel()
        area = np.bincount(flat, minlength=count)
        dynamic = np.zeros(count, dtype=bool)
        flagged = np.zeros((h, w), dtype=bool)
        if bad is not None:
            hits = np.bincount(flat, weights=bad.ravel().astype(np.float64), minlength=count)
            dynamic |= hits / np.maximum(area, 1) > self.segment_fraction
            flagged |= bad
        if nearer is not None:
            in_front, known = nearer
            covered = np.bincount(flat, weights=known.ravel().astype(np.float64), minlength=count)
            hits = np.bincount(flat, weights=in_front.ravel().astype(np.float64), minlength=count)
            dynamic |= (covered >= self.map_min_pixels) & (hits > self.map_segment_fraction * covered)
        dynamic &= area < self.max_segment_frac * h * w
        dynamic[0] = False
        mask = dynamic[labels] | (flagged & (labels == 0))
        if nearer is not None:
            # where the depth segments do not separate a mover from its background, the map's vote still does
            mask |= self.map_vote(*nearer)
        mask = clean_mask(mask, 3, self.close_px, int(self.min_area_frac * h * w))
        return MaskResult(mask=mask, depth_mask=mask)
