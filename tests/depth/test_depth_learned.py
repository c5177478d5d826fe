"""`depth=learned`: the compact network behind the DepthSource interface, on a tiny random checkpoint: prediction
at the frame's resolution, per-frame alignment to the map's points (S_n), the agreement it reports, the gauge
before any map, and building it from conf/depth/learned.yaml."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from dy3dgs.depth.base import DepthContext
from dy3dgs.depth.learned import LearnedDepth
from dy3dgs.depth.network.model import DepthNet, DepthNetConfig
from dy3dgs.depth.network.train import save_checkpoint
from dy3dgs.errors import ConfigError
from dy3dgs.registry import build
from dy3dgs.run_config import CONF
from dy3dgs.types import Frame, Intrinsics

H, W = 60, 80
K = Intrinsics(fx=70.0, fy=70.0, cx=39.5, cy=29.5, width=W, height=H)


@pytest.fixture(scope="module")
def tiny_weights(tmp_path_factory):
    torch.manual_seed(0)
    net = DepthNet(DepthNetConfig(widths=(4, 4, 8, 8, 8), input_width=64, input_height=64))
    path = tmp_path_factory.mktemp("learned") / "tiny.pt"
    save_checkpoint(net, path, {"train_seeds": []})
    return path


@pytest.fixture
def source(tiny_weights):
    return LearnedDepth(weights=str(tiny_weights), min_reference_pixels=200)


def frame(seed=0) -> Frame:
    rng = np.random.default_rng(seed)
    return Frame(index=0, timestamp=0.0, rgb=rng.integers(0, 256, (H, W, 3), dtype=np.uint8))


def test_prediction_is_positive_disparity_at_the_frame_resolution(source):
    raw = source.predict(frame().rgb)
    assert raw.shape == (H, W) and raw.dtype == np.float32 and (raw > 0).all()
    assert raw.std() > 0


def test_aligned_to_the_map_points_by_scale_and_shift_and_agreement_is_reported(source):
    f = frame()
    raw = source.predict(f.rgb)
    truth = 1.0 / (0.8 * raw + 0.05)
    reference = np.zeros_like(truth)
    reference[::3, ::3] = truth[::3, ::3]  # sparse, like splatted map points
    reference[:4, :4] = 0.1  # a few wrong map pixels: the robust fit ignores them
    depth = source(f, DepthContext(K, np.eye(4), lambda T, k: reference))
    assert np.allclose(depth, truth, rtol=1e-3)
    metrics = source.run_metrics()
    assert metrics["depth_fresh_fits"] == 1 and metrics["depth_frames"] == 1
    assert metrics["depth_map_median_rel_error"] < 1e-3 and 0.9 < metrics["depth_map_within_10pct"] < 1.0


def test_before_any_map_the_frame_gets_the_monocular_gauge(source):
    depth = source(frame(), DepthContext(K))
    assert np.median(depth[depth > 0]) == pytest.approx(1.0, rel=0.02)
    assert source.run_metrics()["depth_map_median_rel_error"] is None


def test_missing_weights_is_a_config_error_that_says_how_to_train(tmp_path):
    with pytest.raises(ConfigError, match="dy3dgs train depth"):
        LearnedDepth(weights=str(tmp_path / "absent.pt"))


def test_builds_from_its_config_file(tiny_weights):
    cfg = OmegaConf.load(CONF / "depth" / "learned.yaml")
    cfg.weights = str(tiny_weights)
    source = build("depth", cfg)
    assert isinstance(source, LearnedDepth) and not source.requires_sensor


def test_the_committed_network_beats_a_constant_depth_on_held_out_generator_views():
    """A regression test of the committed weights: on views of held-out generator seeds (rendered as the
    training views are, but from seeds the training never saw) the median-scaled AbsRel is well below the
    constant-depth baseline's."""
    from dy3dgs.depth.learned import PACKAGED_WEIGHTS, DepthNetPredictor
    from dy3dgs.depth.network.dataset import render_seed_views
    from dy3dgs.depth.network.losses import depth_metrics, median_scaled

    if not PACKAGED_WEIGHTS.is_file():
        pytest.skip("no committed weights (dy3dgs train depth writes them)")
    predictor = DepthNetPredictor(PACKAGED_WEIGHTS)
    rgb, depth = render_seed_views(103, 4, 128, 96)
    network, constant = [], []
    for image, truth in zip(rgb, depth):
        valid = truth > 0
        predicted = median_scaled(1.0 / predictor(image), truth, valid)
        network.append(depth_metrics(predicted, truth, valid)["abs_rel"])
        constant.append(depth_metrics(median_scaled(np.ones_like(truth), truth, valid), truth, valid)["abs_rel"])
    assert np.mean(network) < 0.5 * np.mean(constant)


def test_the_report_finds_the_real_tum_frames_that_have_depth():
    from dy3dgs.depth.network.report import tum_frames_with_depth

    frames = tum_frames_with_depth()
    if not frames:
        pytest.skip("the real TUM frames are in neither tests/data nor ../shared")
    assert len(frames) == 2
    for _, rgb, depth in frames:
        assert rgb.shape == (480, 640, 3) and depth.shape == (480, 640)
        assert 0.3 < np.median(depth[depth > 0]) < 6.0  # metres: the 5000-per-metre scale was applied
