"""A relative depth prediction brought to the map's scale per frame (the paper's S_n), shared by every network.

Monocular networks predict disparity up to an unknown affine map (`scale_align`). `MapAlignedDepth.align` fits
that map per frame against the system's own reconstruction rendered at the frame's pose guess (its triangulated
static points, `DepthContext.reference_depth()`); when no usable reference exists (no map yet, too few pixels, a
degenerate fit) the last frame's fit is reused, since consecutive frames see nearly the same scene and the
network's affine ambiguity drifts slowly. Before any fit the first frames are brought to an arbitrary monocular
gauge (median depth `bootstrap_median_depth_m`), which is what a monocular system's first map is built from.

The source also remembers the map depth each of its last few outputs was aligned to (`reference_for`): the depth
mask compares a frame's network depth with the static map's depth there (a mover stands in front of the map's
points, `dy3dgs.masks.depth_mask`), and the tracker hands the mask only the depth itself.

`MapAgreement` keeps, for every fresh fit, how well the aligned depth agrees with the map on the map's own pixels
(static points: the tracker keeps dynamic tracks out of its map): the median relative error and the share within
10 %. `run_metrics()` reports them in the run's metrics (`depth_map_*`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from dy3dgs.depth.base import DepthContext, DepthSource
from dy3dgs.depth.scale_align import ScaleShift, fit_scale_shift
from dy3dgs.errors import ConfigError
from dy3dgs.types import Frame

# How many outputs `reference_for` remembers: the mask asks for the previous frame's, one or two calls back.
RECENT_OUTPUTS = 3


@dataclass
class MapAgreement:
    """Per fresh fit: median |aligned - map| / map over the map's pixels, and the share of them within 10 %."""

    median_rel: list[float] = field(default_factory=list)
    within_10pct: list[float] = field(default_factory=list)

    def add(self, aligned: np.ndarray, reference: np.ndarray) -> None:
        both = (reference > 0) & (aligned > 0)
        if not both.any():
            return
        rel = np.abs(aligned[both] - reference[both]) / reference[both]
        self.median_rel.append(float(np.median(rel)))
        self.within_10pct.append(float(np.mean(rel < 0.1)))


class MapAlignedDepth(DepthSource):
    """Base of the monocular network sources: `predict(rgb)` -> raw output, aligned to the map by `align`.

    fit_shift: fit scale and shift of the disparity (True) or scale only; max_depth_m: aligned depths beyond
    this become 0; min_reference_pixels: fewest map pixels for a fresh fit; bootstrap_median_depth_m: median
    depth of frames before the first fit (monocular gauge), None = return None; metric: the raw output is metres
    (aligned by scale in depth) rather than relative disparity."""

    requires_sensor = False

    def __init__(self, fit_shift: bool = True, max_depth_m: float = 50.0, min_reference_pixels: int = 500,
                 bootstrap_median_depth_m: float | None = 1.0, metric: bool = False) -> None:
        if bootstrap_median_depth_m is not None and bootstrap_median_depth_m <= 0:
            raise ConfigError(f"depth.bootstrap_median_depth_m={bootstrap_median_depth_m} must be positive or null")
        self.metric = metric
        self.fit_shift = fit_shift and not metric
        self.max_depth_m = max_depth_m
        self.min_reference_pixels = min_reference_pixels
        self.bootstrap_median_depth_m = bootstrap_median_depth_m
        self.last_fit: ScaleShift | None = None
        self.fits = 0  # frames aligned by a fresh fit (the rest reused the last one)
        self.frames = 0
        self.agreement = MapAgreement()
        self._recent: list[tuple[np.ndarray, np.ndarray]] = []  # (aligned output, its map reference), newest last

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        """HxWx3 uint8 -> HxW float32 raw output at the frame's resolution (relative disparity or metres)."""
        raise NotImplementedError

    def align(self, raw: np.ndarray, reference: np.ndarray | None) -> np.ndarray | None:
        """Raw prediction + optional reference depth (HxW metres, 0 = unknown) -> HxW float32 metres or None."""
        self.frames += 1
        space = "depth" if self.metric else "disparity"
        fresh = False
        if reference is not None:
            fit = fit_scale_shift(raw, reference, space=space, with_shift=self.fit_shift,
                                  min_pixels=self.min_reference_pixels)
            if fit is not None:
                self.last_fit, fresh = fit, True
                self.fits += 1
        if self.last_fit is not None:
            aligned = self.last_fit.apply(raw, self.max_depth_m)
            if fresh:
                self.agreement.add(aligned, reference)
            if reference is not None:
                self._recent = (self._recent + [(aligned, reference)])[-RECENT_OUTPUTS:]
            return aligned
        if self.metric:
            return ScaleShift(1.0, 0.0, "depth", 0, 0.0).apply(raw, self.max_depth_m)
        if self.bootstrap_median_depth_m is None:
            return None
        positive = raw[np.isfinite(raw) & (raw > 0)]
        if positive.size == 0:
            return None
        # disparity = s * raw with median depth = bootstrap  =>  s = 1 / (bootstrap * median(raw))
        gauge = ScaleShift(1.0 / (self.bootstrap_median_depth_m * float(np.median(positive))), 0.0, "disparity", 0, 0.0)
        return gauge.apply(raw, self.max_depth_m)

    def __call__(self, frame: Frame, context: DepthContext) -> np.ndarray | None:
        raw = self.predict(frame.rgb)
        reference = context.reference_depth()
        if reference is not None and reference.shape != raw.shape:
            reference = cv2.resize(reference, (raw.shape[1], raw.shape[0]), interpolation=cv2.INTER_NEAREST)
        return self.align(raw, reference)

    def reference_for(self, depth: np.ndarray) -> np.ndarray | None:
        """The map depth (HxW metres, 0 = unknown) that `depth`, one of this source's last outputs, was aligned
        to; None when `depth` is not one of them (e.g. the tracker fell back to the map's own depth). Matched by
        value, since the tracker may copy the array; a cheap strided check rules out most entries first."""
        for aligned, reference in reversed(self._recent):
            if aligned.shape == depth.shape and np.array_equal(aligned[::17, ::13], depth[::17, ::13]) \
                    and np.array_equal(aligned, depth):
                return reference
        return None

    def run_metrics(self) -> dict[str, float | int | None]:
        """What the run's metrics report of the alignment: frames, fresh fits, and the agreement with the map on
        its static points (medians over the fits; None without any)."""
        a = self.agreement
        return {
            "depth_frames": self.frames,
            "depth_fresh_fits": self.fits,
            "depth_map_median_rel_error": float(np.median(a.median_rel)) if a.median_rel else None,
            "depth_map_within_10pct": float(np.median(a.within_10pct)) if a.within_10pct else None,
        }
