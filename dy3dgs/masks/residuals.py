"""Motion residuals behind the flow and depth masks: how far each pixel's observed motion is from what the
camera's own motion would produce on a static scene.

- `ego_residual`: |observed flow - ego flow| where depth is known (the full static-scene prediction);
- `epipolar_residual`: where depth is unknown, the distance of the flow target from the image of the pixel's
  viewing ray in frame 1 (the half-line from the point at infinity towards the epipole) - a lower bound of the
  ego residual that needs no depth;
- `model_free_residual`: before any pose exists, the distance to a robustly fitted homography or fundamental
  matrix (Sampson), whichever GRIC prefers, both RANSAC on a grid of flow correspondences;
- `depth_consistency`: relative disagreement between the depth of frame t-1 carried by the pose into frame t and
  the depth frame t shows there.
"""

from __future__ import annotations

import cv2
import numpy as np

from dy3dgs import kernels
from dy3dgs.geometry import pixel_grid
from dy3dgs.masks.base import sample_grid


def ego_residual(flow: np.ndarray, ego_flow: np.ndarray, ego_valid: np.ndarray) -> np.ndarray:
    """HxWx2 observed and ego flow, HxW valid -> HxW float32 residual in pixels (NaN where invalid)."""
    r = np.linalg.norm(flow - ego_flow, axis=-1).astype(np.float32)
    r[~ego_valid] = np.nan
    return r


def _epipolar_model(K: np.ndarray, T_c1_c0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(3x3 H = K R K^-1, (3,) K t) of a 4x4 relative pose, in float64: the epipolar residual's two terms."""
    K = np.asarray(K, dtype=np.float64)
    H = K @ T_c1_c0[:3, :3] @ np.linalg.inv(K)
    return np.ascontiguousarray(H, dtype=np.float64), np.ascontiguousarray(K @ T_c1_c0[:3, 3], dtype=np.float64)


def epipolar_residual(flow: np.ndarray, K: np.ndarray, T_c1_c0: np.ndarray) -> np.ndarray:
    """Depth-free residual of every pixel: HxWx2 float flow -> HxW float32 pixels (`kernels.epipolar_distance`).

    A static pixel x0 at unknown depth d lands in frame 1 on the projective segment from a = pi(K R K^-1 x0)
    (d = infinity) moving towards the epipole as 1/d grows; the residual is the distance of the flow's target from
    that half-line (for a pure rotation the segment is the point a itself)."""
    H, kt = _epipolar_model(K, T_c1_c0)
    flow = np.ascontiguousarray(flow, dtype=np.float32)
    # no pixel has an ego flow: the kernel's epipolar branch everywhere
    return kernels.ego_residual_or_epipolar(flow, flow, np.zeros(flow.shape[:2], dtype=bool), H, kt)


def _homography_error(H: np.ndarray, x0: np.ndarray, uv1: np.ndarray) -> np.ndarray:
    """(n,) transfer distance (px) of the (n, 2) targets `uv1` from H applied to the (n, 3) homogeneous `x0`."""
    proj = x0 @ H.T
    proj = proj[:, :2] / np.where(np.abs(proj[:, 2:]) < 1e-9, 1e-9, proj[:, 2:])
    return np.linalg.norm(uv1 - proj, axis=1)


def _sampson_error(F: np.ndarray, x0: np.ndarray, uv1: np.ndarray) -> np.ndarray:
    """(n,) Sampson distance (px) of the correspondences (n, 3) homogeneous `x0` -> (n, 2) `uv1` to F."""
    x1 = np.concatenate([uv1, np.ones((len(uv1), 1))], axis=1)
    Fx0 = x0 @ F.T
    Ftx1 = x1 @ F
    num = (x1 * Fx0).sum(axis=1) ** 2
    den = Fx0[:, 0] ** 2 + Fx0[:, 1] ** 2 + Ftx1[:, 0] ** 2 + Ftx1[:, 1] ** 2
    return np.sqrt(num / np.maximum(den, 1e-12))


def gric(errors_px: np.ndarray, noise_px: float, manifold_dim: int, n_params: int) -> float:
    """Torr's Geometric Robust Information Criterion of a two-view model (lower is better): the capped squared
    errors (in units of the noise variance) plus a penalty for the model's dimension and parameters. Data are
    4-D (two image points); the cap is that of an outlier, 2 (4 - d)."""
    n = len(errors_px)
    e2 = (errors_px / noise_px) ** 2
    return float(np.minimum(e2, 2.0 * (4 - manifold_dim)).sum() + np.log(4.0) * manifold_dim * n
                 + np.log(4.0 * n) * n_params)


MODEL_SELECTIONS = ("inliers", "gric")


_PIXEL_ROWS: dict = {}  # (H, W) -> `_pixel_rows`' two arrays, read-only


def _pixel_rows(h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """((H W, 2) float64 pixel coordinates (u, v) in row-major order, (H W, 3) the same homogeneous), made once
    per image size: every frame before the first pose evaluates its two-view model at every pixel, and building
    the grid cost ~2.7 ms of the ~14 ms a call. Read-only, as they are shared between calls."""
    if (h, w) not in _PIXEL_ROWS:
        uv0 = pixel_grid(h, w).reshape(-1, 2).astype(np.float64)
        x0 = np.concatenate([uv0, np.ones((len(uv0), 1))], axis=1)
        uv0.setflags(write=False)
        x0.setflags(write=False)
        _PIXEL_ROWS[(h, w)] = (uv0, x0)
    return _PIXEL_ROWS[(h, w)]


def model_free_residual(flow: np.ndarray, grid_step: int = 8, ransac_px: float = 1.0,
                        selection: str = "inliers", noise_px: float = 0.5) -> np.ndarray | None:
    """Residual to a two-view model fitted robustly to the flow itself: HxWx2 -> HxW float32 pixels, or None when
    too few correspondences.

    The model is a homography or a fundamental matrix (RANSAC on a grid of flow correspondences). `selection`
    picks between them:
    - 'inliers' (the default): the homography when it has at least 95 % of the fundamental matrix's inliers at
      `ransac_px`. A fundamental matrix fits any correspondence along its epipolar line, and with little camera
      translation it is ill-posed and bends its epipolar lines through a mover's motion too; where every point of
      a near-still background is an inlier of both models, the movers' points decide the count for it. The
      camera's first frames on the generated walking scene (0.3-0.9 px of background flow) had their walkers'
      2.6 px of flow explained to 0.1-0.3 px: no mask at all until the map started.
    - 'gric': the lower GRIC (`gric`, flow noise `noise_px`), which charges the fundamental matrix for its extra
      dimension, so it wins only when parallax across the static scene leaves the homography clearly worse. It
      finds those walkers (tuning seeds, mask IoU +0.02-0.06 on six of seven scenes), but the tracker did worse
      with that mask during its start on the tuning seeds (one balloon run broke, 0.7 -> 12.6 cm), so it is not
      the default (results/mask_colour_refine.md)."""
    if selection not in MODEL_SELECTIONS:
        raise ValueError(f"model selection {selection!r} is not one of {MODEL_SELECTIONS}")
    h, w = flow.shape[:2]
    rows, cols = sample_grid(h, w, grid_step)
    p0 = np.stack([cols, rows], axis=1).astype(np.float32)
    p1 = p0 + flow[rows, cols]
    inside = (p1[:, 0] >= 0) & (p1[:, 0] < w) & (p1[:, 1] >= 0) & (p1[:, 1] < h)
    p0, p1 = p0[inside], p1[inside]
    if len(p0) < 16:
        return None
    H, h_inliers = cv2.findHomography(p0, p1, cv2.RANSAC, ransac_px)
    F, f_inliers = cv2.findFundamentalMat(p0, p1, cv2.FM_RANSAC, ransac_px, 0.99)
    has_H = H is not None and H.shape == (3, 3)
    has_F = F is not None and F.shape == (3, 3) and f_inliers is not None and int(f_inliers.sum()) > 0
    if not (has_H or has_F):
        return None
    use_H = has_H
    if has_H and has_F and selection == "inliers":
        use_H = int(h_inliers.sum()) >= 0.95 * int(f_inliers.sum())
    elif has_H and has_F:
        s0 = np.concatenate([p0.astype(np.float64), np.ones((len(p0), 1))], axis=1)
        s1 = p1.astype(np.float64)
        # the homography's transfer error measures both images' noise along one image: / sqrt(2) for the 4-D distance
        gric_H = gric(_homography_error(H, s0, s1) / np.sqrt(2.0), noise_px, manifold_dim=2, n_params=8)
        gric_F = gric(_sampson_error(F, s0, s1), noise_px, manifold_dim=3, n_params=7)
        use_H = gric_H <= gric_F
    uv0, x0 = _pixel_rows(h, w)
    uv1 = uv0 + flow.reshape(-1, 2)
    r = _homography_error(H, x0, uv1) if use_H else _sampson_error(F, x0, uv1)
    return r.reshape(h, w).astype(np.float32)


def motion_residual(flow: np.ndarray, ego_flow: np.ndarray | None, ego_valid: np.ndarray | None,
                    K: np.ndarray | None, T_c1_c0: np.ndarray | None,
                    model_selection: str = "inliers") -> np.ndarray | None:
    """The best residual the inputs allow (HxW float32 pixels, finite everywhere) or None: the ego residual where
    depth is known, the epipolar bound elsewhere when a pose is known, the model-free fit before any pose (its
    homography / fundamental matrix choice by `model_selection`, see `model_free_residual`)."""
    if ego_flow is not None and ego_valid is not None:
        if T_c1_c0 is not None and K is not None:
            H, kt = _epipolar_model(K, T_c1_c0)
            return kernels.ego_residual_or_epipolar(np.ascontiguousarray(flow, dtype=np.float32),
                                                    np.ascontiguousarray(ego_flow, dtype=np.float32),
                                                    np.ascontiguousarray(ego_valid), H, kt)
        diff = flow - ego_flow
        residual = cv2.magnitude(np.ascontiguousarray(diff[..., 0]), np.ascontiguousarray(diff[..., 1]))
        if ego_valid.mean() > 0.5:
            residual[~ego_valid] = 0.0
            return residual
    elif T_c1_c0 is not None and K is not None:
        return epipolar_residual(flow, K, T_c1_c0)
    return model_free_residual(flow, selection=model_selection)


def fast_ego_flow(depth: np.ndarray, K: np.ndarray, T_c1_c0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`dy3dgs.geometry.ego_flow` in float32 (the tracker's hot path): HxW depth of frame 0, 4x4 relative pose ->
    ((H, W, 2) float32 flow, (H, W) bool valid)."""
    return kernels.ego_flow(np.ascontiguousarray(depth, dtype=np.float32), np.float32(K[0, 0]), np.float32(K[1, 1]),
                            np.float32(K[0, 2]), np.float32(K[1, 2]),
                            np.ascontiguousarray(T_c1_c0[:3, :3], dtype=np.float32),
                            np.ascontiguousarray(T_c1_c0[:3, 3], dtype=np.float32))


def depth_consistency(depth0: np.ndarray, depth1: np.ndarray, K: np.ndarray, T_c1_c0: np.ndarray,
                      ego: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Depth of frame t-1 carried into frame t by the pose vs the depth frame t shows at that place.

    HxW depth0, depth1 (metres, 0 = unknown), 3x3 K, 4x4 T_c1_c0 -> (HxW float32 relative error |d1 - z| / z in
    frame-0 pixels, HxW bool valid). A static point agrees up to depth noise; a point that moved leaves behind
    whatever is now seen where it should be, so the error is large on moving objects (their leading and trailing
    parts, and all of them when they move along the viewing ray). `ego`: the (ego flow, valid) of this depth and
    pose when the caller has it already."""
    h, w = depth0.shape
    flow, valid = ego if ego is not None else fast_ego_flow(depth0, K, T_c1_c0)
    valid = valid.copy()
    grid_u = np.arange(w, dtype=np.float32)[None, :] + flow[..., 0]
    grid_v = np.arange(h, dtype=np.float32)[:, None] + flow[..., 1]
    d1 = cv2.remap(depth1.astype(np.float32), grid_u, grid_v, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT,
                   borderValue=0)
    # the predicted depth z in frame 1 (recomputed: fast_ego_flow returns only the pixel motion)
    u = np.arange(w, dtype=np.float32)[None, :]
    v = np.arange(h, dtype=np.float32)[:, None]
    R = T_c1_c0[:3, :3].astype(np.float32)
    x = (u - np.float32(K[0, 2])) / np.float32(K[0, 0])
    y = (v - np.float32(K[1, 2])) / np.float32(K[1, 1])
    z = (R[2, 0] * x + R[2, 1] * y + R[2, 2]) * depth0.astype(np.float32) + np.float32(T_c1_c0[2, 3])
    valid &= d1 > 0
    rel = np.zeros((h, w), dtype=np.float32)
    rel[valid] = np.abs(d1[valid] - z[valid]) / z[valid]
    return rel, valid
