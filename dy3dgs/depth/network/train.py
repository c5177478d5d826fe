"""Train the compact depth network (`dy3dgs train depth`): reproducible from a seed, on 2 CPU cores.

1. The training set: `views_per_seed` views of each training generator seed (`dataset.render_training_views`),
   the validation set: frames of the presets' sequences for the validation seeds (`render_validation_views`);
   both cached under `cache_dir` (rendered once, a few minutes).
2. AdamW with a one-cycle learning rate over `epochs` passes, batches of `batch_size`, random horizontal flips
   and brightness/contrast jitter; the loss is `losses.relative_depth_loss` (scale-and-shift invariant +
   gradient matching + scale-only invariant).
3. After every epoch: the validation loss and AbsRel / delta < 1.25 after median scaling.
4. The weights (`weights.pt`: config, state_dict, the seeds, the command) and the history (`history.json`)
   are written to `out_dir`.

The run is a function of `TrainConfig` alone: torch, the shuffling and the augmentation draw from `seed`, and
the thread count is fixed (`threads`), since a different count may change the float summation order.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from dy3dgs.depth.network import dataset
from dy3dgs.depth.network.losses import depth_metrics, median_scaled, relative_depth_loss
from dy3dgs.depth.network.model import DepthNet, DepthNetConfig

DEFAULT_WEIGHTS = Path(__file__).resolve().parent / "weights" / "depth_net.pt"


@dataclass
class TrainConfig:
    """Everything a training run depends on.

    train_seeds / val_seeds: generator seeds (disjoint; never 0-2, 10, 11: `dataset.RESERVED_SEEDS`);
    views_per_seed: training views rendered per seed; val_frames_per_sequence: validation frames per preset
    sequence and seed; epochs, batch_size, lr (peak of the one-cycle schedule), weight_decay, grad_weight (the
    gradient-matching term's weight), scale_only_weight (the scale-only term's, `losses.scale_only_loss`); threads: torch threads; seed: torch / shuffling / augmentation seed."""

    train_seeds: list[int] = field(default_factory=lambda: list(range(1000, 1200)))
    val_seeds: list[int] = field(default_factory=lambda: list(range(100, 105)))
    views_per_seed: int = 16
    val_frames_per_sequence: int = 3
    widths: tuple[int, ...] = DepthNetConfig.widths
    width: int = DepthNetConfig.input_width
    height: int = DepthNetConfig.input_height
    epochs: int = 20
    batch_size: int = 32
    lr: float = 2e-3
    weight_decay: float = 1e-4
    grad_weight: float = 0.5
    scale_only_weight: float = 1.0
    threads: int = 1
    seed: int = 0
    cache_dir: str = "~/.cache/dy3dgs/depth_network"
    out_dir: str = str(DEFAULT_WEIGHTS.parent)

    def check(self) -> None:
        overlap = set(self.train_seeds) & set(self.val_seeds)
        if overlap:
            raise ValueError(f"training and validation seeds overlap: {sorted(overlap)}")
        reserved = set(self.train_seeds) & dataset.RESERVED_SEEDS
        if reserved:
            raise ValueError(f"training seeds {sorted(reserved)} are the tracker tables' seeds; choose others")


def training_set(cfg: TrainConfig, progress: bool = True) -> dict[str, np.ndarray]:
    params = {"kind": "train", "seeds": cfg.train_seeds, "views": cfg.views_per_seed, "w": cfg.width,
              "h": cfg.height, "version": 1}
    return dataset.load_or_render(Path(cfg.cache_dir).expanduser() / "train.npz", params,
                                  lambda: dataset.render_training_views(cfg.train_seeds, cfg.views_per_seed,
                                                                        cfg.width, cfg.height, progress))


def validation_set(cfg: TrainConfig) -> dict[str, np.ndarray]:
    params = {"kind": "val", "seeds": cfg.val_seeds, "frames": cfg.val_frames_per_sequence, "w": cfg.width,
              "h": cfg.height, "version": 1}
    return dataset.load_or_render(Path(cfg.cache_dir).expanduser() / "val.npz", params,
                                  lambda: dataset.render_validation_views(cfg.val_seeds, cfg.val_frames_per_sequence,
                                                                          cfg.width, cfg.height))


def to_tensor(rgb: np.ndarray) -> torch.Tensor:
    """(N, H, W, 3) uint8 -> N x 3 x H x W float32 in [0, 1]."""
    return torch.from_numpy(rgb).permute(0, 3, 1, 2).float().div_(255.0)


def augment(rgb: torch.Tensor, depth: torch.Tensor, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Random horizontal flip (a mirrored room is still a room) and brightness/contrast jitter per image."""
    n = rgb.shape[0]
    flip = torch.rand(n, generator=generator) < 0.5
    rgb = torch.where(flip[:, None, None, None], rgb.flip(-1), rgb)
    depth = torch.where(flip[:, None, None], depth.flip(-1), depth)
    gain = torch.empty(n, 1, 1, 1).uniform_(0.8, 1.2, generator=generator)
    contrast = torch.empty(n, 1, 1, 1).uniform_(0.8, 1.2, generator=generator)
    mean = rgb.mean(dim=(1, 2, 3), keepdim=True)
    rgb = ((rgb - mean) * contrast + mean) * gain
    return rgb.clamp(0.0, 1.0), depth


@torch.inference_mode()
def predict_batches(net: DepthNet, rgb: np.ndarray, batch_size: int = 64) -> np.ndarray:
    """(N, H, W, 3) uint8 -> (N, H, W) float32 predicted disparity."""
    net.eval()
    out = [net(to_tensor(rgb[i:i + batch_size]))[:, 0].numpy() for i in range(0, len(rgb), batch_size)]
    return np.concatenate(out)


def evaluate(net: DepthNet, data: dict[str, np.ndarray], grad_weight: float,
             scale_only_weight: float) -> dict[str, float]:
    """Validation loss and median-scaled AbsRel / delta < 1.25 (means over images) on a set."""
    disparity = predict_batches(net, data["rgb"])
    depth = data["depth"]
    with torch.inference_mode():
        loss = float(relative_depth_loss(torch.from_numpy(disparity), torch.from_numpy(depth), grad_weight,
                                         scale_only_weight))
    rows = []
    for d_pred, d_true in zip(disparity, depth):
        valid = d_true > 0
        rows.append(depth_metrics(median_scaled(1.0 / np.maximum(d_pred, 1e-6), d_true, valid), d_true, valid))
    return {"loss": loss, **{k: float(np.mean([r[k] for r in rows])) for k in rows[0]}}


def train(cfg: TrainConfig, command: str = "", progress: bool = True) -> dict:
    """Run the training of `cfg`; writes `weights.pt`-style checkpoint and history.json to cfg.out_dir
    -> the history {"config", "steps": [...], "epochs": [...], "seconds"}."""
    cfg.check()
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    t_start = time.perf_counter()
    train_data = training_set(cfg, progress)
    val_data = validation_set(cfg)
    render_s = time.perf_counter() - t_start
    if progress:
        print(f"data: {len(train_data['rgb'])} training views, {len(val_data['rgb'])} validation frames "
              f"({render_s:.0f} s)", flush=True)
    rgb_all = to_tensor(train_data["rgb"])
    depth_all = torch.from_numpy(train_data["depth"])
    net = DepthNet(DepthNetConfig(tuple(cfg.widths), cfg.width, cfg.height))
    optimiser = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps_per_epoch = len(rgb_all) // cfg.batch_size
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, cfg.lr, total_steps=cfg.epochs * steps_per_epoch,
                                                   pct_start=0.15)
    generator = torch.Generator().manual_seed(cfg.seed)
    history = {"config": asdict(cfg), "steps": [], "epochs": [], "render_seconds": render_s}
    step = 0
    for epoch in range(cfg.epochs):
        net.train()
        order = torch.randperm(len(rgb_all), generator=generator)
        running = []
        for b in range(steps_per_epoch):
            index = order[b * cfg.batch_size:(b + 1) * cfg.batch_size]
            rgb, depth = augment(rgb_all[index], depth_all[index], generator)
            loss = relative_depth_loss(net(rgb)[:, 0], depth, cfg.grad_weight, cfg.scale_only_weight)
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            schedule.step()
            step += 1
            running.append(float(loss.detach()))
            if step % 20 == 0:
                history["steps"].append({"step": step, "train_loss": float(np.mean(running[-20:]))})
        val = evaluate(net, val_data, cfg.grad_weight, cfg.scale_only_weight)
        history["epochs"].append({"epoch": epoch + 1, "step": step, "train_loss": float(np.mean(running)),
                                  "val_loss": val["loss"], "val_abs_rel": val["abs_rel"],
                                  "val_delta_1.25": val["delta_1.25"],
                                  "seconds": time.perf_counter() - t_start})
        if progress:
            e = history["epochs"][-1]
            print(f"epoch {epoch + 1}/{cfg.epochs}: train {e['train_loss']:.4f} val {e['val_loss']:.4f} "
                  f"AbsRel {e['val_abs_rel']:.3f} delta {e['val_delta_1.25']:.3f} ({e['seconds']:.0f} s)",
                  flush=True)
    history["seconds"] = time.perf_counter() - t_start
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    save_checkpoint(net, out / "depth_net.pt", {"train_seeds": cfg.train_seeds, "val_seeds": cfg.val_seeds,
                                                "seed": cfg.seed, "command": command,
                                                "train_config": asdict(cfg)})
    (out / "history.json").write_text(json.dumps(history, indent=1))
    return history


def save_checkpoint(net: DepthNet, path: Path, meta: dict) -> None:
    """The network's config and float32 weights with `meta` (seeds, command) in one torch file."""
    torch.save({"config": net.config.to_dict(), "state_dict": net.state_dict(), "meta": meta}, path)


def load_checkpoint(path: Path) -> tuple[DepthNet, dict]:
    """A checkpoint of `save_checkpoint` -> (the network in eval mode, its meta)."""
    data = torch.load(Path(path).expanduser(), map_location="cpu", weights_only=True)
    net = DepthNet(DepthNetConfig.from_dict(data["config"]))
    net.load_state_dict(data["state_dict"])
    return net.eval(), data.get("meta", {})
