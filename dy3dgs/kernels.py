"""Compiled per-pixel loops of the tracking front end (numba).

A tracked frame at 320x240 runs dozens of whole-image numpy expressions (the ego flow, the motion residual, the
mask carried along the flow, the depth fill); each one is a pass over 76800 pixels with a temporary array, and
their interpreter overhead and memory traffic added up to a quarter of a frame's time
(results/speed_options.md). Here each of them is one loop compiled by numba: the same arithmetic, one pass, no
temporaries, and the GIL released (`nogil`), so the concurrent mapper's Python can run meanwhile.

numba rather than C of our own: it is a well-kept library with manylinux wheels (its LLVM comes with it, so there
is no compiler to find at run time), the loops stay readable Python beside the code that calls them, and
`cache=True` compiles each kernel once per machine (into `__pycache__`, or $NUMBA_CACHE_DIR where the package
folder is read-only). `warm_up()` loads or compiles them all before a run starts, so no compile lands inside a
timed frame.

Results equal the numpy expressions they replace up to float rounding (the same operations in the same order,
no fast-math; `cv2.magnitude`, which rounds differently from a plain square root by at most 1 ulp, is replaced by
sqrt(x^2 + y^2)). tests/test_kernels.py compares each kernel against the numpy expression on random inputs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = dict(cache=True, nogil=True)


@njit(**_JIT)
def ego_flow(depth: np.ndarray, fx: float, fy: float, cx: float, cy: float, R: np.ndarray,
             t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixel motion of a static scene: HxW float32 depth of frame 0 (metres, 0 = unknown), float32 intrinsics,
    3x3 float32 R and (3,) float32 t of T_c1_c0 -> ((H, W, 2) float32 flow in pixels, (H, W) bool valid: depth
    known and the point in front of camera 1). Invalid pixels get zero flow."""
    h, w = depth.shape
    flow = np.empty((h, w, 2), dtype=np.float32)
    valid = np.empty((h, w), dtype=np.bool_)
    zero, one, near = np.float32(0.0), np.float32(1.0), np.float32(1e-6)
    for i in range(h):
        y = (np.float32(i) - cy) / fy
        for j in range(w):
            d = depth[i, j]
            x = (np.float32(j) - cx) / fx
            X = (R[0, 0] * x + R[0, 1] * y + R[0, 2]) * d + t[0]
            Y = (R[1, 0] * x + R[1, 1] * y + R[1, 2]) * d + t[1]
            Z = (R[2, 0] * x + R[2, 1] * y + R[2, 2]) * d + t[2]
            ok = (d > zero) & (Z > near)
            Zs = Z if ok else one  # selects, not branches: the loop vectorises
            valid[i, j] = ok
            flow[i, j, 0] = (fx * X / Zs + cx - np.float32(j)) if ok else zero
            flow[i, j, 1] = (fy * Y / Zs + cy - np.float32(i)) if ok else zero
    return flow, valid


@njit(**_JIT)
def epipolar_distance(u: float, v: float, tu: float, tv: float, H: np.ndarray, kt: np.ndarray) -> float:
    """Distance (px) of target (tu, tv) from the half-line on which a static pixel (u, v) of frame 0 lands in
    frame 1 as its unknown inverse depth grows from 0 (`masks.residuals.epipolar_residual`): 3x3 float64
    H = K R K^-1, (3,) kt = K t."""
    m0 = H[0, 0] * u + H[0, 1] * v + H[0, 2]
    m1 = H[1, 0] * u + H[1, 1] * v + H[1, 2]
    m2 = H[2, 0] * u + H[2, 1] * v + H[2, 2]
    m3 = 1e-9 if abs(m2) < 1e-9 else m2
    ax, ay = m0 / m3, m1 / m3
    dx = (kt[0] * m3 - m0 * kt[2]) / (m3 * m3)
    dy = (kt[1] * m3 - m1 * kt[2]) / (m3 * m3)
    norm = math.sqrt(dx * dx + dy * dy)
    ux = dx / norm if norm > 1e-9 else 0.0
    uy = dy / norm if norm > 1e-9 else 0.0
    vx, vy = tu - ax, tv - ay
    along = max(vx * ux + vy * uy, 0.0)
    ex, ey = vx - along * ux, vy - along * uy
    return math.sqrt(ex * ex + ey * ey)  # not hypot (a libm call, which keeps the loop scalar): no overflow here


@njit(**_JIT)
def ego_residual_or_epipolar(flow: np.ndarray, ego: np.ndarray, valid: np.ndarray, H: np.ndarray,
                             kt: np.ndarray) -> np.ndarray:
    """HxW float32 residual (px) of the (H, W, 2) float32 observed flow: |flow - ego| where the (H, W, 2) ego flow
    is valid, the epipolar distance (`epipolar_distance`, depth-free) elsewhere."""
    h, w = valid.shape
    out = np.empty((h, w), dtype=np.float32)
    for i in range(h):
        for j in range(w):
            fu, fv = flow[i, j, 0], flow[i, j, 1]
            if valid[i, j]:
                du, dv = fu - ego[i, j, 0], fv - ego[i, j, 1]
                out[i, j] = np.sqrt(du * du + dv * dv)
            else:
                # the target in float32 first, as the numpy version forms it (uv0 + flow in float32)
                tu = np.float32(np.float32(j) + fu)
                tv = np.float32(np.float32(i) + fv)
                out[i, j] = np.float32(epipolar_distance(float(j), float(i), float(tu), float(tv), H, kt))
    return out


@njit(**_JIT)
def splat_targets(values0: np.ndarray, flow: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Non-zero pixels of an HxW map of frame t-1 and the pixel of frame t where the (H, W, 2) float32 flow lands
    each (the landing point in float64, rounded half to even as np.rint), those landing inside only ->
    (rows, cols, v, u) int64, in row-major order of the source pixels."""
    h, w = values0.shape
    n = 0
    for i in range(h):
        for j in range(w):
            if values0[i, j] != 0:
                n += 1
    rows = np.empty(n, dtype=np.int64)
    cols = np.empty(n, dtype=np.int64)
    vs = np.empty(n, dtype=np.int64)
    us = np.empty(n, dtype=np.int64)
    k = 0
    for i in range(h):
        for j in range(w):
            if values0[i, j] == 0:
                continue
            u = np.rint(float(j) + float(flow[i, j, 0]))
            v = np.rint(float(i) + float(flow[i, j, 1]))
            if u >= 0 and u < w and v >= 0 and v < h:
                rows[k], cols[k], vs[k], us[k] = i, j, int(v), int(u)
                k += 1
    return rows[:k], cols[:k], vs[:k], us[:k]


@njit(**_JIT)
def inverse_where_known(depth: np.ndarray) -> np.ndarray:
    """HxW float32 depth (0 = unknown) -> HxW float32 1 / max(depth, 1e-6) where known, 0 elsewhere."""
    h, w = depth.shape
    out = np.zeros((h, w), dtype=np.float32)
    for i in range(h):
        for j in range(w):
            d = depth[i, j]
            if d > 0:
                out[i, j] = np.float32(1.0) / max(d, np.float32(1e-6))
    return out


@njit(**_JIT)
def pull_level(inv: np.ndarray, weight: np.ndarray, up: np.ndarray, up_known: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One pull step of the push-pull fill: HxW float32 level estimate `inv` where its `weight` > 0, else the
    coarser level's upsampled estimate `up` where `up_known` > 0, else 0 -> (estimate, known as float32 0/1)."""
    h, w = inv.shape
    estimate = np.zeros((h, w), dtype=np.float32)
    known = np.zeros((h, w), dtype=np.float32)
    for i in range(h):
        for j in range(w):
            if weight[i, j] > 0:
                estimate[i, j] = inv[i, j]
                known[i, j] = 1.0
            elif up_known[i, j] > 0:
                estimate[i, j] = up[i, j]
                known[i, j] = 1.0
    return estimate, known


@njit(**_JIT)
def depth_from_inverse(estimate: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """The push-pull fill's result: `depth` where known (> 0), else 1 / max(estimate, 1e-12) where the HxW float32
    inverse-depth estimate is positive, else 0."""
    h, w = depth.shape
    out = np.zeros((h, w), dtype=np.float32)
    for i in range(h):
        for j in range(w):
            if depth[i, j] > 0:
                out[i, j] = depth[i, j]
            elif estimate[i, j] > 0:
                out[i, j] = np.float32(1.0) / max(estimate[i, j], np.float32(1e-12))
    return out


@njit(**_JIT)
def lookup(labels: np.ndarray, table: np.ndarray) -> np.ndarray:
    """HxW int32 labels -> HxW table[labels] (e.g. a bool keep-flag per connected component)."""
    h, w = labels.shape
    out = np.empty((h, w), dtype=table.dtype)
    for i in range(h):
        for j in range(w):
            out[i, j] = table[labels[i, j]]
    return out


@njit(**_JIT)
def cut_leaving(mask: np.ndarray, flow: np.ndarray, ego: np.ndarray, ego_valid: np.ndarray,
                margin: float) -> np.ndarray:
    """HxW bool mask of frame t-1 less its pixels whose expected position in frame t (the (H, W, 2) float32 ego
    flow where `ego_valid`, the observed flow elsewhere) lies outside the image shrunk by `margin` px
    (`masks.flow_mask.FlowMask.leaving_view`). Pass ego_valid all False to use the observed flow only."""
    h, w = mask.shape
    m = np.float32(margin)
    right, bottom = np.float32(w - 1) - m, np.float32(h - 1) - m
    out = mask.copy()
    for i in range(h):
        for j in range(w):
            if not mask[i, j]:
                continue
            if ego_valid[i, j]:
                du, dv = ego[i, j, 0], ego[i, j, 1]
            else:
                du, dv = flow[i, j, 0], flow[i, j, 1]
            u = np.float32(j) + du
            v = np.float32(i) + dv
            if u < m or u > right or v < m or v > bottom:
                out[i, j] = False
    return out


@njit(**_JIT)
def silhouette(dist: np.ndarray, labels: np.ndarray) -> float:
    """Mean silhouette score of a clustering from its (n, n) pairwise distances and (n,) int labels: per point
    (b - a) / max(a, b), a = mean distance to the others of its cluster, b = the least mean distance to another
    cluster (0 for a point alone in its cluster); -1 for fewer than two clusters."""
    n = labels.shape[0]
    k_max = 0
    for i in range(n):
        k_max = max(k_max, labels[i] + 1)
    counts = np.zeros(k_max, dtype=np.int64)
    for i in range(n):
        counts[labels[i]] += 1
    if np.count_nonzero(counts) < 2:
        return -1.0
    sums = np.zeros(k_max)
    total = 0.0
    for i in range(n):
        sums[:] = 0.0
        for j in range(n):
            sums[labels[j]] += dist[i, j]
        own = labels[i]
        if counts[own] == 1:
            continue
        a = sums[own] / (counts[own] - 1)
        b = np.inf
        for k in range(k_max):
            if k != own and counts[k] > 0:
                b = min(b, sums[k] / counts[k])
        total += (b - a) / max(max(a, b), 1e-12)
    return total / n


@njit(**_JIT)
def splat_max(values0: np.ndarray, flow: np.ndarray) -> np.ndarray:
    """HxW float32 map of frame t-1 (0 = nothing) carried along the (H, W, 2) float32 flow into frame t: each
    non-zero pixel lands on its nearest target pixel (`splat_targets`), the largest value winning -> HxW float32."""
    h, w = values0.shape
    out = np.zeros((h, w), dtype=np.float32)
    for i in range(h):
        for j in range(w):
            value = values0[i, j]
            if value == 0:
                continue
            u = np.rint(float(j) + float(flow[i, j, 0]))
            v = np.rint(float(i) + float(flow[i, j, 1]))
            if u >= 0 and u < w and v >= 0 and v < h:
                out[int(v), int(u)] = max(out[int(v), int(u)], np.float32(value))
    return out


@njit(**_JIT)
def point_depth_image(points_w: np.ndarray, R: np.ndarray, t: np.ndarray, fx: float, fy: float, cx: float,
                      cy: float, height: int, width: int, splat_px: int) -> np.ndarray:
    """Depth image (HxW float32 metres, 0 = unknown) of (m, 3) world points seen by a camera at R, t (camera to
    world): each point in front (z > 1e-3 m) covers the (2 splat_px + 1)^2 square around its nearest pixel, and
    the nearest point wins (the largest inverse depth, in float32)."""
    inv = np.zeros((height, width), dtype=np.float32)
    for k in range(points_w.shape[0]):
        dx, dy, dz = points_w[k, 0] - t[0], points_w[k, 1] - t[1], points_w[k, 2] - t[2]
        # camera coordinates R^T (p - t), i.e. (p - t) @ R
        x = dx * R[0, 0] + dy * R[1, 0] + dz * R[2, 0]
        y = dx * R[0, 1] + dy * R[1, 1] + dz * R[2, 1]
        z = dx * R[0, 2] + dy * R[1, 2] + dz * R[2, 2]
        if not z > 1e-3:
            continue
        u = int(np.rint(fx * x / z + cx))
        v = int(np.rint(fy * y / z + cy))
        if u < 0 or u >= width or v < 0 or v >= height:
            continue
        value = np.float32(1.0 / z)
        for i in range(max(v - splat_px, 0), min(v + splat_px + 1, height)):
            for j in range(max(u - splat_px, 0), min(u + splat_px + 1, width)):
                if value > inv[i, j]:
                    inv[i, j] = value
    depth = np.zeros((height, width), dtype=np.float32)
    for i in range(height):
        for j in range(width):
            if inv[i, j] > 0:
                depth[i, j] = np.float32(1.0) / inv[i, j]
    return depth


@njit(**_JIT)
def colour_codes(rgb: np.ndarray, bits: int) -> np.ndarray:
    """HxWx3 uint8 RGB -> HxW int32 index of each pixel's colour in a (2^bits)^3 histogram: the top `bits` bits of
    red, green and blue side by side (`masks.colour_refine.colour_codes`)."""
    h, w = rgb.shape[0], rgb.shape[1]
    shift = 8 - bits
    out = np.empty((h, w), dtype=np.int32)
    for i in range(h):
        for j in range(w):
            r = np.int32(rgb[i, j, 0] >> shift)
            g = np.int32(rgb[i, j, 1] >> shift)
            b = np.int32(rgb[i, j, 2] >> shift)
            out[i, j] = (r << (2 * bits)) | (g << bits) | b
    return out


@njit(**_JIT)
def masked_histograms(codes: np.ndarray, first: np.ndarray, second: np.ndarray,
                      n_codes: int) -> tuple[np.ndarray, np.ndarray]:
    """HxW int32 codes in [0, n_codes), two HxW bool selections -> ((n_codes,) int64 counts of the codes under
    `first`, the same under `second`): np.bincount(codes[first], minlength=n_codes) and its twin, in one pass."""
    h, w = codes.shape
    counts_first = np.zeros(n_codes, dtype=np.int64)
    counts_second = np.zeros(n_codes, dtype=np.int64)
    for i in range(h):
        for j in range(w):
            if first[i, j]:
                counts_first[codes[i, j]] += 1
            if second[i, j]:
                counts_second[codes[i, j]] += 1
    return counts_first, counts_second


@njit(**_JIT)
def relabel_band(mask: np.ndarray, inner: np.ndarray, outer: np.ndarray, codes: np.ndarray,
                 table: np.ndarray) -> np.ndarray:
    """HxW bool mask with the pixels of `outer` and not `inner` (HxW bool) set to table[codes] ((n,) bool table,
    HxW int32 codes), the others unchanged -> a new HxW bool array."""
    h, w = mask.shape
    out = mask.copy()
    for i in range(h):
        for j in range(w):
            if outer[i, j] and not inner[i, j]:
                out[i, j] = table[codes[i, j]]
    return out


@njit(**_JIT)
def _reflect_101(i: int, n: int) -> int:
    """Index i folded into 0..n-1 as OpenCV's BORDER_REFLECT_101 folds it (gfedcb|abcdefgh|gfedcba)."""
    if n == 1:
        return 0
    while i < 0 or i >= n:
        i = -i if i < 0 else 2 * n - 2 - i
    return i


@njit(**_JIT)
def box_means_at(gray: np.ndarray, rows: np.ndarray, cols: np.ndarray, radius: int) -> np.ndarray:
    """(m,) float32 means of the (2 radius + 1)^2 patches of an HxW uint8 image centred at (m,) int64 pixels
    (rows, cols inside the image): cv2.boxFilter(gray, cv2.CV_32F, (2 r + 1, 2 r + 1)) read at those pixels, bit
    for bit. OpenCV sums the window in integers (reflect-101 border) and scales the sum in float32 on the columns
    its SIMD loop covers (all but the last W % 4, for any vector width: a 4-lane pass follows the wide one) and in
    double on those last columns; both are reproduced here (`track_refinement._point_means_exact` checks it
    against OpenCV once per image shape)."""
    h, w = gray.shape
    side = 2 * radius + 1
    scale = 1.0 / (side * side)
    scale32 = np.float32(scale)
    vector_cols = w - w % 4
    out = np.empty(len(rows), dtype=np.float32)
    for k in range(len(rows)):
        r0, c0 = rows[k], cols[k]
        total = 0
        for di in range(-radius, radius + 1):
            i = _reflect_101(r0 + di, h)
            for dj in range(-radius, radius + 1):
                total += np.int64(gray[i, _reflect_101(c0 + dj, w)])
        out[k] = np.float32(total) * scale32 if c0 < vector_cols else np.float32(total * scale)
    return out


def warm_up() -> None:
    """Compile (first time on this machine) or load from the cache every kernel for the array types the tracker
    passes, so that no compile happens inside a timed frame."""
    depth = np.ones((2, 3), dtype=np.float32)
    R, t = np.eye(3, dtype=np.float32), np.zeros(3, dtype=np.float32)
    one = np.float32(1.0)
    flow, valid = ego_flow(depth, one, one, one, one, R, t)
    ego_residual_or_epipolar(flow, flow, valid, np.eye(3), np.zeros(3))
    splat_targets(valid, flow)
    splat_targets(depth, flow)
    inverse = inverse_where_known(depth)
    pull_level(inverse, depth, inverse, depth)
    depth_from_inverse(inverse, depth)
    lookup(np.zeros((2, 3), dtype=np.int32), np.zeros(1, dtype=np.bool_))
    cut_leaving(valid, flow, flow, valid, 3.0)
    silhouette(np.zeros((2, 2), dtype=np.float32), np.array([0, 1], dtype=np.int32))
    splat_max(depth, flow)
    point_depth_image(np.ones((1, 3)), np.eye(3), np.zeros(3), 1.0, 1.0, 0.0, 0.0, 2, 3, 1)
    rgb = np.zeros((2, 4, 3), dtype=np.uint8)
    colour_codes(rgb[:, 1:], 3)  # a crop of a frame, as the colour refinement passes it
    codes = colour_codes(rgb, 3)
    masked_histograms(codes, valid, valid, 512)
    relabel_band(valid, valid, valid, codes, np.zeros(512, dtype=np.bool_))
    box_means_at(np.zeros((2, 3), dtype=np.uint8), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), 4)
