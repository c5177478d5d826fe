"""The compiled front-end loops (dy3dgs/kernels.py) against the numpy expressions they replaced, on random inputs.

Each reference below is the numpy formulation the tracker used before the loops were compiled; the kernels must
give the same arrays (bit for bit where they do the same float operations, to float rounding where the numpy one
went through cv2.magnitude or a float32 mean).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from dy3dgs import kernels
from dy3dgs.geometry import se3_exp
from dy3dgs.masks.residuals import epipolar_residual, fast_ego_flow, motion_residual

H, W = 60, 80
K = np.array([[70.0, 0.0, 39.6], [0.0, 68.0, 30.2], [0.0, 0.0, 1.0]])


@pytest.fixture(params=[0, 1, 2])
def rng(request):
    return np.random.default_rng(request.param)


def _depth(rng, hole_share=0.3):
    depth = rng.uniform(0.5, 5.0, size=(H, W)).astype(np.float32)
    return np.where(rng.uniform(size=(H, W)) < hole_share, 0.0, depth).astype(np.float32)


def _ego_flow_numpy(depth, K, T):
    u = np.arange(W, dtype=np.float32)[None, :]
    v = np.arange(H, dtype=np.float32)[:, None]
    x = (u - np.float32(K[0, 2])) / np.float32(K[0, 0])
    y = (v - np.float32(K[1, 2])) / np.float32(K[1, 1])
    R, t = T[:3, :3].astype(np.float32), T[:3, 3].astype(np.float32)
    X = (R[0, 0] * x + R[0, 1] * y + R[0, 2]) * depth + t[0]
    Y = (R[1, 0] * x + R[1, 1] * y + R[1, 2]) * depth + t[1]
    Z = (R[2, 0] * x + R[2, 1] * y + R[2, 2]) * depth + t[2]
    valid = (depth > 0) & (Z > 1e-6)
    Zs = np.where(valid, Z, np.float32(1.0))
    flow = np.stack([np.where(valid, np.float32(K[0, 0]) * X / Zs + np.float32(K[0, 2]) - u, 0.0),
                     np.where(valid, np.float32(K[1, 1]) * Y / Zs + np.float32(K[1, 2]) - v, 0.0)], axis=-1)
    return flow.astype(np.float32), valid


def test_ego_flow_is_the_numpy_expression_bit_for_bit(rng):
    depth = _depth(rng)
    T = se3_exp(rng.normal(size=6) * 0.1)
    T[2, 3] -= 3.0  # some points end up behind camera 1: invalid
    flow, valid = fast_ego_flow(depth, K, T)
    ref_flow, ref_valid = _ego_flow_numpy(depth, K, T)
    assert np.array_equal(valid, ref_valid) and 0 < valid.sum() < depth.size
    assert np.array_equal(flow, ref_flow)


def _epipolar_numpy(uv0, target, K, T):
    """Distance of (n, 2) targets from the half-lines on which (n, 2) static pixels of frame 0 land in frame 1."""
    H = K @ T[:3, :3] @ np.linalg.inv(K)
    kt = K @ T[:3, 3]
    u, v = uv0[:, 0].astype(np.float64), uv0[:, 1].astype(np.float64)
    m = [H[i, 0] * u + H[i, 1] * v + H[i, 2] for i in range(3)]
    m3 = np.where(np.abs(m[2]) < 1e-9, 1e-9, m[2])
    ax, ay = m[0] / m3, m[1] / m3
    dx = (kt[0] * m3 - m[0] * kt[2]) / (m3 * m3)
    dy = (kt[1] * m3 - m[1] * kt[2]) / (m3 * m3)
    norm = np.sqrt(dx * dx + dy * dy)
    safe = np.maximum(norm, 1e-12)
    ux, uy = np.where(norm > 1e-9, dx / safe, 0.0), np.where(norm > 1e-9, dy / safe, 0.0)
    vx, vy = target[:, 0] - ax, target[:, 1] - ay
    along = np.maximum(vx * ux + vy * uy, 0.0)
    return np.hypot(vx - along * ux, vy - along * uy).astype(np.float32)


def test_motion_residual_is_the_ego_residual_where_valid_and_the_epipolar_bound_elsewhere(rng):
    depth = _depth(rng)
    T = se3_exp(rng.normal(size=6) * 0.05)
    ego, valid = fast_ego_flow(depth, K, T)
    flow = (ego + rng.normal(size=ego.shape) * 0.7).astype(np.float32)
    residual = motion_residual(flow, ego, valid, K, T)
    expected = np.sqrt(((flow - ego) ** 2).sum(axis=-1)).astype(np.float32)
    rows, cols = np.nonzero(~valid)
    uv0 = np.stack([cols, rows], axis=1).astype(np.float32)
    expected[rows, cols] = _epipolar_numpy(uv0, uv0 + flow[rows, cols], K, T)
    assert residual.dtype == np.float32
    np.testing.assert_allclose(residual, expected, rtol=1e-6, atol=1e-6)
    # without any depth, every pixel gets the epipolar bound
    every = np.stack(np.meshgrid(np.arange(W), np.arange(H)), axis=-1).reshape(-1, 2).astype(np.float32)
    np.testing.assert_allclose(epipolar_residual(flow, K, T),
                               _epipolar_numpy(every, every + flow.reshape(-1, 2), K, T).reshape(H, W),
                               rtol=1e-6, atol=1e-6)


def test_splat_targets_are_the_rounded_landing_pixels_inside_the_image(rng):
    values = np.where(rng.uniform(size=(H, W)) < 0.3, rng.uniform(size=(H, W)), 0.0).astype(np.float32)
    flow = (rng.normal(size=(H, W, 2)) * 4).astype(np.float32)
    flow[0, :5] = 0.5  # exact halves round to even, as np.rint
    values[0, :5] = 1.0
    rows, cols = np.nonzero(values)
    u = np.rint(cols + flow[rows, cols, 0]).astype(np.int64)
    v = np.rint(rows + flow[rows, cols, 1]).astype(np.int64)
    inside = (u >= 0) & (u < W) & (v >= 0) & (v < H)
    got = kernels.splat_targets(values, flow)
    for a, b in zip(got, (rows[inside], cols[inside], v[inside], u[inside])):
        assert np.array_equal(a, b)
    assert np.array_equal(kernels.splat_targets(values > 0, flow)[3], u[inside])
    # the largest value wins where several land on one pixel
    expected = np.zeros((H, W), np.float32)
    np.maximum.at(expected, (v[inside], u[inside]), values[rows[inside], cols[inside]])
    assert np.array_equal(kernels.splat_max(values, flow), expected)


def test_push_pull_steps_are_the_numpy_where_chains(rng):
    depth = _depth(rng, hole_share=0.9)
    inverse = np.where(depth > 0, 1.0 / np.maximum(depth, 1e-6), 0.0).astype(np.float32)
    assert np.array_equal(kernels.inverse_where_known(depth), inverse)
    weight = (rng.uniform(size=(H, W)) < 0.5).astype(np.float32)
    up = rng.uniform(size=(H, W)).astype(np.float32)
    up_known = (rng.uniform(size=(H, W)) < 0.5).astype(np.float32)
    estimate, known = kernels.pull_level(inverse, weight, up, up_known)
    assert np.array_equal(estimate, np.where(weight > 0, inverse, np.where(up_known > 0, up, 0.0)).astype(np.float32))
    assert np.array_equal(known, ((weight > 0) | (up_known > 0)).astype(np.float32))
    expected = np.where(estimate > 0, 1.0 / np.maximum(estimate, 1e-12), 0.0).astype(np.float32)
    expected[depth > 0] = depth[depth > 0]
    assert np.array_equal(kernels.depth_from_inverse(estimate, depth), expected)


def test_lookup_and_cut_leaving(rng):
    labels = rng.integers(0, 7, size=(H, W)).astype(np.int32)
    table = rng.uniform(size=7) < 0.5
    assert np.array_equal(kernels.lookup(labels, table), table[labels])
    mask = rng.uniform(size=(H, W)) < 0.5
    flow = (rng.normal(size=(H, W, 2)) * 6).astype(np.float32)
    ego = (rng.normal(size=(H, W, 2)) * 6).astype(np.float32)
    valid = rng.uniform(size=(H, W)) < 0.5
    motion = np.where(valid[..., None], ego, flow)
    u = np.arange(W, dtype=np.float32)[None, :] + motion[..., 0]
    v = np.arange(H, dtype=np.float32)[:, None] + motion[..., 1]
    m = np.float32(3.0)
    leaving = (u < m) | (u > W - 1 - m) | (v < m) | (v > H - 1 - m)
    assert np.array_equal(kernels.cut_leaving(mask, flow, ego, valid, 3.0), mask & ~leaving)


def _silhouette_numpy(dist, labels):
    ks = np.unique(labels)
    mean_to = np.stack([dist[:, labels == k].astype(np.float64).mean(axis=1) for k in ks], axis=1)
    own = np.searchsorted(ks, labels)
    counts = np.array([(labels == k).sum() for k in ks])
    a = mean_to[np.arange(len(labels)), own] * counts[own] / np.maximum(counts[own] - 1, 1)
    mean_to[np.arange(len(labels)), own] = np.inf
    b = mean_to.min(axis=1)
    s = (b - a) / np.maximum(np.maximum(a, b), 1e-12)
    s[counts[own] == 1] = 0.0
    return float(s.mean())


def test_colour_kernels_are_the_numpy_expressions(rng):
    rgb = rng.integers(0, 256, size=(H, W, 3)).astype(np.uint8)
    for bits in (1, 3, 8):
        for image in (rgb, rgb[5:, 7:]):  # a whole frame and a crop of one (not contiguous)
            r, g, b = ((image[..., c] >> (8 - bits)).astype(np.int32) for c in range(3))
            assert np.array_equal(kernels.colour_codes(image, bits), (r << (2 * bits)) | (g << bits) | b)
    codes = kernels.colour_codes(rgb, 3)
    first, second = rng.uniform(size=(H, W)) < 0.3, rng.uniform(size=(H, W)) < 0.6
    counts_first, counts_second = kernels.masked_histograms(codes, first, second, 512)
    assert np.array_equal(counts_first, np.bincount(codes[first], minlength=512))
    assert np.array_equal(counts_second, np.bincount(codes[second], minlength=512))
    mask, inner, outer = (rng.uniform(size=(H, W)) < p for p in (0.5, 0.2, 0.7))
    table = rng.uniform(size=512) < 0.5
    expected = mask.copy()
    band = outer & ~inner
    expected[band] = table[codes[band]]
    assert np.array_equal(kernels.relabel_band(mask, inner, outer, codes, table), expected)


def test_silhouette_matches_its_definition(rng):
    features = np.r_[rng.normal(size=(60, 3)), rng.normal(size=(40, 3)) + 8.0].astype(np.float32)
    dist = np.sqrt(((features[:, None] - features[None]) ** 2).sum(-1)).astype(np.float32)
    labels = np.r_[np.zeros(60), np.ones(40)].astype(np.int32)
    assert kernels.silhouette(dist, labels) > 0.8  # two well-separated blobs
    labels[7] = 4  # a point alone in its cluster scores 0; labels 2 and 3 are unused
    assert kernels.silhouette(dist, labels) == pytest.approx(_silhouette_numpy(dist, labels), abs=1e-6)
    assert kernels.silhouette(dist, np.zeros(100, np.int32)) == -1.0


def test_point_depth_image_is_a_nearest_point_z_buffer(rng):
    points = np.c_[rng.uniform(-3, 3, 400), rng.uniform(-2, 2, 400), rng.uniform(-1, 6, 400)]
    T_wc = se3_exp(rng.normal(size=6) * 0.1)
    R, t = T_wc[:3, :3], T_wc[:3, 3]
    pc = (points - t) @ R
    front = pc[:, 2] > 1e-3
    pc = pc[front]
    u = np.rint(K[0, 0] * pc[:, 0] / pc[:, 2] + K[0, 2]).astype(np.int64)
    v = np.rint(K[1, 1] * pc[:, 1] / pc[:, 2] + K[1, 2]).astype(np.int64)
    inside = (u >= 0) & (u < W) & (v >= 0) & (v < H)
    for splat in (0, 1, 2):
        inv = np.zeros((H, W), np.float32)
        order = np.argsort(-pc[inside, 2])
        inv[v[inside][order], u[inside][order]] = 1.0 / pc[inside, 2][order]
        if splat:
            inv = cv2.dilate(inv, np.ones((2 * splat + 1, 2 * splat + 1), np.uint8))
        expected = np.zeros((H, W), np.float32)
        np.divide(1.0, inv, out=expected, where=inv > 0)
        got = kernels.point_depth_image(points, R.copy(), t.copy(), K[0, 0], K[1, 1], K[0, 2], K[1, 2], H, W, splat)
        assert np.array_equal(got, expected)


def test_warm_up_runs():
    kernels.warm_up()


@pytest.mark.parametrize("shape", [(60, 80), (37, 53), (48, 66), (5, 7), (1, 9), (9, 1)])
def test_box_means_at_is_cv2_box_filter(rng, shape):
    """The exposure check's patch means, summed at the tracks only, are cv2.boxFilter's float32 means bit for bit
    (reflect-101 border; float32 scaling on OpenCV's SIMD columns, double on the last W % 4)."""
    gray = rng.integers(0, 256, size=shape, dtype=np.uint8)
    rows, cols = (a.ravel().astype(np.int64) for a in np.meshgrid(np.arange(shape[0]), np.arange(shape[1]),
                                                                   indexing="ij"))
    got = kernels.box_means_at(gray, rows, cols, 4).reshape(shape)
    assert np.array_equal(got, cv2.boxFilter(gray, cv2.CV_32F, (9, 9)))
