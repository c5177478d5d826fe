"""The compiled cpu rasterizer against the torch oracle: forward, gradients, edge cases, threads, fallback."""

from __future__ import annotations

import os
import time
import warnings

import pytest
import torch

from dy3dgs.mapping.render import cpu_renderer
from dy3dgs.mapping.render.base import bin_gaussians, project_gaussians
from dy3dgs.mapping.render.cpu_renderer import CpuRenderer
from dy3dgs.mapping.render.scenes import GaussianScene, random_scene
from dy3dgs.mapping.render.torch_renderer import TorchRenderer
from dy3dgs.registry import build


@pytest.fixture(scope="module")
def compiled():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if cpu_renderer.load_kernel() is None:
            pytest.skip("the C++ rasterizer could not be built here (no compiler?); the fallback test covers this")
    return CpuRenderer()


def forward_backward(renderer, scene: GaussianScene, seed: int = 0, **kwargs):
    """Render, take a random linear loss of every output and return (image, alphas, {name: grad})."""
    scene = scene.to(scene.means.dtype).requires_grad_()
    image, alphas, meta = renderer.rasterize(*scene.args(), **kwargs)
    g = torch.Generator().manual_seed(seed)
    loss = (image * torch.randn(image.shape, generator=g, dtype=image.dtype)).sum()
    loss = loss + (alphas * torch.randn(alphas.shape, generator=g, dtype=alphas.dtype)).sum()
    loss.backward()
    return image.detach(), alphas.detach(), {k: v.grad for k, v in scene.parameters().items()}, meta


def assert_relative(actual: torch.Tensor, expected: torch.Tensor, tolerance: float, name: str = ""):
    """|actual - expected| <= tolerance * max|expected|, element-wise (a relative error at the tensor's scale)."""
    scale = expected.abs().max().clamp(min=1e-12)
    worst = ((actual - expected).abs().max() / scale).item()
    assert worst <= tolerance, f"{name}: relative error {worst:.2e} > {tolerance:.0e}"


def test_full_pipeline_agrees_with_torch_in_float64(compiled):
    scene = random_scene(200, 48, 40, cameras=2, seed=11, dtype=torch.float64)
    background = torch.rand(2, 3, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    ours = forward_backward(compiled, scene, backgrounds=background)
    oracle = forward_backward(TorchRenderer(), scene, backgrounds=background)
    assert torch.equal(ours[3]["gaussian_ids"], oracle[3]["gaussian_ids"])
    assert torch.equal(ours[3]["radii"], oracle[3]["radii"])
    torch.testing.assert_close(ours[0], oracle[0], atol=1e-10, rtol=0)
    torch.testing.assert_close(ours[1], oracle[1], atol=1e-10, rtol=0)
    for name in ours[2]:
        assert_relative(ours[2][name], oracle[2][name], 1e-9, name)


@pytest.mark.parametrize("tile_size", [8, 12, 32])
def test_other_tile_sizes_agree_with_torch_in_float64(tile_size):
    """The kernel blends a tile in cells of 8 pixels of a row: tiles of one cell per row, of a part-filled second
    cell (12 px), and of four cells (32, the largest) give the torch oracle's images and gradients too."""
    if cpu_renderer.load_kernel() is None:
        pytest.skip("the C++ rasterizer could not be built here")
    scene = random_scene(300, 53, 41, cameras=2, seed=21, dtype=torch.float64)
    ours_renderer, oracle_renderer = CpuRenderer(), TorchRenderer()
    ours_renderer.tile_size = oracle_renderer.tile_size = tile_size
    ours = forward_backward(ours_renderer, scene)
    oracle = forward_backward(oracle_renderer, scene)
    assert ours[3]["tile_size"] == tile_size
    torch.testing.assert_close(ours[0], oracle[0], atol=1e-10, rtol=0)
    torch.testing.assert_close(ours[1], oracle[1], atol=1e-10, rtol=0)
    for name in ours[2]:
        assert_relative(ours[2][name], oracle[2][name], 1e-9, name)


def test_blending_agrees_with_torch_in_float32(compiled):
    """Same projection and tile lists for both: forward to 1e-5, gradients to 1e-4 relative."""
    width, height = 128, 96
    scene = random_scene(1500, width, height, cameras=2, seed=12)
    proj = project_gaussians(scene.means, scene.quats, scene.scales, scene.viewmats, scene.Ks, width, height)
    bins = bin_gaussians(proj, width, height)
    C, N = proj.radii.shape
    features = torch.cat([scene.colors.expand(C, N, 3), proj.depths[..., None]], -1).reshape(C * N, 4)
    background = torch.rand(C, 4, generator=torch.Generator().manual_seed(2))
    leaves = [t.detach().clone() for t in (proj.means2d.reshape(C * N, 2), proj.conics.reshape(C * N, 3),
                                            scene.opacities.repeat(C), features)]
    results = []
    for renderer in (compiled, TorchRenderer()):
        inputs = [t.clone().requires_grad_() for t in leaves]
        image, alphas = renderer.composite(*inputs, background, bins, C, width, height)
        g = torch.Generator().manual_seed(3)
        ((image * torch.randn(image.shape, generator=g)).sum()
         + (alphas * torch.randn(alphas.shape, generator=g)).sum()).backward()
        results.append((image.detach(), alphas.detach(), [t.grad for t in inputs]))
    (image, alphas, grads), (image_ref, alphas_ref, grads_ref) = results
    torch.testing.assert_close(image, image_ref, atol=1e-5, rtol=0)
    torch.testing.assert_close(alphas, alphas_ref, atol=1e-5, rtol=0)
    for name, grad, grad_ref in zip(("means2d", "conics", "opacities", "features"), grads, grads_ref):
        assert_relative(grad, grad_ref, 1e-4, name)


def test_full_pipeline_agrees_with_torch_in_float32(compiled):
    scene = random_scene(500, 96, 64, seed=13)
    ours = forward_backward(compiled, scene)
    oracle = forward_backward(TorchRenderer(), scene)
    torch.testing.assert_close(ours[0], oracle[0], atol=1e-5, rtol=0)
    torch.testing.assert_close(ours[1], oracle[1], atol=1e-5, rtol=0)
    for name in ours[2]:
        assert_relative(ours[2][name], oracle[2][name], 1e-4, name)


def test_projection_and_its_gradients_agree_with_autograd(compiled):
    scene = random_scene(300, 64, 48, cameras=2, seed=14, dtype=torch.float64)
    # some far outside the field of view, where the Jacobian's clamp is active
    scene.means[:40, 0] += 30.0 * scene.means[:40, 2]
    scene.means[40:60, 1] -= 20.0 * scene.means[40:60, 2]
    scene.means[60:70, 2] = -1.0  # and a few behind the camera
    outputs = []
    for renderer in (compiled, TorchRenderer()):
        params = [t.clone().requires_grad_() for t in (scene.means, scene.quats, scene.scales)]
        proj = renderer.project(*params, scene.viewmats, scene.Ks, 64, 48, 0.01, 1e10)
        g = torch.Generator().manual_seed(4)
        valid = (proj.radii > 0)[..., None]
        loss = sum((torch.randn(t.shape, generator=g, dtype=t.dtype) * t * valid).sum() for t in (proj.means2d, proj.conics))
        loss = loss + (torch.randn(proj.depths.shape, generator=g, dtype=torch.float64) * proj.depths).sum()
        loss.backward()
        outputs.append((proj, [t.grad for t in params]))
    (proj, grads), (proj_ref, grads_ref) = outputs
    assert torch.equal(proj.radii, proj_ref.radii)
    valid = proj_ref.radii > 0
    assert valid.sum() > 100 and (~valid).sum() >= 60
    for name in ("means2d", "conics"):
        assert_relative(getattr(proj, name)[valid], getattr(proj_ref, name)[valid], 1e-12, name)
    assert_relative(proj.depths, proj_ref.depths, 1e-12, "depths")
    for name, grad, grad_ref in zip(("means", "quats", "scales"), grads, grads_ref):
        assert_relative(grad, grad_ref, 1e-9, name)


@pytest.mark.parametrize("case", ["no_gaussians", "behind_camera", "huge", "one_corner_tile", "odd_size"])
def test_edge_cases_match_torch(compiled, case):
    width, height = (37, 23) if case == "odd_size" else (48, 32)
    scene = random_scene(0 if case == "no_gaussians" else 60, width, height, seed=15)
    if case == "behind_camera":
        scene.means[:, 2] *= -1
    if case == "huge":
        scene.scales[:5] = 1000.0
    if case == "one_corner_tile":
        scene.means[:, 0] = scene.means[:, 2] * (5.0 - 24.0) / (0.8 * 48)
        scene.means[:, 1] = scene.means[:, 2] * (5.0 - 16.0) / (0.8 * 48)
        scene.scales /= 4
    background = torch.tensor([[0.5, 0.25, 0.125]])
    ours = forward_backward(compiled, scene, backgrounds=background)
    oracle = forward_backward(TorchRenderer(), scene, backgrounds=background)
    torch.testing.assert_close(ours[0], oracle[0], atol=1e-5, rtol=0)
    torch.testing.assert_close(ours[1], oracle[1], atol=1e-5, rtol=0)
    for name in ours[2]:
        assert torch.isfinite(ours[2][name]).all(), name
        if oracle[2][name].numel() and oracle[2][name].abs().max() > 0:
            assert_relative(ours[2][name], oracle[2][name], 1e-4, name)
        else:
            assert not ours[2][name].any(), name


def test_results_do_not_depend_on_the_thread_count(compiled):
    scene = random_scene(2000, 128, 96, seed=16)
    one = forward_backward(CpuRenderer(threads=1), scene)
    two = forward_backward(CpuRenderer(threads=2), scene)
    assert torch.equal(one[0], two[0]) and torch.equal(one[1], two[1])
    for name in one[2]:
        assert torch.equal(one[2][name], two[2][name]), name


def test_a_few_adam_steps_fit_a_target_image(compiled):
    target_scene = random_scene(200, 48, 32, seed=17)
    target, _, _ = compiled.rasterize(*target_scene.args(), render_mode="RGB")
    scene = random_scene(200, 48, 32, seed=18).requires_grad_()
    optimizer = torch.optim.Adam(scene.parameters().values(), lr=0.01)
    losses = []
    for _ in range(15):
        image, _, _ = compiled.rasterize(*scene.args(), render_mode="RGB")
        loss = (image - target).abs().mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < 0.8 * losses[0]


def test_falls_back_to_torch_with_one_warning_without_a_compiler(monkeypatch, tmp_path):
    monkeypatch.setenv("CXX", str(tmp_path / "no-such-compiler"))
    monkeypatch.setenv("TORCH_EXTENSIONS_DIR", str(tmp_path / "build"))
    cpu_renderer.forget_kernel()
    try:
        renderer = build("renderer", {"name": "cpu"})
        scene = random_scene(100, 32, 32, seed=19)
        with pytest.warns(RuntimeWarning, match="could not build the C.. rasterizer") as caught:
            image, alphas, _ = renderer.rasterize(*scene.args())
            renderer.rasterize(*scene.args())
        assert len([w for w in caught if issubclass(w.category, RuntimeWarning)]) == 1
        assert "\n" not in str(caught[0].message)
        assert not renderer.compiled
        reference, reference_alphas, _ = TorchRenderer().rasterize(*scene.args())
        torch.testing.assert_close(image, reference)
        torch.testing.assert_close(alphas, reference_alphas)
    finally:
        cpu_renderer.forget_kernel()


def test_build_cache_location_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("TORCH_EXTENSIONS_DIR", str(tmp_path))
    assert cpu_renderer.build_directory() == tmp_path / cpu_renderer.EXTENSION_NAME
    monkeypatch.delenv("TORCH_EXTENSIONS_DIR")
    assert cpu_renderer.build_directory().parts[-3:] == ("dy3dgs", "torch_extensions", cpu_renderer.EXTENSION_NAME)


def test_a_lock_left_by_a_killed_build_is_cleared_but_a_fresh_one_is_kept(tmp_path):
    lock = tmp_path / "lock"
    lock.touch()
    assert not cpu_renderer.clear_stale_lock(tmp_path) and lock.exists()
    old = time.time() - 2 * cpu_renderer.STALE_LOCK_S
    os.utime(lock, (old, old))
    assert cpu_renderer.clear_stale_lock(tmp_path) and not lock.exists()
    assert not cpu_renderer.clear_stale_lock(tmp_path)


@pytest.mark.parametrize("mode", ["RGB", "D", "ED", "RGB+ED"])
def test_every_render_mode_and_per_camera_colours_match_torch(compiled, mode):
    scene = random_scene(150, 40, 28, cameras=2, seed=21)
    scene.colors = torch.rand(2, 150, 3, generator=torch.Generator().manual_seed(5))  # (C,N,3) colours
    background = torch.full((2, 1 if mode in ("D", "ED") else 3), 0.25)
    ours = forward_backward(compiled, scene, render_mode=mode, backgrounds=background)
    oracle = forward_backward(TorchRenderer(), scene, render_mode=mode, backgrounds=background)
    assert ours[0].shape == oracle[0].shape
    torch.testing.assert_close(ours[0], oracle[0], atol=1e-4 if "ED" in mode else 1e-5, rtol=1e-5)
    for name in ours[2]:
        if name == "colors" and mode in ("D", "ED"):
            assert ours[2][name] is None and oracle[2][name] is None
            continue
        assert_relative(ours[2][name], oracle[2][name], 1e-4, name)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_tile_lists_equal_the_torch_binning_with_depth_ties(compiled, dtype):
    """The compiled binning (a radix sort on float32 depths, a comparison sort otherwise) gives bin_gaussians' lists
    exactly, ties in depth kept in index order: here half the Gaussians share a handful of depths."""
    scene = random_scene(3000, 160, 120, cameras=2, pixel_size=(0.5, 4.0), seed=3).to(dtype)
    proj = project_gaussians(scene.means, scene.quats, scene.scales, scene.viewmats, scene.Ks, 160, 120, 0.01, 1e10,
                             0.3)
    depths = proj.depths.detach().clone()
    depths[:, ::2] = depths[:, ::2].round(decimals=0)  # metres: a few shared values
    proj.depths = depths
    ours = compiled.bin(proj, 160, 120)
    oracle = bin_gaussians(proj, 160, 120)
    assert ours.intersections > 1000
    assert torch.equal(ours.tile_offsets, oracle.tile_offsets)
    assert torch.equal(ours.gaussian_ids, oracle.gaussian_ids)
