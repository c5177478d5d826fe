"""Carrying a frame's dynamic mask and P(dynamic) into the next frame along the forward flow.

The masks of frame t-1 are the prior of frame t (the fused mask's temporal filter, the pixels tracking avoids):
each is splatted along the flow to where its pixels land, and a closing fills the holes a stretching motion
leaves.
"""

from __future__ import annotations

import cv2
import numpy as np

from dy3dgs import kernels


def _splat_targets(values0: np.ndarray, flow: np.ndarray):
    """Non-zero pixels of an HxW map of frame t-1 and where the HxWx2 flow lands them in frame t (nearest pixel),
    those landing inside only -> (rows, cols, v, u)."""
    return kernels.splat_targets(np.ascontiguousarray(values0), np.ascontiguousarray(flow, dtype=np.float32))


def _close(image: np.ndarray, close_px: int) -> np.ndarray:
    return cv2.morphologyEx(image, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_px, close_px)))


def warp_mask_forward(mask0: np.ndarray, flow: np.ndarray, close_px: int = 5) -> np.ndarray:
    """Carry an HxW bool mask of frame t-1 into frame t along the HxWx2 flow (forward splat, then closing)."""
    out = np.zeros(mask0.shape, dtype=np.uint8)
    _, _, v, u = _splat_targets(mask0, flow)
    if len(v):
        out[v, u] = 1
        out = _close(out, close_px)
    return out.astype(bool)


def warp_map_forward(values0: np.ndarray, flow: np.ndarray, close_px: int = 5) -> np.ndarray:
    """Carry an HxW float map of frame t-1 (0 = nothing there) into frame t along the HxWx2 flow: each non-zero
    pixel is splatted to its nearest target pixel (the largest value wins where several land), then a grey
    closing fills the holes a stretching motion leaves. -> HxW float32."""
    out = kernels.splat_max(np.ascontiguousarray(values0, dtype=np.float32),
                            np.ascontiguousarray(flow, dtype=np.float32))
    return _close(out, close_px) if out.any() else out
