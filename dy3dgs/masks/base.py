"""The dynamic-mask interface (`mask=`) and the residual helpers every mask strategy shares.

A `MaskStrategy` turns two consecutive frames, their flow and what the tracker knows about the camera motion
(`MaskInputs`) into a per-pixel dynamic mask (`MaskResult`). Everything is at the tracker's processing
resolution; the tracker upsamples the final mask to the frame's resolution.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import cv2
import numpy as np

from dy3dgs import kernels


@dataclass
class MaskInputs:
    """What a mask strategy may look at (all HxW at the processing resolution).

    rgb0, rgb1: HxWx3 uint8 frames t-1 and t; flow: HxWx2 float32 forward flow 0 -> 1 in pixels;
    depth0: HxW float32 metres of frame t-1 (0 = unknown) or None;
    ego_flow: HxWx2 float32 flow a static scene would show under the current pose estimate, or None before a
        pose exists; ego_valid: HxW bool where ego_flow is defined (depth known, in front of both cameras);
    threshold_scale: multiplies every detection threshold (the iterative pose update lowers it per round);
    depth1: HxW float32 metres of frame t (0 = unknown) or None, for depth-consistency checks;
    T_c1_c0: 4x4 pose estimate behind ego_flow (frame-0 camera -> frame-1 camera), or None;
    K: 3x3 camera matrix at the processing resolution, or None;
    previous_mask: HxW bool, the previous frame's dynamic mask carried into frame t-1's pixels, or None (objects
        persist: a strategy may use it as a temporal prior);
    depth0_from_map: True when depth0 is the tracker's own reconstruction of the static scene (monocular map
        depth: triangulated points and the Gaussian map's render), not an observation of frame t-1. Such a depth
        is good for the ego flow but shows the background where a mover stands, so it must not be used to
        outline or separate moving objects;
    previous_probability: HxW float32, the previous frame's P(dynamic) (its `MaskResult.probability`) carried
        into frame t-1's pixels, 0 where it had no candidate, or None (a recursive strategy's prior).
    """

    rgb0: np.ndarray
    rgb1: np.ndarray
    flow: np.ndarray
    depth0: np.ndarray | None = None
    ego_flow: np.ndarray | None = None
    ego_valid: np.ndarray | None = None
    threshold_scale: float = 1.0
    depth1: np.ndarray | None = None
    T_c1_c0: np.ndarray | None = None
    K: np.ndarray | None = None
    previous_mask: np.ndarray | None = None
    depth0_from_map: bool = False
    previous_probability: np.ndarray | None = None


@dataclass
class MaskResult:
    """mask: HxW bool, True = dynamic; probability: HxW float32 P(dynamic) or None; flow_mask / depth_mask: the
    single-cue masks behind it (HxW bool) or None when that cue was not computed; pose_exclude: HxW bool pixels
    the pose update must not rely on, a superset of `mask`, or None for `mask` itself. The two differ when a
    strategy makes a cautious segmentation (a pixel is called dynamic only when that is near certain, as the
    paper's T = 0.95) but knows of pixels that are not safely static either: a mover taken for static drags
    the pose along with it, while a static pixel left out of the pose costs almost nothing."""

    mask: np.ndarray
    probability: np.ndarray | None = None
    flow_mask: np.ndarray | None = None
    depth_mask: np.ndarray | None = None
    pose_exclude: np.ndarray | None = None

    @property
    def unsafe_for_pose(self) -> np.ndarray:
        """HxW bool: `pose_exclude` when given, else `mask`."""
        return self.mask if self.pose_exclude is None else self.pose_exclude


class MaskStrategy(ABC):
    """Per-pixel dynamic segmentation between two frames."""

    @abstractmethod
    def __call__(self, inputs: MaskInputs) -> MaskResult:
        """inputs -> MaskResult at the inputs' resolution."""


def robust_scale(values: np.ndarray) -> float:
    """Scale of a residual sample that ignores outliers: 1.4826 x median absolute deviation from the median
    (the standard deviation for Gaussian noise). 0 for an empty sample."""
    if values.size == 0:
        return 0.0
    median = np.median(values)
    return float(1.4826 * np.median(np.abs(values - median)))


def clean_mask(mask: np.ndarray, open_px: int, close_px: int, min_area_px: int) -> np.ndarray:
    """Morphological clean-up of a binary mask: opening removes speckle (isolated flow noise), closing fills
    small holes inside objects, then connected components smaller than `min_area_px` are dropped."""
    m = mask.astype(np.uint8)
    if open_px > 0:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (open_px, open_px)))
    if close_px > 0:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_px, close_px)))
    if min_area_px > 0 and m.any():
        # labels alone, areas by counting them: OpenCV's WithStats variant also measures bounding boxes and
        # centroids, which cost 4x the labelling (0.5 ms a call at 320x240) and are not used here
        count, labels = cv2.connectedComponents(m, connectivity=8)
        keep = np.bincount(labels.ravel(), minlength=count) >= min_area_px
        keep[0] = False
        return kernels.lookup(labels, keep)
    return m.astype(bool)


def sample_grid(height: int, width: int, step: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of a regular grid of pixels `step` apart, offset to the cell centres."""
    rows = np.arange(step // 2, height, step)
    cols = np.arange(step // 2, width, step)
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    return rr.ravel(), cc.ravel()
