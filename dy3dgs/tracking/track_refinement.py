"""Keyframe-anchored refinement of the flow-chained point tracks (pyramidal Lucas-Kanade).

Chaining a dense flow frame after frame adds each frame's sub-pixel error to a track's position: after ten frames
a track has wandered by a random walk of those errors, and since a smoothed dense flow tends to under-estimate
motion, part of that wander is a bias that bundle adjustment turns into scale drift. Here each track is
re-measured directly against its position in the last keyframe, with the chained position as the starting
guess: the error then no longer grows with the number of frames since the keyframe. A track whose re-measured
position disagrees with the chained one by more than `max_correction_px`, or that fails the backward check, has
slipped (an occlusion edge, a mover, a repeated texture) and is reported so that the tracker drops it.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from dy3dgs import kernels


@dataclass
class TrackRefinementConfig:
    """enabled: refine at all; window_px: LK window side at the refinement resolution (odd); levels: pyramid
    levels above the base; max_correction_px: largest accepted move away from the chained position (processing
    pixels); backward_px: largest forward-backward disagreement (processing pixels); full_resolution: measure on
    the frame's own resolution instead of the processing one (more precise, costs more); iterations, epsilon_px:
    LK stops after this many iterations per pyramid level, or once its step is below epsilon_px (refinement px);
    backward_every_frame: run the backward check on every frame (False: only on keyframes, where tracks become
    observations for the bundle adjustment and triangulation; in between, a slip that stays within
    max_correction_px meets only the robust pose solve); exposure_tolerance: where the current image is brighter
    or darker than the reference by more than this relative gain (median over the tracks' patches), it is scaled
    to the reference's exposure before LK, which assumes constant brightness (null = never)."""

    enabled: bool = True
    window_px: int = 11
    levels: int = 2
    max_correction_px: float = 3.0
    backward_px: float = 0.5
    full_resolution: bool = True
    iterations: int = 10
    epsilon_px: float = 0.03
    backward_every_frame: bool = True
    exposure_tolerance: float | None = 0.05

    @property
    def window(self) -> tuple[int, int]:
        """OpenCV's LK window size."""
        return (self.window_px, self.window_px)

    @property
    def criteria(self) -> tuple[int, int, float]:
        """OpenCV termination criteria of the LK solve."""
        return (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, self.iterations, self.epsilon_px)


Scale = "float | np.ndarray"  # refinement pixels per processing pixel: one factor, or (2,) per axis (x, y)


def refinement_scale(refinement_shape: tuple[int, ...], processing) -> Scale:
    """Refinement pixels per processing pixel, from the refinement image's (H, W[, ...]) shape and the processing
    Intrinsics (its width, height): one float where both axes scale alike (a 640x480 frame tracked at 320x240),
    else (2,) float64 (x, y) - a 16:9 frame tracked at 320x240 scales its rows less than its columns, and one
    factor from the width would put every track's row off by the difference."""
    sx = refinement_shape[1] / processing.width
    sy = refinement_shape[0] / processing.height
    return sx if abs(sx - sy) <= 1e-9 * sx else np.array([sx, sy])


def _distance_px(delta: np.ndarray, scale: Scale) -> np.ndarray:
    """(m,) lengths in processing pixels of (m, 2) offsets measured in refinement pixels."""
    if np.ndim(scale) == 0:
        return np.linalg.norm(delta, axis=1) / scale
    return np.linalg.norm(delta / scale, axis=1)


_MIN_PATCHES = 100  # fewer usable patches give no gain (20 re-found tracks once said +6 %, a brightness no frame had)
_PATCH_PX = 9  # side of the patches whose mean brightness is compared (px): a few px of track error hardly moves it


_last_reference: list = [None, None]  # (a keyframe's image, its filtered means) where `kernels.box_means_at` is not exact
_exact_shapes: dict = {}  # image shape -> whether `kernels.box_means_at` reproduces cv2.boxFilter there


def _point_means_exact(shape: tuple[int, int]) -> bool:
    """Whether `kernels.box_means_at` gives cv2.boxFilter's float32 means bit for bit on HxW images of this
    shape (on this machine's OpenCV): checked once per shape on a random image, at every column (where the float
    scaling changes) and on the rows at and near the borders (where the reflection does), plus a few inner ones."""
    if shape not in _exact_shapes:
        h, w = shape
        gray = np.random.default_rng(0).integers(0, 256, size=shape, dtype=np.uint8)
        reference = cv2.boxFilter(gray, cv2.CV_32F, (_PATCH_PX, _PATCH_PX))
        rows = np.unique(np.r_[np.arange(min(h, 12)), np.arange(max(h - 12, 0), h), np.arange(0, h, 37)])
        rr, cc = (a.ravel().astype(np.int64) for a in np.meshgrid(rows, np.arange(w), indexing="ij"))
        got = kernels.box_means_at(gray, rr, cc, _PATCH_PX // 2)
        _exact_shapes[shape] = bool(np.array_equal(got, reference[rr, cc]))
    return _exact_shapes[shape]


def _patch_means(gray: np.ndarray, uv: np.ndarray, cache: bool = False) -> np.ndarray:
    """(m,) float32 mean grey level of the `_PATCH_PX` square patch around each (m, 1, 2) refinement-pixel
    position (positions clipped to the image), as cv2.boxFilter gives it. The means are summed at the m positions
    only (`kernels.box_means_at`, the same floats): filtering a whole 640x480 frame to read ~1000 of its pixels
    cost 0.2-0.9 ms a call, and the reacquisition of hidden points refines against several keyframes a frame,
    which no one-image cache holds. Where the kernel is not exact (`_point_means_exact`), the image is filtered;
    cache: then keep this image's filtered means for the next call with the very same array (the keyframe the
    tracks are refined against)."""
    h, w = gray.shape
    centres = np.rint(uv.reshape(-1, 2)).astype(np.int64)
    rows, cols = np.clip(centres[:, 1], 0, h - 1), np.clip(centres[:, 0], 0, w - 1)
    if gray.dtype == np.uint8 and _point_means_exact(gray.shape):
        return kernels.box_means_at(np.ascontiguousarray(gray), rows, cols, _PATCH_PX // 2)
    if cache and _last_reference[0] is gray:
        means = _last_reference[1]
    else:
        means = cv2.boxFilter(gray, cv2.CV_32F, (_PATCH_PX, _PATCH_PX))
        if cache:
            _last_reference[:] = [gray, means]
    return means[rows, cols]


def exposure_gain(reference_gray: np.ndarray, current_gray: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> float:
    """Brightness of the current image relative to the reference (a gain, 1 = the same exposure): the median
    ratio of the 9x9 patch means at the tracks' positions p1 (current) and p0 (reference), both (m, 1, 2)
    refinement pixels, over patches neither dark nor saturated. A median, so a mover or a slipped track does not
    sway it; 1.0 with fewer than `_MIN_PATCHES` usable patches."""
    ref, cur = _patch_means(reference_gray, p0, cache=True), _patch_means(current_gray, p1)
    usable = (ref > 16) & (ref < 240) & (cur > 16) & (cur < 240)
    if usable.sum() < _MIN_PATCHES:
        return 1.0
    return float(np.median(cur[usable] / ref[usable]))


def matched_exposure(reference_gray: np.ndarray, current_gray: np.ndarray, p0: np.ndarray, p1: np.ndarray,
                     tolerance: float | None) -> np.ndarray:
    """The HxW uint8 current image scaled to the reference's exposure where `exposure_gain` differs from 1 by
    more than `tolerance` (an auto-exposure step between the keyframe and now), else the image itself. LK's
    brightness constancy otherwise reads a gain as motion along every edge, and its forward-backward check drops
    good tracks."""
    if tolerance is None or len(p0) == 0:
        return current_gray
    gain = exposure_gain(reference_gray, current_gray, p0, p1)
    if abs(gain - 1.0) <= tolerance or gain <= 0:
        return current_gray
    return cv2.convertScaleAbs(current_gray, alpha=1.0 / gain)


def _to_refinement_px(uv: np.ndarray, scale: Scale) -> np.ndarray:
    """(n, 2) processing pixels -> (n, 1, 2) float32 refinement pixels, as OpenCV's LK takes them. Pixel-centre
    convention, as Intrinsics.resized: processing pixel u sits at (u + 0.5) * scale - 0.5."""
    return ((uv + 0.5) * scale - 0.5).astype(np.float32).reshape(-1, 1, 2)


def refine_from_reference(reference_gray: np.ndarray, current_gray: np.ndarray, reference_uv: np.ndarray,
                          chained_uv: np.ndarray, scale: Scale, config: TrackRefinementConfig,
                          measured_out: np.ndarray | None = None, backward: bool = True
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Re-measure tracks against the keyframe they were last observed in.

    reference_gray, current_gray: HxW uint8 images at the refinement resolution; reference_uv, chained_uv: (n, 2)
    positions in processing pixels (in the reference keyframe, and where the chained flow put them now);
    scale: refinement pixels per processing pixel (`refinement_scale`). -> ((n, 2) refined positions in processing pixels, (n,) bool
    slipped). Tracks that could not be measured (out of the image, textureless) keep their chained position;
    `measured_out`, an (n,) bool array when given, is set True where a track was measured and kept; backward=False
    skips the forward-backward check (`backward_check` runs it later)."""
    n = len(chained_uv)
    refined = chained_uv.copy()
    slipped = np.zeros(n, bool)
    if n == 0:
        return refined, slipped
    finite = np.isfinite(reference_uv).all(axis=1) & np.isfinite(chained_uv).all(axis=1)
    if not finite.any():
        return refined, slipped
    p0 = _to_refinement_px(reference_uv[finite], scale)
    p1 = _to_refinement_px(chained_uv[finite], scale)
    current_gray = matched_exposure(reference_gray, current_gray, p0, p1, config.exposure_tolerance)
    p1, status, _ = cv2.calcOpticalFlowPyrLK(reference_gray, current_gray, p0, p1.copy(), winSize=config.window,
                                             maxLevel=config.levels, criteria=config.criteria,
                                             flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    measured = status.ravel().astype(bool)
    back_error = np.zeros(len(p0))
    if backward and config.backward_px > 0:
        status_back, back_error = _backward_error(reference_gray, current_gray, p0, p1, scale, config)
        measured &= status_back
    new_uv = (p1.reshape(-1, 2).astype(np.float64) + 0.5) / scale - 0.5
    correction = np.linalg.norm(new_uv - chained_uv[finite], axis=1)
    good = measured & (back_error <= config.backward_px) & (correction <= config.max_correction_px)
    bad = measured & ~good
    idx = np.flatnonzero(finite)
    refined[idx[good]] = new_uv[good]
    slipped[idx[bad]] = True
    if measured_out is not None:
        measured_out[:] = False
        measured_out[idx[good]] = True
    return refined, slipped


def _backward_error(reference_gray: np.ndarray, current_gray: np.ndarray, p0: np.ndarray, p1: np.ndarray,
                    scale: Scale, config: TrackRefinementConfig) -> tuple[np.ndarray, np.ndarray]:
    """LK from the (m, 1, 2) current positions p1 back to the reference image, started at the reference positions
    p0 (refinement pixels) -> ((m,) bool measured, (m,) distance from p0 in processing pixels)."""
    back, status, _ = cv2.calcOpticalFlowPyrLK(current_gray, reference_gray, p1, p0.copy(),
                                               winSize=config.window, maxLevel=config.levels,
                                               criteria=config.criteria, flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    return status.ravel().astype(bool), _distance_px(back.reshape(-1, 2) - p0.reshape(-1, 2), scale)


def backward_check(reference_gray: np.ndarray, current_gray: np.ndarray, reference_uv: np.ndarray,
                   current_uv: np.ndarray, scale: Scale, config: TrackRefinementConfig) -> np.ndarray:
    """(n,) bool: tracks at (n, 2) `current_uv` (processing pixels) that fail the forward-backward check against
    their (n, 2) `reference_uv` in the reference image (NaN rows are not judged). The check
    `refine_from_reference` skips with backward=False, for a keyframe."""
    failed = np.zeros(len(current_uv), bool)
    finite = np.isfinite(reference_uv).all(axis=1) & np.isfinite(current_uv).all(axis=1)
    if config.backward_px <= 0 or not finite.any():
        return failed
    p0 = _to_refinement_px(reference_uv[finite], scale)
    p1 = _to_refinement_px(current_uv[finite], scale)
    current_gray = matched_exposure(reference_gray, current_gray, p0, p1, config.exposure_tolerance)
    measured, error = _backward_error(reference_gray, current_gray, p0, p1, scale, config)
    failed[np.flatnonzero(finite)] = ~measured | (error > config.backward_px)
    return failed
