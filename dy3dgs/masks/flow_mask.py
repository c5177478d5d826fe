"""Flow-only dynamic mask F_m (`mask=flow`): pixels whose observed flow disagrees with the camera's own motion.

The residual (see `dy3dgs.masks.residuals.motion_residual`) is compared against a threshold that adapts to the
flow noise of the frame pair: median + `k_sigma` x robust scale (1.4826 MAD) of the residual (or, when by the
lower quartile's measure most of the view moves, the same read from that quartile), never below
`floor_px`, plus `relative` x the observed flow magnitude (flow error grows with the displacement). Speckle is
removed and holes closed morphologically; blobs under `min_area_frac` of the image are dropped.
"""

from __future__ import annotations

import cv2
import numpy as np

from dy3dgs import kernels
from dy3dgs.errors import ConfigError
from dy3dgs.masks.base import MaskInputs, MaskResult, MaskStrategy, clean_mask, robust_scale
from dy3dgs.masks.residuals import MODEL_SELECTIONS, motion_residual
from dy3dgs.registry import register


# Rayleigh(sigma = 1) statistics: lower quartile, median and 1.4826 x MAD of the magnitude of 2-D unit Gaussian
# noise (residual_threshold reads the static pixels' flow error as such)
_RAYLEIGH_P25 = 0.7585
_RAYLEIGH_MEDIAN = 1.1774
_RAYLEIGH_MAD = 0.6643


def residual_threshold(residual: np.ndarray, flow: np.ndarray, k_sigma: float, floor_px: float,
                       relative: float, scale: float) -> np.ndarray:
    """HxW per-pixel threshold in pixels for a residual map (see the module docstring)."""
    sample = residual[::4, ::4].ravel()
    median = float(np.median(sample))
    base = median + k_sigma * robust_scale(sample)
    if sample.size:
        # median + k MAD assumes static pixels are the majority; once movers cover half the view (a person close to
        # a still camera) the median is a mover's residual and nothing is flagged. The lower quartile stays on
        # static pixels while they are a quarter of the view: read as Rayleigh noise (the magnitude of 2-D
        # Gaussian flow error, sigma = p25 / 0.759) it gives the threshold median + k MAD would give on pure
        # noise. It takes over only when the median itself lies above it, i.e. when by its own measure most of
        # the view moves: on moving-camera frames the static error is heavier-tailed than Rayleigh and the
        # quartile threshold would flag static pixels (measured: walking tuning seed 10, 1.57 -> 3.69 cm ATE
        # when it always took the lower of the two).
        quartile_base = float(np.quantile(sample, 0.25)) / _RAYLEIGH_P25 * (_RAYLEIGH_MEDIAN + k_sigma * _RAYLEIGH_MAD)
        if median > quartile_base:
            base = min(base, quartile_base)
    magnitude = cv2.magnitude(np.ascontiguousarray(flow[..., 0]), np.ascontiguousarray(flow[..., 1]))
    return np.float32(scale) * (np.float32(max(base, floor_px)) + np.float32(relative) * magnitude)


@register("mask", "flow")
class FlowMask(MaskStrategy):
    """Flow-residual motion segmentation F_m.

    k_sigma: robust standard deviations above the median residual a pixel must exceed;
    floor_px: the smallest threshold in pixels (at the processing resolution), whatever the noise estimate;
    relative: extra threshold per pixel of observed flow magnitude (fraction);
    open_px, close_px: morphological opening / closing kernel sizes in pixels (0 = off);
    min_area_frac: connected blobs smaller than this fraction of the image are dropped;
    model_selection: 'inliers' | 'gric', how the model-free residual (before any pose) chooses between a
    homography and a fundamental matrix (`residuals.model_free_residual`);
    exit_margin_px: pixels whose expected position in frame t lies outside the image shrunk by this margin
        (processing px) are cut from the mask, not from `pose_exclude` (`leaving_view`); None = keep them.
    """

    def __init__(self, k_sigma: float = 3.0, floor_px: float = 1.0, relative: float = 0.05, open_px: int = 3,
                 close_px: int = 7, min_area_frac: float = 0.002, model_selection: str = "inliers",
                 exit_margin_px: float | None = 3.0) -> None:
        if k_sigma <= 0 or floor_px <= 0:
            raise ConfigError(f"mask.k_sigma={k_sigma} and mask.floor_px={floor_px} must both be > 0")
        if relative < 0 or not 0 <= min_area_frac < 1:
            raise ConfigError(f"mask.relative={relative} must be >= 0 and mask.min_area_frac={min_area_frac} in [0, 1)")
        self.k_sigma, self.floor_px, self.relative = k_sigma, floor_px, relative
        self.open_px, self.close_px, self.min_area_frac = open_px, close_px, min_area_frac
        if model_selection not in MODEL_SELECTIONS:
            raise ConfigError(f"mask.model_selection={model_selection!r} must be one of {MODEL_SELECTIONS} "
                              "(conf/mask/flow.yaml)")
        self.model_selection = model_selection
        if exit_margin_px is not None and not exit_margin_px >= 0:
            raise ConfigError(f"mask.exit_margin_px={exit_margin_px} must be >= 0 (px), or null to keep the pixels "
                              "leaving the view in the mask")
        self.exit_margin_px = None if exit_margin_px is None else float(exit_margin_px)

    def residual_and_threshold(self, inputs: MaskInputs) -> tuple[np.ndarray, np.ndarray] | None:
        """(HxW residual px, HxW threshold px) or None when no residual can be formed."""
        residual = motion_residual(inputs.flow, inputs.ego_flow, inputs.ego_valid, inputs.K, inputs.T_c1_c0,
                                   self.model_selection)
        if residual is None:
            return None
        threshold = residual_threshold(residual, inputs.flow, self.k_sigma, self.floor_px, self.relative,
                                       inputs.threshold_scale)
        return residual, threshold

    def leaving_view(self, inputs: MaskInputs) -> np.ndarray | None:
        """HxW bool pixels of frame t-1 that leave the view in frame t: their expected position (the ego flow where
        it is known, the observed flow elsewhere) lies outside the image shrunk by `exit_margin_px`; None when
        `exit_margin_px` is null. Their content is not in frame t, so the flow there is the matcher's
        extrapolation from what stays in view, and its residual a strip of false movers along the border the
        camera turns away from. They are cut from the mask; the pose still avoids them where they are flagged
        (a mover at the border leaves the view too)."""
        if self.exit_margin_px is None:
            return None
        everywhere = np.ones(inputs.flow.shape[:2], dtype=bool)
        return ~self._cut_leaving(everywhere, inputs)

    def _cut_leaving(self, mask: np.ndarray, inputs: MaskInputs) -> np.ndarray:
        """HxW bool `mask` less its pixels that leave the view (`leaving_view`'s test, `kernels.cut_leaving`)."""
        flow = np.ascontiguousarray(inputs.flow, dtype=np.float32)
        if inputs.ego_flow is not None and inputs.ego_valid is not None:
            ego, ego_valid = np.ascontiguousarray(inputs.ego_flow, dtype=np.float32), inputs.ego_valid
        else:
            ego, ego_valid = flow, np.zeros(mask.shape, dtype=bool)
        return kernels.cut_leaving(np.ascontiguousarray(mask, dtype=bool), flow, ego, np.ascontiguousarray(ego_valid),
                                   self.exit_margin_px)

    def without_leaving(self, mask: np.ndarray, inputs: MaskInputs, min_area_px: int) -> np.ndarray:
        """HxW bool `mask` less the pixels leaving the view (`leaving_view`), with the blobs then smaller than
        `min_area_px` dropped; `mask` itself when `exit_margin_px` is null."""
        if self.exit_margin_px is None:
            return mask
        # judged at the mask's pixels only (a mask is a few % of the frame), in one compiled pass
        return clean_mask(self._cut_leaving(mask, inputs), 0, 0, min_area_px)

    def binarise(self, raw: np.ndarray) -> np.ndarray:
        h, w = raw.shape
        return clean_mask(raw, self.open_px, self.close_px, int(self.min_area_frac * h * w))

    def __call__(self, inputs: MaskInputs) -> MaskResult:
        h, w = inputs.flow.shape[:2]
        rt = self.residual_and_threshold(inputs)
        if rt is None:
            empty = np.zeros((h, w), dtype=bool)
            return MaskResult(mask=empty, probability=None, flow_mask=empty, depth_mask=None)
        residual, threshold = rt
        for_pose = self.binarise(residual > threshold)
        mask = self.without_leaving(for_pose, inputs, int(self.min_area_frac * h * w))
        return MaskResult(mask=mask, probability=None, flow_mask=mask, depth_mask=None,
                          pose_exclude=None if mask is for_pose else for_pose)
