"""Depth-network inference per frame at the tracker's processing resolution (320x240), on 2 CPU threads.

Run: python -m pytest -q benchmarks/bench_depth.py --benchmark-enable -s
The frame is the real TUM walking frame from tests/data (or ../shared) resized to 320x240, else a textured
synthetic one. The network is the committed checkpoint (dy3dgs/depth/network/weights/depth_net.pt) when present,
else a randomly initialised one of the same shape (inference cost does not depend on the weights' values).
The target is at most 15 ms per frame (issue 12); absolute times on the shared machines are hints. Both 1 and 2
torch threads are measured: on a machine loaded by other jobs two threads can be many times slower than one.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from dy3dgs.depth.learned import PACKAGED_WEIGHTS, DepthNetPredictor
from dy3dgs.depth.network.model import DepthNet
from dy3dgs.depth.network.train import save_checkpoint

REPO = Path(__file__).resolve().parents[1]
SIZE = (320, 240)
FRAME_NAME = "tum_fr3_walking/rgb/1341846313.592026.png"


def frame() -> np.ndarray:
    for root in (REPO / "tests" / "data", REPO.parent / "shared" / "data" / "real"):
        path = root / FRAME_NAME
        if path.is_file():
            return cv2.resize(cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB), SIZE, interpolation=cv2.INTER_AREA)
    rng = np.random.default_rng(0)
    return rng.integers(0, 256, (SIZE[1], SIZE[0], 3), dtype=np.uint8)


@pytest.fixture(scope="module")
def weights(tmp_path_factory) -> Path:
    if PACKAGED_WEIGHTS.is_file():
        return PACKAGED_WEIGHTS
    path = tmp_path_factory.mktemp("depth") / "random.pt"
    save_checkpoint(DepthNet(), path, {})
    return path


@pytest.mark.parametrize("threads", [1, 2])
def test_depth_network_per_frame(benchmark, weights, threads):
    """One frame through `DepthNetPredictor` (area resize to the network's size, forward, bilinear upsample)."""
    before = torch.get_num_threads()
    predictor = DepthNetPredictor(weights, threads=threads)
    image = frame()
    try:
        predictor(image)  # warm-up: oneDNN picks its kernels on the first call
        out = benchmark(predictor, image)
    finally:
        torch.set_num_threads(before)
    assert out.shape == image.shape[:2]
