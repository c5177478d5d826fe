"""Depth Anything V2 (Yang et al. 2024) through `transformers`, aligned per frame to the map's scale (S_n).

The relative models predict affine-invariant inverse depth (disparity). Each frame's prediction is mapped to
metres by a robust scale+shift fit (`map_aligned.MapAlignedDepth`, shared with `depth=learned`) against the system's own reconstruction
rendered at the frame's pose guess (`DepthContext.reference_depth()`); when no usable reference is available
(no map yet, too few pixels, a degenerate fit) the last frame's fit is reused, because consecutive frames see
nearly the same scene and the network's affine ambiguity drifts slowly. Before any fit exists the first frames
are brought to an arbitrary monocular gauge (median depth `bootstrap_median_depth_m`), which is what a
monocular system's first map is built from anyway; `bootstrap_median_depth_m: null` returns None instead.
Metric models (`depth_estimation_type: metric`) give metres already; they are aligned by scale alone, in depth.

Preprocessing as the model card's image processor: bicubic resize so the shorter side is `input_size` px,
each side rounded to a multiple of the ViT patch (14), RGB in [0, 1] normalised by the ImageNet mean and std.
`transformers` is imported only when a source is built (importing it takes seconds).
"""

from __future__ import annotations

import os
import socket
from pathlib import Path

import numpy as np

from dy3dgs.depth.map_aligned import MapAlignedDepth
from dy3dgs.errors import ConfigError
from dy3dgs.flow.torch_device import torch_device
from dy3dgs.registry import register

IMAGENET_MEAN = np.array([0.485, 0.456, 0.406], dtype=np.float32)
IMAGENET_STD = np.array([0.229, 0.224, 0.225], dtype=np.float32)
HUB = ("huggingface.co", 443)


def hub_reachable(timeout_s: float = 1.5) -> bool:
    """Whether the model hub answers at all (a quick TCP connect); False under HF_HUB_OFFLINE/TRANSFORMERS_OFFLINE."""
    if os.environ.get("HF_HUB_OFFLINE", "0") not in ("", "0") or os.environ.get("TRANSFORMERS_OFFLINE", "0") not in (
            "", "0"):
        return False
    try:
        with socket.create_connection(HUB, timeout=timeout_s):
            return True
    except OSError:
        return False


def load_depth_model(model: str):
    """A `transformers` depth-estimation model from a local folder or a hub id (cache only when offline)."""
    try:
        from transformers import AutoModelForDepthEstimation
    except ImportError:
        raise ConfigError("depth=depth_anything_v2 needs transformers: pip install 'dy3dgs[depth]' "
                          "(or pip install transformers)") from None
    local = Path(model).expanduser()
    local_only = local.is_dir() or not hub_reachable()
    source = str(local) if local.is_dir() else model
    try:
        return AutoModelForDepthEstimation.from_pretrained(source, local_files_only=local_only).eval()
    except (OSError, ValueError) as exc:
        where = "the folder has no loadable model" if local.is_dir() else (
            "not in the Hugging Face cache and the hub is unreachable" if local_only else "the hub refused it")
        raise ConfigError(f"depth.model={model!r} cannot be loaded ({where}): download it where there is network "
                          f"(`huggingface-cli download {model}`) or set depth.model=<local folder> "
                          f"[{type(exc).__name__}]") from None


def network_input_size(height: int, width: int, shorter_side: int, multiple: int) -> tuple[int, int]:
    """(height, width) of the network input: shorter side ~ `shorter_side`, both multiples of `multiple`."""
    scale = shorter_side / min(height, width)
    return tuple(max(multiple, int(round(s * scale / multiple)) * multiple) for s in (height, width))


@register("depth", "depth_anything_v2")
class DepthAnythingV2(MapAlignedDepth):
    """Depth Anything V2 (transformers), relative disparity aligned per frame to the map's depth.

    model: local folder or hub id (e.g. depth-anything/Depth-Anything-V2-Small-hf); loaded offline when the hub
        is unreachable or HF_HUB_OFFLINE=1;
    input_size: shorter side of the network input in px (518 as trained; smaller is faster, coarser);
    device: torch device (cpu, cuda);
    fit_shift: fit scale and shift of the disparity (True) or scale only;
    max_depth_m: aligned depths beyond this are set to 0 (unknown);
    min_reference_pixels: fewest map pixels for a new fit; below it the last fit is kept;
    bootstrap_median_depth_m: median depth given to frames before the first fit (monocular gauge), null = None.
    """

    requires_sensor = False

    def __init__(self, model: str = "depth-anything/Depth-Anything-V2-Small-hf", input_size: int = 518,
                 device: str = "cpu", fit_shift: bool = True, max_depth_m: float = 50.0,
                 min_reference_pixels: int = 500, bootstrap_median_depth_m: float | None = 1.0) -> None:
        if input_size < 14:
            raise ConfigError(f"depth.input_size={input_size} is below one ViT patch (14 px)")
        self.device = torch_device(device)
        self.net = load_depth_model(model).to(self.device)
        config = self.net.config
        self.patch = int(getattr(config, "patch_size", 14))
        metric = getattr(config, "depth_estimation_type", "relative") == "metric"
        super().__init__(fit_shift, max_depth_m, min_reference_pixels, bootstrap_median_depth_m, metric)
        self.input_size = input_size

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        """HxWx3 uint8 -> HxW float32 raw network output at the frame's resolution (disparity-like, relative,
        or metres for metric models)."""
        import cv2
        import torch

        h, w = rgb.shape[:2]
        in_h, in_w = network_input_size(h, w, self.input_size, self.patch)
        image = cv2.resize(rgb, (in_w, in_h), interpolation=cv2.INTER_CUBIC).astype(np.float32) / 255.0
        image = (image - IMAGENET_MEAN) / IMAGENET_STD
        pixels = torch.from_numpy(np.ascontiguousarray(image.transpose(2, 0, 1))).unsqueeze(0).to(self.device)
        with torch.no_grad():
            out = self.net(pixel_values=pixels).predicted_depth
        out = out.reshape(out.shape[-2], out.shape[-1]).float().cpu().numpy()
        return cv2.resize(out, (w, h), interpolation=cv2.INTER_LINEAR)
