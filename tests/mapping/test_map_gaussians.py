"""The Gaussian map: birth from depth at the right 3D places, pruning (dynamic-born, seen on dynamic pixels,
transparent), densification, and pose corrections carried by anchored Gaussians."""

import numpy as np
import torch

from dy3dgs.geometry import transform_points
from dy3dgs.mapping.gaussians import GaussianMap, seeds_from_depth

LRS = {"means": 1e-3, "log_scales": 1e-3, "quats": 1e-3, "opacity_logits": 1e-2, "color_logits": 1e-2}
K = np.array([[50.0, 0, 15.5], [0, 50.0, 11.5], [0, 0, 1]])


def _pose():
    T = np.eye(4)
    c, s = np.cos(0.3), np.sin(0.3)
    T[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    T[:3, 3] = [0.5, -0.2, 1.0]
    return T


def test_seeds_sit_on_the_backprojected_pixels_and_skip_dynamic_and_unknown_depth():
    h, w = 24, 32
    depth = np.linspace(1.0, 4.0, h * w, dtype=np.float32).reshape(h, w)
    depth[:, :4] = 0.0                       # unknown depth
    dynamic = np.zeros((h, w), bool)
    dynamic[10:14, 10:20] = True
    rgb = np.random.default_rng(0).integers(0, 255, (h, w, 3), dtype=np.uint8)
    T = _pose()
    seeds = seeds_from_depth(rgb, depth, dynamic, K, T, anchor=7, stride=2)
    # back to the camera: each seed projects onto a grid pixel, with that pixel's depth and colour
    pts_c = transform_points(np.linalg.inv(T), seeds.means.astype(np.float64))
    u = K[0, 0] * pts_c[:, 0] / pts_c[:, 2] + K[0, 2]
    v = K[1, 1] * pts_c[:, 1] / pts_c[:, 2] + K[1, 2]
    ui, vi = np.round(u).astype(int), np.round(v).astype(int)
    assert np.allclose(u, ui, atol=1e-3) and np.allclose(v, vi, atol=1e-3)
    assert np.all(ui % 2 == 1) and np.all(vi % 2 == 1)
    assert np.allclose(pts_c[:, 2], depth[vi, ui], rtol=1e-5)
    assert np.allclose(seeds.colors * 255, rgb[vi, ui], atol=1e-3)
    assert not dynamic[vi, ui].any() and np.all(depth[vi, ui] > 0)
    expected = ((depth[1::2, 1::2] > 0) & ~dynamic[1::2, 1::2]).sum()
    assert len(seeds) == expected and seeds.anchor == 7 and not seeds.born_dynamic.any()
    # radius: a stride-2 pixel block at depth z is 2 z / f metres wide
    assert np.allclose(seeds.radii, 2 * pts_c[:, 2] / 50.0, rtol=1e-5)


def test_dynamic_born_gaussians_are_pruned():
    h, w = 12, 16
    depth = np.full((h, w), 2.0, np.float32)
    dynamic = np.zeros((h, w), bool)
    dynamic[:, :8] = True
    rgb = np.full((h, w, 3), 128, np.uint8)
    seeds = seeds_from_depth(rgb, depth, dynamic, K, np.eye(4), anchor=0, stride=1, include_dynamic=True)
    assert seeds.born_dynamic.sum() == dynamic.sum()
    g = GaussianMap(LRS)
    g.add(seeds)
    counts = g.prune(min_opacity=0.0, max_scale_m=1e9, dynamic_ratio=1.0, min_dynamic_hits=10**6)
    assert counts["born_dynamic"] == dynamic.sum()
    assert len(g) == (~dynamic).sum() and not g.born_dynamic.any()


def _wall_map(n_side=8, z=2.0):
    xs = np.linspace(-0.5, 0.5, n_side, dtype=np.float32)
    X, Y = np.meshgrid(xs, xs)
    means = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z, np.float32)], axis=-1)
    from dy3dgs.mapping.gaussians import Seeds

    g = GaussianMap(LRS)
    g.add(Seeds(means=means, radii=np.full(len(means), 0.05, np.float32),
                colors=np.full((len(means), 3), 0.5, np.float32), born_dynamic=np.zeros(len(means), bool), anchor=0))
    return g


def test_gaussians_seen_on_dynamic_pixels_consistently_are_pruned_but_occluded_ones_are_not():
    g = _wall_map(z=2.0)
    h, w = 24, 32
    K_img = np.array([[20.0, 0, 15.5], [0, 20.0, 11.5], [0, 0, 1]])
    dynamic = np.zeros((h, w), bool)
    dynamic[:, :16] = True                    # left half of the image is a moving object ...
    depth_on = np.full((h, w), 2.0, np.float32)   # ... at the Gaussians' depth: they sit on it
    for _ in range(3):
        g.observe(K_img, np.eye(4), dynamic, depth_on)
    left = g.means[:, 0].detach().numpy() < 0
    assert np.all(g.seen_dynamic.numpy()[left] == 3) and np.all(g.seen_static.numpy()[~left] == 3)

    occluded = _wall_map(z=2.0)
    depth_front = np.full((h, w), 1.0, np.float32)  # the object is 1 m in front: the wall is hidden behind it
    for _ in range(3):
        occluded.observe(K_img, np.eye(4), dynamic, depth_front)
    assert occluded.seen_dynamic.sum() == 0

    counts = g.prune(min_opacity=0.0, max_scale_m=1e9, dynamic_ratio=0.6, min_dynamic_hits=2)
    assert counts["seen_dynamic"] == left.sum() and len(g) == (~left).sum()
    assert np.all(g.means[:, 0].detach().numpy() > 0)


def test_transparent_and_huge_gaussians_are_pruned():
    g = _wall_map()
    with torch.no_grad():
        g.opacity_logits[:5] = -10.0
        g.log_scales[5:7] = np.log(3.0)
    counts = g.prune(min_opacity=0.01, max_scale_m=1.0, dynamic_ratio=1.0, min_dynamic_hits=10**6)
    assert counts["transparent"] == 5 and counts["huge"] == 2 and len(g) == 64 - 7


def test_densify_clones_small_and_splits_large_hot_gaussians_and_keeps_adam_state():
    g = _wall_map()
    with torch.no_grad():
        g.log_scales[:4] = np.log(0.5)         # large: split
    loss = (g.means ** 2).sum() + g.color_logits.sum()
    loss.backward()
    g.step()
    exp_avg_before = g.optimizer.state[g.color_logits]["exp_avg"].clone()
    g.grad_accum[:] = 0.0
    g.grad_accum[:2] = 1.0                     # two large, hot
    g.grad_accum[10:13] = 1.0                  # three small, hot
    cloned, split = g.densify(grad_threshold=0.5, split_scale=0.2, max_gaussians=1000,
                              generator=torch.Generator().manual_seed(0))
    assert (cloned, split) == (3, 2) and len(g) == 64 + 5
    assert torch.allclose(torch.exp(g.log_scales[:2]), torch.full((2, 3), 0.5 / 1.6))
    assert torch.allclose(g.means[64:67], g.means[10:13])
    state = g.optimizer.state[g.color_logits]
    assert torch.equal(state["exp_avg"][:64], exp_avg_before) and torch.all(state["exp_avg"][64:] == 0)
    assert torch.all(g.grad_accum == 0)


def test_pose_correction_moves_only_the_anchored_gaussians():
    g = _wall_map()
    before = g.means.detach().clone()
    with torch.no_grad():
        g.anchor[:10] = 3
    delta = _pose()
    assert g.transform_anchored(3, delta) == 10
    moved = transform_points(delta, before[:10].numpy().astype(np.float64))
    assert np.allclose(g.means[:10].detach().numpy(), moved, atol=1e-5)
    assert torch.equal(g.means[10:], before[10:])
    # identity quaternions take the delta's rotation (wxyz of a 0.3 rad turn about y)
    assert np.allclose(g.quats[0].detach().numpy(), [np.cos(0.15), 0, np.sin(0.15), 0], atol=1e-5)


def test_gaussians_floating_in_front_of_the_static_surface_are_pruned_as_ghosts():
    h, w = 24, 32
    K_img = np.array([[20.0, 0, 15.5], [0, 20.0, 11.5], [0, 0, 1]])
    static = np.zeros((h, w), bool)
    wall = np.full((h, w), 2.0, np.float32)
    g = _wall_map(z=2.0)                      # on the wall: kept
    ghost = _wall_map(z=1.0)                  # left 1 m in front of it by something that moved away: pruned
    with torch.no_grad():
        ghost.anchor[:] = 1
    from dy3dgs.mapping.gaussians import Seeds

    g.add(Seeds(means=ghost.means.detach().numpy(), radii=np.full(len(ghost), 0.05, np.float32),
                colors=np.full((len(ghost), 3), 0.5, np.float32), born_dynamic=np.zeros(len(ghost), bool), anchor=1))
    for _ in range(3):
        g.observe(K_img, np.eye(4), static, wall)
    counts = g.prune(min_opacity=0.0, max_scale_m=1e9, dynamic_ratio=0.6, min_dynamic_hits=2)
    assert counts["floater"] == 64 and len(g) == 64 and torch.all(g.anchor == 0)


def test_a_gaussian_on_a_depth_edge_is_not_a_floater():
    h, w = 24, 32
    K_img = np.array([[20.0, 0, 15.5], [0, 20.0, 11.5], [0, 0, 1]])
    depth = np.full((h, w), 4.0, np.float32)
    depth[:, :16] = 2.0                       # a box edge at column 16: near on the left, far on the right
    g = GaussianMap(LRS)
    from dy3dgs.mapping.gaussians import Seeds

    # centre projects onto column 16 (far side) but sits on the near surface's rim
    g.add(Seeds(means=np.array([[0.05, 0.0, 2.0]], np.float32), radii=np.full(1, 0.05, np.float32),
                colors=np.full((1, 3), 0.5, np.float32), born_dynamic=np.zeros(1, bool), anchor=0))
    for _ in range(3):
        g.observe(K_img, np.eye(4), np.zeros((h, w), bool), depth)
    assert int(g.seen_in_front[0]) == 0


def test_hidden_gaussians_are_pruned_after_a_streak_of_renders_below_the_contribution_floor():
    g = _wall_map()
    in_view = torch.ones(64, dtype=torch.bool)
    in_view[60:] = False  # out of view: neither tested nor reset
    weights = torch.full((64,), 5.0)
    weights[:10] = 0.1  # hidden behind others
    g.hidden_streak[60:] = 5
    g.record_contribution(weights, in_view, min_weight=1.0)
    assert g.prune(0.0, 1e9, 1.0, 10**6, hidden_streak=2)["hidden"] == 4  # only the untested 60..63 (streak 5)
    g.record_contribution(weights[:60], in_view[:60], min_weight=1.0)
    weights[5] = 3.0  # one of the hidden ones shows up once: its streak starts again
    g.record_contribution(weights[:60], in_view[:60], min_weight=1.0)
    counts = g.prune(0.0, 1e9, 1.0, 10**6, hidden_streak=3)
    assert counts["hidden"] == 9 and len(g) == 51
    assert g.prune(0.0, 1e9, 1.0, 10**6, hidden_streak=0)["hidden"] == 0  # 0: never pruned for being hidden



def test_carving_removes_what_floats_in_front_of_the_measured_wall_in_most_views_and_keeps_the_wall():
    """A person's pixel seeded at the person's depth (its mask missed it) floats in front of the wall in the other
    keyframes: carved. The wall's Gaussians, and one a single view sees in front (a depth outlier), stay."""
    from dy3dgs.mapping.gaussians import Seeds

    h, w = 24, 32
    K_img = np.array([[20.0, 0, 15.5], [0, 20.0, 11.5], [0, 0, 1]])
    static = np.zeros((h, w), bool)
    person, wall = np.full((h, w), 1.0, np.float32), np.full((h, w), 2.0, np.float32)
    g = _wall_map(z=2.0)

    def add(z: float) -> None:
        g.add(Seeds(means=np.array([[0.0, 0.0, z]], np.float32), radii=np.full(1, 0.05, np.float32),
                    colors=np.full((1, 3), 0.5, np.float32), born_dynamic=np.zeros(1, bool), anchor=1))

    add(1.0)                                  # the ghost
    walls = len(g)
    views = [(np.eye(4), static, person)] + [(np.eye(4), static, wall)] * 3
    assert g.carve(K_img, views, depth_tolerance=0.1, ratio=0.6, min_hits=2) == 1 and len(g) == walls - 1
    add(1.0)                                  # seen in front by one view of four: not enough to carve
    one = [(np.eye(4), static, person)] * 3 + [(np.eye(4), static, wall)]
    assert g.carve(K_img, one, depth_tolerance=0.1, ratio=0.6, min_hits=2) == 0
    dynamic = np.ones((h, w), bool)           # where the mask says dynamic, nothing is judged
    assert g.carve(K_img, [(np.eye(4), dynamic, wall)] * 3, depth_tolerance=0.1, ratio=0.6, min_hits=2) == 0
