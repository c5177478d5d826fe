"""`renderer=cpu`: the compiled C++/OpenMP tile rasterizer with hand-written forward and backward passes.

Projection and tile binning are the shared torch code of `base.py` (cheap, and autograd carries their gradients
to the 3D parameters); the per-pixel blending, where the time goes, is `csrc/rasterize.cpp`, wrapped in a
torch.autograd.Function. The kernel is compiled on first use with torch.utils.cpp_extension (ninja) into
$TORCH_EXTENSIONS_DIR or ~/.cache/dy3dgs/torch_extensions and reused afterwards; without a working compiler the
renderer says so in one warning line and blends with the torch reference instead.
"""

from __future__ import annotations

import os
import shutil
import sys
import threading
import time
import warnings
from pathlib import Path

import torch

from dy3dgs.mapping.render.base import (
    ALPHA_MAX,
    ALPHA_MIN,
    TRANSMITTANCE_MIN,
    Projection,
    Renderer,
    TileBins,
)
from dy3dgs.mapping.render.torch_renderer import TorchRenderer
from dy3dgs.registry import register

SOURCE = Path(__file__).resolve().parent / "csrc" / "rasterize.cpp"
# -O3 without -march=native (the build cache may be shared with other CPUs) and without -ffast-math (it changes
# exp/compare rounding enough to break agreement with the torch reference). -fno-trapping-math changes no result
# (floating-point exceptions never trap in torch's environment); it lets the blending loops' selects vectorise.
# -Wno-psabi: the float64 lane type (8 doubles) is passed between inlined functions of one file, whose ABI no
# caller outside sees; GCC's note that its calling convention differs without AVX-512 is noise here.
CFLAGS = ["-O3", "-fopenmp", "-fno-trapping-math", "-Wno-psabi"]


def isa_flags() -> tuple[str, list[str]]:
    """(extension-name suffix, compiler flags) for the vector instructions this CPU has, as torch detects them.

    On AVX2 CPUs the blending loops run 8 floats wide instead of SSE2's 4: about 3x faster forward + backward
    (benchmarks/bench_rasterizer.py's scene, results/mapping/rasterizer_isa.json), with bit-identical results because
    -ffp-contract=off keeps the compiler from fusing multiply-adds (FMA would round differently). The suffix puts
    the AVX2 build in its own cache folder, so a cache shared with an older CPU never loads it there.
    DY3DGS_RASTER_ISA=baseline forces the portable build."""
    if os.environ.get("DY3DGS_RASTER_ISA", "auto") == "baseline":
        return "", []
    if torch.backends.cpu.get_cpu_capability() in ("AVX2", "AVX512"):
        return "_avx2", ["-mavx2", "-mfma", "-ffp-contract=off"]
    return "", []


EXTENSION_NAME = "dy3dgs_rasterize" + isa_flags()[0]
MAX_CHANNELS = 4
# cpp_extension guards a build with a `lock` file and waits for it forever; one left by a build that was killed
# would hang every later run. No real build takes this long.
STALE_LOCK_S = 600.0

_lock = threading.Lock()
_state: dict[str, object] = {}


def build_directory() -> Path:
    """Where the compiled kernel is cached: $TORCH_EXTENSIONS_DIR, else ~/.cache/dy3dgs/torch_extensions."""
    root = os.environ.get("TORCH_EXTENSIONS_DIR") or Path.home() / ".cache" / "dy3dgs" / "torch_extensions"
    return Path(root) / EXTENSION_NAME


def clear_stale_lock(folder: Path, max_age_s: float = STALE_LOCK_S) -> bool:
    """Remove the build lock in `folder` if it is older than `max_age_s` (left by a killed build); True if removed."""
    lock = folder / "lock"
    try:
        if time.time() - lock.stat().st_mtime > max_age_s:
            lock.unlink()
            return True
    except FileNotFoundError:
        pass
    return False


def _ensure_ninja_on_path() -> None:
    """cpp_extension runs `ninja` from PATH; the pip wheel puts it beside the interpreter, which may not be."""
    if shutil.which("ninja"):
        return
    candidates = [Path(sys.executable).parent]
    try:
        import ninja

        candidates.insert(0, Path(ninja.BIN_DIR))
    except (ImportError, AttributeError):
        pass
    for folder in candidates:
        if (folder / "ninja").exists():
            os.environ["PATH"] = f"{folder}{os.pathsep}{os.environ.get('PATH', '')}"
            return


def load_kernel():
    """The compiled ops (torch.ops.dy3dgs), building them on first call; None (after one warning) when the
    build is impossible. Thread-safe; the outcome is remembered for the process."""
    with _lock:
        if "ops" in _state:
            return _state["ops"]
        ops = None
        try:
            compiler = os.environ.get("CXX", "c++")
            if shutil.which(compiler) is None:
                raise RuntimeError(f"no C++ compiler {compiler!r} on PATH")
            _ensure_ninja_on_path()
            from torch.utils import cpp_extension

            folder = build_directory()
            folder.mkdir(parents=True, exist_ok=True)
            clear_stale_lock(folder)
            cpp_extension.load(
                name=EXTENSION_NAME,
                sources=[str(SOURCE)],
                extra_cflags=CFLAGS + isa_flags()[1],
                extra_ldflags=["-fopenmp"],
                build_directory=str(folder),
                is_python_module=False,
                verbose=False,
            )
            ops = torch.ops.dy3dgs
        except Exception as error:  # any build/load failure means the same thing to the user: use torch
            reason = " ".join(str(error).split())[:200]
            warnings.warn(
                f"renderer=cpu: could not build the C++ rasterizer ({reason}); using the torch renderer "
                f"(slow). Install g++ and ninja, or set renderer=torch to silence this.",
                RuntimeWarning,
                stacklevel=3,
            )
        _state["ops"] = ops
        return ops


def forget_kernel() -> None:
    """Drop the remembered build outcome so the next call tries again (tests of the fallback use this)."""
    with _lock:
        _state.pop("ops", None)


class _Project(torch.autograd.Function):
    """EWA projection by the C++ kernel; gradients w.r.t. means, quats and scales (not the cameras)."""

    @staticmethod
    def forward(ctx, means, quats, scales, viewmats, Ks, settings):
        ops = load_kernel()
        inputs = [t.contiguous() for t in (means, quats, scales, viewmats.to(means.dtype), Ks.to(means.dtype))]
        means2d, conics, depths, radii = ops.project_forward(*inputs, *settings)
        ctx.ops = ops
        ctx.settings = settings
        ctx.save_for_backward(*inputs)
        ctx.mark_non_differentiable(radii)
        return means2d, conics, depths, radii

    @staticmethod
    def backward(ctx, v_means2d, v_conics, v_depths, _v_radii):
        means, quats, scales, viewmats, Ks = ctx.saved_tensors
        C, N = viewmats.shape[0], means.shape[0]
        zeros = [means.new_zeros(C, N, k) for k in (2, 3)] + [means.new_zeros(C, N)]
        grads = [(g if g is not None else z).contiguous() for g, z in zip((v_means2d, v_conics, v_depths), zeros)]
        *geometry, threads = ctx.settings
        v_means, v_quats, v_scales = ctx.ops.project_backward(
            means, quats, scales, viewmats, Ks, *geometry, *grads, threads
        )
        return v_means, v_quats, v_scales, None, None, None


class _Rasterize(torch.autograd.Function):
    """Blending of the tile lists by the C++ kernel; gradients w.r.t. means2d, conics, opacities, features."""

    @staticmethod
    def forward(ctx, means2d, conics, opacities, features, backgrounds, gaussian_ids, tile_offsets, shape, threads):
        ops = load_kernel()
        cameras, height, width, tile_size = shape
        inputs = [t.contiguous() for t in (means2d, conics, opacities, features)]
        # records and cells: the per-Gaussian ellipses and the tiles' per-row lists the forward pass built, which
        # the backward pass walks again instead of rebuilding them
        image, alphas, t_final, last, records, cells, cell_offsets = ops.rasterize_forward(
            *inputs, backgrounds, gaussian_ids, tile_offsets, cameras, height, width, tile_size,
            ALPHA_MAX, ALPHA_MIN, TRANSMITTANCE_MIN, threads,
        )
        ctx.ops = ops
        ctx.shape = shape
        ctx.threads = threads
        ctx.has_background = backgrounds is not None
        ctx.mark_non_differentiable(records, cells, cell_offsets)
        saved = [*inputs, gaussian_ids, tile_offsets, t_final, last, records, cells, cell_offsets]
        ctx.save_for_backward(*saved, *([backgrounds] if backgrounds is not None else []))
        return image, alphas

    @staticmethod
    def backward(ctx, grad_image, grad_alphas):
        (means2d, conics, opacities, features, gaussian_ids, tile_offsets, t_final, last, records, cells, cell_offsets,
         *rest) = ctx.saved_tensors
        backgrounds = rest[0] if ctx.has_background else None
        cameras, height, width, tile_size = ctx.shape
        if grad_image is None:
            grad_image = means2d.new_zeros(cameras, height, width, features.shape[-1])
        if grad_alphas is None:
            grad_alphas = means2d.new_zeros(cameras, height, width, 1)
        g_means, g_conics, g_opacities, g_features = ctx.ops.rasterize_backward(
            means2d, conics, opacities, features, backgrounds, gaussian_ids, tile_offsets, t_final, last, records,
            cells, cell_offsets, grad_image.contiguous(), grad_alphas.reshape(cameras, height, width).contiguous(),
            cameras, height, width, tile_size, ALPHA_MAX, ALPHA_MIN, TRANSMITTANCE_MIN, ctx.threads,
        )
        return g_means, g_conics, g_opacities, g_features, None, None, None, None, None


@register("renderer", "cpu")
class CpuRenderer(Renderer):
    """Compiled C++/OpenMP tile rasterizer with hand-written backward; falls back to torch without a compiler."""

    def __init__(self, eps2d: float = 0.3, threads: int | None = None):
        """eps2d: low-pass added to 2D covariances (px^2). threads: OpenMP threads for projection and blending;
        None = torch's intra-op thread count at call time."""
        self.eps2d = eps2d
        self.threads = threads
        self._fallback = TorchRenderer(eps2d=eps2d)

    @property
    def compiled(self) -> bool:
        """Whether the C++ kernel is in use (builds it if needed)."""
        return load_kernel() is not None

    def project(self, means, quats, scales, viewmats, Ks, width, height, near_plane, far_plane) -> Projection:
        # Camera gradients (pose refinement through the renderer) are only in the torch projection.
        compiled = means.dtype in (torch.float32, torch.float64) and not (viewmats.requires_grad or Ks.requires_grad)
        if not compiled or load_kernel() is None:
            return super().project(means, quats, scales, viewmats, Ks, width, height, near_plane, far_plane)
        threads = self.threads or torch.get_num_threads()
        settings = (width, height, float(near_plane), float(far_plane), float(self.eps2d), threads)
        means2d, conics, depths, radii = _Project.apply(means, quats, scales, viewmats, Ks, settings)
        return Projection(means2d=means2d, conics=conics, depths=depths, radii=radii)

    def bin(self, projection: Projection, width: int, height: int) -> TileBins:
        ops = load_kernel()
        if ops is None or projection.means2d.dtype not in (torch.float32, torch.float64):
            return super().bin(projection, width, height)
        C = projection.radii.shape[0]
        with torch.no_grad():
            ids, offsets = ops.rasterize_bin(
                projection.means2d.detach().reshape(-1, 2).contiguous(),
                projection.radii.reshape(-1).contiguous(),
                projection.depths.detach().reshape(-1).contiguous(),
                C, height, width, self.tile_size,
            )
        tiles_x, tiles_y = -(-width // self.tile_size), -(-height // self.tile_size)
        return TileBins(ids, offsets, tiles_x, tiles_y, self.tile_size)

    def composite(self, means2d, conics, opacities, features, backgrounds, bins: TileBins, cameras, width, height):
        dtypes_ok = means2d.dtype in (torch.float32, torch.float64) and means2d.device.type == "cpu"
        if not dtypes_ok or features.shape[-1] > MAX_CHANNELS or load_kernel() is None:
            return self._fallback.composite(means2d, conics, opacities, features, backgrounds, bins, cameras,
                                            width, height)
        dtype = means2d.dtype
        threads = self.threads or torch.get_num_threads()
        return _Rasterize.apply(
            means2d, conics.to(dtype), opacities.to(dtype), features.to(dtype), backgrounds,
            bins.gaussian_ids.contiguous(), bins.tile_offsets.contiguous(),
            (cameras, height, width, bins.tile_size), threads,
        )
