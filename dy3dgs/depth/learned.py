"""The compact depth network trained here (`depth=learned`), aligned per frame to the map's scale (S_n).

It stands in for Depth Anything V2 where that model's weights are absent, behind the same interface and the same
scale handling (`map_aligned.MapAlignedDepth`): the network (`dy3dgs/depth/network/`, trained on our generator's
frames by `dy3dgs train depth`) predicts relative disparity from the RGB frame alone, and each frame's prediction
is fitted robustly to the system's own sparse map points at the frame's pose guess. Ground truth never enters:
the network sees only RGB and the scale comes from the map.

Inference cost is what keeps it small: the frame is area-resized to the network's internal resolution (128x96 by
default, stored in the checkpoint), run once under `torch.inference_mode` in channels-last memory layout, and the
disparity upsampled bilinearly to the frame's resolution (`benchmarks/bench_depth.py` measures it).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from dy3dgs.depth.map_aligned import MapAlignedDepth
from dy3dgs.errors import ConfigError
from dy3dgs.registry import register

PACKAGED_WEIGHTS = Path(__file__).resolve().parent / "network" / "weights" / "depth_net.pt"


class DepthNetPredictor:
    """A trained `DepthNet` checkpoint as an image -> disparity function.

    weights: path of a checkpoint written by `dy3dgs.depth.network.train.save_checkpoint`; threads: torch intra-op
    threads for inference (None leaves torch's setting alone)."""

    def __init__(self, weights: str | Path, threads: int | None = None) -> None:
        import torch

        from dy3dgs.depth.network.train import load_checkpoint

        path = Path(weights).expanduser()
        if not path.is_file():
            raise ConfigError(f"depth.weights={str(weights)!r} does not exist; train it with `dy3dgs train depth` "
                              f"or point depth.weights at a checkpoint")
        if threads is not None:
            torch.set_num_threads(threads)
        net, self.meta = load_checkpoint(path)
        # channels-last is the layout oneDNN's CPU convolutions are fastest in
        self.net = net.to(memory_format=torch.channels_last)
        self.size = (net.config.input_width, net.config.input_height)

    def __call__(self, rgb: np.ndarray) -> np.ndarray:
        """HxWx3 uint8 -> HxW float32 relative disparity (positive, larger = nearer) at the image's resolution."""
        import torch

        h, w = rgb.shape[:2]
        small = cv2.resize(rgb, self.size, interpolation=cv2.INTER_AREA) if (w, h) != self.size else rgb
        x = torch.from_numpy(np.ascontiguousarray(small)).permute(2, 0, 1)[None].float().div_(255.0)
        with torch.inference_mode():
            out = self.net(x.contiguous(memory_format=torch.channels_last))[0, 0].numpy()
        return cv2.resize(out, (w, h), interpolation=cv2.INTER_LINEAR) if (w, h) != self.size else out


@register("depth", "learned")
class LearnedDepth(MapAlignedDepth):
    """The depth network trained on our generator (dy3dgs/depth/network/), relative disparity aligned per frame
    to the map's sparse points.

    weights: checkpoint path (default: the committed one, dy3dgs/depth/network/weights/depth_net.pt);
    threads: torch threads for inference (null: leave torch's setting);
    fit_shift: fit scale and shift of the disparity (True) or scale only;
    max_depth_m: aligned depths beyond this become 0 (unknown);
    min_reference_pixels: fewest map pixels for a fresh fit; below it the last fit is reused;
    bootstrap_median_depth_m: median depth of frames before the first fit (monocular gauge), null = None.
    """

    def __init__(self, weights: str | None = None, threads: int | None = None, fit_shift: bool = True,
                 max_depth_m: float = 50.0, min_reference_pixels: int = 500,
                 bootstrap_median_depth_m: float | None = 1.0) -> None:
        super().__init__(fit_shift, max_depth_m, min_reference_pixels, bootstrap_median_depth_m, metric=False)
        self.predictor = DepthNetPredictor(weights or PACKAGED_WEIGHTS, threads)

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        return self.predictor(rgb)
