"""Rasterizer forward + backward at 320x240 with 20k Gaussians: torch reference vs compiled cpu, side by side.

Run: python -m pytest -q benchmarks/bench_rasterizer.py --benchmark-enable -s
The scene is `random_scene(20000, 320, 240, pixel_size=(0.5, 3.0))`: Gaussians spread over 1-5 m with 0.5-3 px
footprints (1 sigma), about what seeding from keyframe depth gives; the loss is L1 to a fixed random target image
(RGB and depth). Both backends run in the same session under the same load; the speed ratio of their medians is
printed at the end. Absolute times on the shared 2-core machines are hints only.
"""

from __future__ import annotations

import warnings

import pytest
import torch

from dy3dgs.mapping.render.scenes import random_scene
from dy3dgs.registry import build

WIDTH, HEIGHT, GAUSSIANS = 320, 240, 20_000
ROUNDS = {"torch": 2, "cpu": 10}  # the torch reference takes seconds per step


def fwd_bwd_step(renderer, width: int = WIDTH, height: int = HEIGHT, gaussians: int = GAUSSIANS, cameras: int = 1,
                 scene=None):
    """The timed step: `renderer` forward (RGB+D) and backward of the L1 loss to a fixed random target image, on
    `scene` (a GaussianScene; None: `random_scene(gaussians, width, height, cameras, pixel_size=(0.5, 3.0),
    seed=0)`). -> the step, a callable that returns its rendered images (detached).
    results/mapping/make_rasterizer_isa.py times it too."""
    if scene is None:
        scene = random_scene(gaussians, width, height, cameras=cameras, pixel_size=(0.5, 3.0), seed=0)
    scene = scene.requires_grad_()
    cameras, height, width = scene.viewmats.shape[0], scene.height, scene.width
    target = torch.rand(cameras, height, width, 4, generator=torch.Generator().manual_seed(1))

    def step():
        image, alphas, _ = renderer.rasterize(*scene.args(), render_mode="RGB+D")
        ((image - target).abs().mean() + alphas.mean()).backward()
        for tensor in scene.parameters().values():
            tensor.grad = None
        return image.detach()

    return step


@pytest.fixture(scope="module")
def medians():
    found: dict[str, float] = {}
    yield found
    if {"torch", "cpu"} <= found.keys():
        print(f"\nrasterizer fwd+bwd {WIDTH}x{HEIGHT}, {GAUSSIANS} Gaussians, {torch.get_num_threads()} threads: "
              f"torch {found['torch'] * 1e3:.0f} ms, cpu {found['cpu'] * 1e3:.1f} ms, "
              f"cpu is {found['torch'] / found['cpu']:.1f}x faster")


@pytest.mark.benchmark(group="rasterizer")
@pytest.mark.parametrize("backend", ["torch", "cpu"])
def test_rasterizer_fwd_bwd(benchmark, backend, medians):
    renderer = build("renderer", backend)
    if backend == "cpu":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if not renderer.compiled:
                pytest.skip("the C++ rasterizer could not be built here; cpu would only time the torch fallback")
    step = fwd_bwd_step(renderer)
    if backend == "cpu":
        step()  # first call builds or loads the kernel
    benchmark.pedantic(step, rounds=ROUNDS[backend], iterations=1)
    if benchmark.stats is not None:
        medians[backend] = benchmark.stats.stats.median


@pytest.mark.benchmark(group="rasterizer_mapping")
@pytest.mark.parametrize("gaussians", [5_000, 20_000])
def test_rasterizer_mapping_step_cpu(benchmark, gaussians):
    """One mapper step at the default mapping settings: 2 views at 160x120, forward + backward, cpu only."""
    renderer = build("renderer", "cpu")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if not renderer.compiled:
            pytest.skip("the C++ rasterizer could not be built here")
    step = fwd_bwd_step(renderer, 160, 120, gaussians, cameras=2)
    step()
    benchmark.pedantic(step, rounds=10, iterations=1)
