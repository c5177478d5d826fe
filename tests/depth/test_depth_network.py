"""The compact depth network (dy3dgs/depth/network/): model shapes, the MiDaS losses, checkpoints, the training
loop on a handful of frames, and the training views our generator renders. Tiny networks only: seconds."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dy3dgs.depth.network import dataset
from dy3dgs.depth.network.losses import (align_scale_shift, depth_metrics, gradient_matching_loss, median_scaled,
                                         normalise_disparity, relative_depth_loss)
from dy3dgs.depth.network.model import DepthNet, DepthNetConfig
from dy3dgs.depth.network.train import TrainConfig, load_checkpoint, save_checkpoint

TINY = DepthNetConfig(widths=(4, 4, 8, 8, 8), input_width=64, input_height=64)


def smooth_depth(b=2, h=32, w=32, seed=0) -> torch.Tensor:
    """B x H x W depths in metres: a slanted plane with a nearer square on it."""
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    out = []
    for _ in range(b):
        d = 2.0 + rng.uniform(0.5, 1.5) * u / w + rng.uniform(0.0, 1.0) * v / h
        d[h // 4: h // 2, w // 4: w // 2] = 1.0
        out.append(d)
    return torch.from_numpy(np.stack(out))


def test_network_gives_positive_disparity_at_the_input_size():
    net = DepthNet(TINY).eval()
    with torch.inference_mode():
        out = net(torch.rand(2, 3, 64, 96))
    assert out.shape == (2, 1, 64, 96) and (out > 0).all()


def test_loss_is_zero_for_any_scale_of_the_true_disparity_and_its_ssi_part_for_any_shift_too():
    depth = smooth_depth()
    truth = 1.0 / depth
    assert float(relative_depth_loss(3.0 * truth, depth)) < 1e-4
    # the scale-and-shift-invariant part alone ignores a shift; the scale-only part does not
    assert float(relative_depth_loss(3.0 * truth + 0.7, depth, scale_only_weight=0.0)) < 1e-4
    assert float(relative_depth_loss(3.0 * truth + 0.7, depth)) > 0.05
    assert float(relative_depth_loss(depth, depth)) > 0.05  # depth instead of disparity: wrong shape
    assert float(relative_depth_loss((3.0 * truth).flip(-1), depth)) > 0.05


def test_alignment_is_least_squares_over_valid_pixels_only():
    pred = torch.rand(1, 16, 16) + 0.1
    target = 2.5 * pred - 0.3
    valid = torch.ones(1, 16, 16, dtype=torch.bool)
    valid[:, :4] = False
    target = torch.where(valid, target, torch.full_like(target, 100.0))  # invalid pixels must not matter
    assert torch.allclose(align_scale_shift(pred, target, valid)[valid], target[valid], atol=1e-4)


def test_normalised_disparity_has_zero_median_and_unit_mean_deviation():
    d = 1.0 / smooth_depth(1)
    valid = torch.ones_like(d, dtype=torch.bool)
    n = normalise_disparity(d, valid)[0]
    assert float(n.median()) == pytest.approx(0.0, abs=1e-5)
    assert float((n - n.median()).abs().mean()) == pytest.approx(1.0, rel=1e-4)


def test_gradient_matching_sees_a_misplaced_edge_that_a_smooth_error_does_not():
    target = torch.zeros(1, 32, 32)
    target[:, :, 16:] = 1.0
    shifted = torch.zeros(1, 32, 32)
    shifted[:, :, 18:] = 1.0
    valid = torch.ones(1, 32, 32, dtype=torch.bool)
    ramp = target + torch.linspace(0, 0.1, 32)[None, None, :]
    assert float(gradient_matching_loss(shifted, target, valid)) > 5 * float(gradient_matching_loss(ramp, target, valid))


def test_median_scaled_metrics_and_the_constant_baseline():
    truth = np.array([[1.0, 2.0], [4.0, 1.0]])
    valid = truth > 0
    assert depth_metrics(median_scaled(3.0 * truth, truth, valid), truth, valid) == {"abs_rel": pytest.approx(0.0),
                                                                                      "delta_1.25": 1.0}
    constant = median_scaled(np.ones_like(truth), truth, valid)  # = the median depth everywhere (1.5)
    m = depth_metrics(constant, truth, valid)
    assert m["abs_rel"] == pytest.approx(np.mean([0.5, 0.25, 0.625, 0.5])) and m["delta_1.25"] == 0.0


def test_checkpoint_roundtrip_gives_the_same_prediction(tmp_path):
    torch.manual_seed(0)
    net = DepthNet(TINY).eval()
    save_checkpoint(net, tmp_path / "w.pt", {"train_seeds": [1000]})
    loaded, meta = load_checkpoint(tmp_path / "w.pt")
    x = torch.rand(1, 3, 64, 64)
    with torch.inference_mode():
        assert torch.allclose(net(x), loaded(x))
    assert meta["train_seeds"] == [1000] and loaded.config == TINY


def test_training_on_a_few_frames_lowers_the_loss(tmp_path, monkeypatch):
    """The loop of train.train on 8 generated-like frames (no rendering): the final training loss is below the
    first epoch's, and the weights and history are written."""
    from dy3dgs.depth.network import train as train_module

    rng = np.random.default_rng(0)
    depth = smooth_depth(8, 64, 64).numpy()
    shade = (255 * np.clip(1.2 / depth, 0, 1)).astype(np.uint8)  # nearer = brighter: learnable from the image
    rgb = np.repeat(shade[..., None], 3, axis=-1) + rng.integers(0, 10, (8, 64, 64, 3)).astype(np.uint8)
    data = {"rgb": rgb, "depth": depth}
    monkeypatch.setattr(train_module, "training_set", lambda cfg, progress=True: data)
    monkeypatch.setattr(train_module, "validation_set", lambda cfg: data)
    cfg = TrainConfig(widths=TINY.widths, width=64, height=64, epochs=6, batch_size=4, lr=1e-2,
                      out_dir=str(tmp_path), train_seeds=[1000], val_seeds=[100])
    threads = torch.get_num_threads()
    try:
        history = train_module.train(cfg, command="test", progress=False)
    finally:
        torch.set_num_threads(threads)
    losses = [e["train_loss"] for e in history["epochs"]]
    assert losses[-1] < losses[0]
    assert (tmp_path / "depth_net.pt").is_file() and (tmp_path / "history.json").is_file()


def test_training_and_validation_seeds_must_be_disjoint_and_avoid_the_reported_seeds():
    with pytest.raises(ValueError, match="overlap"):
        TrainConfig(train_seeds=[100, 1000], val_seeds=[100]).check()
    with pytest.raises(ValueError, match="tracker tables"):
        TrainConfig(train_seeds=[0, 1000], val_seeds=[100]).check()
    with pytest.raises(ValueError, match="reserved"):
        dataset.render_seed_views(10, 1, 32, 24)


def test_training_views_are_deterministic_and_have_exact_positive_depth():
    rgb, depth = dataset.render_seed_views(1003, 2, 64, 48)
    assert rgb.shape == (2, 48, 64, 3) and rgb.dtype == np.uint8 and depth.shape == (2, 48, 64)
    assert np.isfinite(depth).all() and (depth > 0).all()
    assert np.median(depth) >= dataset.MIN_MEDIAN_DEPTH_M
    again, _ = dataset.render_seed_views(1003, 2, 64, 48)
    assert np.array_equal(rgb, again)
    assert dataset.scene_variant(1003) == dataset.scene_variant(1003)
    assert len({dataset.scene_variant(s)[0] for s in range(1000, 1040)}) >= 4  # the presets all appear
