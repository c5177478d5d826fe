"""Depth from the system's own reconstruction (`depth=map`): the monocular default when no depth network runs.

The tracker supplies `DepthContext.map_depth`: its triangulated static keyframe points splatted into the view,
with holes filled from the Gaussian map's rendered depth once a mapper is attached (`Tracker.attach_map`) and
that render agrees with the points (`checked_render_fill`), and the holes near points interpolated from them
(`fill_holes_push_pull`). Before the map exists this source has nothing (None) and the tracker initialises from
two views.
"""

from __future__ import annotations

import cv2
import numpy as np

from dy3dgs import kernels
from dy3dgs.depth.base import DepthContext, DepthSource
from dy3dgs.registry import register
from dy3dgs.types import Frame


@register("depth", "map")
class MapDepth(DepthSource):
    """The map's depth at the frame's pose guess (triangulated points, Gaussian render when attached)."""

    requires_sensor = False

    def __call__(self, frame: Frame, context: DepthContext) -> np.ndarray | None:
        """frame (unused beyond its resolution), context with T_wc_guess and map_depth -> HxW float32 metres
        (0 = unknown) at the context's intrinsics, or None before the map exists."""
        depth = context.reference_depth()
        if depth is None:
            return None
        return np.asarray(depth, dtype=np.float32)


# Fewer overlapping pixels than this and the render cannot be checked against the points: it is not used.
MIN_CHECK_PIXELS = 200


def checked_render_fill(points_depth: np.ndarray, render: np.ndarray, tolerance: float) -> np.ndarray | None:
    """The Gaussian map's rendered depth, brought to the triangulated points' scale, or None when it disagrees.

    points_depth: HxW metres (0 = no point) splatted from the tracker's own map; render: HxW metres (0 = none) of
    the Gaussian map at the same pose. In monocular the Gaussian map is fitted photometrically, within a few
    iterations per keyframe, on poses and a scale that bundle adjustment keeps moving: measured on the generated
    sequences its depth sits 10-30 % (at worst a factor 3) off the points, and filling the pose's depth with it
    doubled the tracking error on some runs. So it is treated like a depth network's output (the paper's S_n):
    its scale is the median point/render ratio where both exist, and it is used only when the robust spread of
    that log-ratio (median absolute deviation) is within `tolerance` (0.05 = 5 %).
    -> HxW float32 metres (0 = unknown), scaled, or None."""
    both = (points_depth > 0) & (render > 0)
    if int(both.sum()) < MIN_CHECK_PIXELS:
        return None
    log_ratio = np.log(points_depth[both] / render[both])
    centre = float(np.median(log_ratio))
    spread = float(np.median(np.abs(log_ratio - centre)))
    if spread > tolerance:
        return None
    return (render * np.float32(np.exp(centre))).astype(np.float32)


def fill_holes_push_pull(depth: np.ndarray, levels: int) -> np.ndarray:
    """Fill the holes of a sparse depth image from the known pixels around them (push-pull interpolation).

    depth: HxW float32 metres, 0 = unknown (the map points' splats). Inverse depth is averaged over a pyramid of
    2x coarser images, each weighted by how many known pixels it pools, and a hole takes the value of the finest
    level that knows its neighbourhood; `levels` bounds the reach to about 2**levels pixels from a known pixel
    (farther holes stay 0: no map point vouches for them). Averaging blurs depth edges, which matters little
    for what the fill serves: the static-scene flow the masks compare against, where a depth error of e only
    moves a pixel by (translation / depth) * e, a fraction of a pixel between consecutive frames.
    -> HxW float32 metres (0 = still unknown); known pixels unchanged."""
    known = depth > 0
    if levels <= 0 or known.all() or not known.any():
        return depth
    depth = np.ascontiguousarray(depth, dtype=np.float32)
    inverse = kernels.inverse_where_known(depth)
    weight = known.astype(np.float32)
    pyramid = [(inverse, weight)]
    for _ in range(levels):
        inv, w = pyramid[-1]
        if min(inv.shape) < 2:
            break
        size = ((inv.shape[1] + 1) // 2, (inv.shape[0] + 1) // 2)
        # INTER_AREA averages each 2x2 block: the pooled inverse depth over the pooled weight is the mean of the
        # known pixels under the block
        inv_sum = cv2.resize(inv * w, size, interpolation=cv2.INTER_AREA)
        w_sum = cv2.resize(w, size, interpolation=cv2.INTER_AREA)
        pyramid.append((np.where(w_sum > 0, inv_sum / np.maximum(w_sum, 1e-12), 0.0).astype(np.float32),
                        (w_sum > 0).astype(np.float32)))
    # pull: from the coarsest level down, each level's holes take the coarser estimate
    estimate, known_coarse = pyramid[-1]
    for inv, w in reversed(pyramid[:-1]):
        size = (inv.shape[1], inv.shape[0])
        up = cv2.resize(estimate, size, interpolation=cv2.INTER_NEAREST)
        up_known = cv2.resize(known_coarse, size, interpolation=cv2.INTER_NEAREST)
        estimate, known_coarse = kernels.pull_level(inv, w, up, up_known)
    return kernels.depth_from_inverse(estimate, depth)
