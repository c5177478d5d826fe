"""The depth network's training report: results/depth_network/{README.md, metrics.json, loss_curves.png}.

    python -m dy3dgs.depth.network.report [--weights PATH] [--out results/depth_network]

Reads the checkpoint and its history.json (written by `dy3dgs train depth`), and measures, beside a
constant-depth baseline (one depth everywhere: after median scaling, the frame's median depth):
- AbsRel and delta < 1.25 after median scaling on the held-out generator seeds (the validation frames: the five
  presets' sequences through the TUM layout's faulty camera, their exact depth as the target), per preset;
- the same on the real TUM fr3 walking_xyz frames that have sensor depth (tests/data or ../shared), at the
  tracker's processing resolution 320x240 (sensor holes excluded);
- the inference time per frame at 320x240 with 1 and 2 torch threads, side by side in this process (a hint:
  the machine is shared).
The network sees only RGB; the ground-truth depth is used for the median scale and the scores, nothing else.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np

from dy3dgs.depth.network.losses import depth_metrics, median_scaled
from dy3dgs.depth.network.train import DEFAULT_WEIGHTS, TrainConfig, validation_set

REPO = Path(__file__).resolve().parents[3]
TUM_FOLDERS = (REPO / "tests" / "data" / "tum_fr3_walking", REPO.parent / "shared" / "data" / "real" / "tum_fr3_walking")
PROCESS_SIZE = (320, 240)
TUM_DEPTH_SCALE = 5000.0  # TUM depth PNGs: 16-bit, 5000 units per metre
# The first `dy3dgs train depth` rendered the frame cache (~/.cache/dy3dgs/depth_network) and printed how long it
# took; that run's log is kept beside the report. Later runs read the cache.
RENDER_LOG = "first_run_render.log"


def tum_frames_with_depth() -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(rgb stamp, HxWx3 uint8 RGB, HxW float32 metres; 0 = hole) of the real frames that have a depth map,
    each depth associated with the nearest colour stamp (within 20 ms)."""
    folder = next((f for f in TUM_FOLDERS if (f / "depth").is_dir()), None)
    if folder is None:
        return []
    rgb_files = {float(p.stem): p for p in (folder / "rgb").glob("*.png")}
    out = []
    for depth_file in sorted((folder / "depth").glob("*.png")):
        stamp = float(depth_file.stem)
        nearest = min(rgb_files, key=lambda s: abs(s - stamp))
        if abs(nearest - stamp) > 0.02:
            continue
        rgb = cv2.cvtColor(cv2.imread(str(rgb_files[nearest])), cv2.COLOR_BGR2RGB)
        depth = cv2.imread(str(depth_file), cv2.IMREAD_UNCHANGED).astype(np.float32) / TUM_DEPTH_SCALE
        out.append((rgb_files[nearest].stem, rgb, depth))
    return out


def score(disparity: np.ndarray, truth: np.ndarray) -> dict[str, dict[str, float]]:
    """Network and constant baseline on one frame: {"network": metrics, "constant": metrics}."""
    valid = truth > 0
    net = median_scaled(1.0 / np.maximum(disparity, 1e-6), truth, valid)
    const = median_scaled(np.ones_like(truth), truth, valid)
    return {"network": depth_metrics(net, truth, valid), "constant": depth_metrics(const, truth, valid)}


def mean_scores(rows: list[dict]) -> dict[str, dict[str, float]]:
    return {who: {k: float(np.mean([r[who][k] for r in rows])) for k in rows[0][who]} for who in rows[0]}


def timing_ms(weights: Path, image: np.ndarray, threads: int, repeats: int = 40) -> float:
    """Median ms per frame of `DepthNetPredictor` at `image`'s size with `threads` torch threads."""
    import torch

    from dy3dgs.depth.learned import DepthNetPredictor

    before = torch.get_num_threads()
    predictor = DepthNetPredictor(weights, threads=threads)
    for _ in range(5):
        predictor(image)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        predictor(image)
        times.append(time.perf_counter() - t0)
    torch.set_num_threads(before)
    return float(np.median(times) * 1e3)


def plot_history(history: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 3.6))
    steps = history["steps"]
    epochs = history["epochs"]
    ax0.plot([s["step"] for s in steps], [s["train_loss"] for s in steps], lw=0.8, label="training (20-step mean)")
    ax0.plot([e["step"] for e in epochs], [e["val_loss"] for e in epochs], "o-", label="validation (held-out seeds)")
    ax0.set_xlabel("step")
    ax0.set_ylabel("SSI + 0.5 gradient + scale-only loss")
    ax0.legend()
    ax0.grid(alpha=0.3)
    ax1.plot([e["epoch"] for e in epochs], [e["val_abs_rel"] for e in epochs], "o-", label="AbsRel")
    ax1.plot([e["epoch"] for e in epochs], [e["val_delta_1.25"] for e in epochs], "s-", label="delta < 1.25")
    ax1.set_xlabel("epoch")
    ax1.set_title("held-out generator seeds, median scaling")
    ax1.legend()
    ax1.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def build_report(weights: Path, out: Path) -> dict:
    from dy3dgs.data.synthetic.presets import PRESETS
    from dy3dgs.depth.learned import DepthNetPredictor
    from dy3dgs.depth.network.train import load_checkpoint

    import torch

    torch.set_num_threads(1)
    net, meta = load_checkpoint(weights)
    history = json.loads((weights.parent / "history.json").read_text())
    cfg = TrainConfig(**{k: v for k, v in meta["train_config"].items() if k in TrainConfig.__dataclass_fields__})
    predictor = DepthNetPredictor(weights)

    val = validation_set(cfg)
    names = sorted(PRESETS)
    synthetic_rows = {name: [] for name in names}
    for rgb, depth, preset in zip(val["rgb"], val["depth"], val["preset"]):
        synthetic_rows[names[int(preset)]].append(score(predictor(rgb), depth))
    synthetic = {name: mean_scores(rows) for name, rows in synthetic_rows.items()}
    synthetic["all"] = mean_scores([r for rows in synthetic_rows.values() for r in rows])

    real_rows = {}
    for stamp, rgb, depth in tum_frames_with_depth():
        small = cv2.resize(rgb, PROCESS_SIZE, interpolation=cv2.INTER_AREA)
        truth = cv2.resize(depth, PROCESS_SIZE, interpolation=cv2.INTER_NEAREST)
        real_rows[stamp] = score(predictor(small), truth)
    real = dict(real_rows)
    if real_rows:
        real["all"] = mean_scores(list(real_rows.values()))

    image = cv2.resize(tum_frames_with_depth()[0][1], PROCESS_SIZE, interpolation=cv2.INTER_AREA) if real_rows \
        else np.random.default_rng(0).integers(0, 256, (PROCESS_SIZE[1], PROCESS_SIZE[0], 3), dtype=np.uint8)
    timing = {f"{t}_threads": timing_ms(weights, image, t) for t in (1, 2)}

    metrics = {
        "weights": str(weights.relative_to(REPO)) if weights.is_relative_to(REPO) else str(weights),
        "weights_bytes": weights.stat().st_size,
        "parameters": int(sum(p.numel() for p in net.parameters())),
        "internal_resolution": [net.config.input_width, net.config.input_height],
        "command": meta.get("command"),
        "train_seeds": [min(meta["train_seeds"]), max(meta["train_seeds"])],
        "train_seed_count": len(meta["train_seeds"]),
        "val_seeds": meta["val_seeds"],
        "training_views": int(cfg.views_per_seed * len(meta["train_seeds"])),
        "validation_frames": int(len(val["rgb"])),
        "training_seconds": history.get("seconds"),
        "render_seconds": history.get("render_seconds"),
        "synthetic_held_out": synthetic,
        "tum_real": real,
        "inference_ms_per_frame_320x240": timing,
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1))
    plot_history(history, out / "loss_curves.png")
    log = out / RENDER_LOG
    rendered = next((line.strip() for line in log.read_text().splitlines() if line.startswith("data:")), None) \
        if log.exists() else None
    (out / "README.md").write_text(readme(metrics, history, rendered or "not recorded"))
    return metrics


def _row(label: str, m: dict) -> str:
    return (f"| {label} | {m['network']['abs_rel']:.3f} | {m['constant']['abs_rel']:.3f} | "
            f"{m['network']['delta_1.25']:.3f} | {m['constant']['delta_1.25']:.3f} |")


def readme(m: dict, history: dict, render_note: str) -> str:
    head = "| frames | AbsRel network | AbsRel constant | delta<1.25 network | delta<1.25 constant |\n|---|---|---|---|---|"
    synthetic = "\n".join(_row(name, v) for name, v in m["synthetic_held_out"].items())
    real = "\n".join(_row(name, v) for name, v in m["tum_real"].items()) or "| (no real frames found) | | | | |"
    last = history["epochs"][-1]
    t = m["inference_ms_per_frame_320x240"]
    return f"""# The compact depth network (`depth=learned`): training report

Generated by `python -m dy3dgs.depth.network.report` from `{m['weights']}` and its `history.json`; do not edit.

- Trained with: `{m['command']}` ({m['training_seconds'] / 60:.1f} min on this shared 2-core machine, loaded by
  other jobs, of which {m['render_seconds'] / 60:.1f} min reading the frame cache; rendering that cache the first
  time took `{render_note}` in {RENDER_LOG}).
- Network: a U-Net of {m['parameters']:,} parameters ({m['weights_bytes'] / 1e6:.1f} MB), run at
  {m['internal_resolution'][0]}x{m['internal_resolution'][1]} internally and upsampled; output: relative disparity.
- Training data: {m['training_views']} views rendered at that resolution from generator seeds
  {m['train_seeds'][0]}-{m['train_seeds'][1]} ({m['train_seed_count']} scenes: random preset, people, object sizes;
  camera on the seed's handheld path or anywhere in the room, height 0.5-2 m, roll up to 10 degrees; random exposure,
  tone curve, white balance, lighting gradient, blur, noise, JPEG). Loss: MiDaS scale-and-shift-invariant L1 on
  normalised disparity + 0.5 x 4-scale gradient matching + 1.0 x scale-only L1 on disparity over its median
  (so that 1 / output is depth up to scale: median scaling and a scale-only map fit work; `losses.py`).
- Validation (held out): generator seeds {', '.join(map(str, m['val_seeds']))}, {m['validation_frames']} frames of the five
  presets' sequences through the TUM layout's faulty camera (640x480, area-downsized); none of the tracker tables'
  seeds (0-2, 10, 11) is used for training.
- Final epoch: training loss {last['train_loss']:.4f}, validation loss {last['val_loss']:.4f}.

All figures after median scaling (the prediction's depth scaled so its median matches the truth's); the constant
baseline is one depth everywhere (after median scaling: the true median depth).

## Held-out generator seeds (exact depth)

{head}
{synthetic}

## Real TUM fr3 walking_xyz frames with sensor depth (320x240, sensor holes excluded)

{head}
{real}

Only {max(len(m['tum_real']) - 1, 0)} real frames have depth here: a sanity check of transfer from our renderer to a real
camera, not a benchmark.

## Inference time per frame at 320x240 (resize in, network, upsample out), median of 40 calls

| torch threads | ms |
|---|---|
| 1 | {t['1_threads']:.1f} |
| 2 | {t['2_threads']:.1f} |

Measured side by side in one process on the shared machine (a hint, not a benchmark; `benchmarks/bench_depth.py`
is the benchmark). Under load from other jobs two threads can be far slower than one (each parallel region waits
for a descheduled thread), which is why the tracker's process setting (the mapper sets 1 thread) is kept.

![loss curves](loss_curves.png)

The masks and the tracking with this depth (`depth=learned`, mask IoU and ATE over held-out seeds):
[mask_ablation.md](mask_ablation.md): the runs of `DY3DGS_RECORDS=records/depth_mask_ablation make ablation
experiment=depth_mask_ablation` (conf/experiment/depth_mask_ablation.yaml), the table written from their records by
`python -m dy3dgs.depth.mask_ablation records/depth_mask_ablation`.
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--weights", default=str(DEFAULT_WEIGHTS))
    parser.add_argument("--out", default=str(REPO / "results" / "depth_network"))
    args = parser.parse_args(argv)
    metrics = build_report(Path(args.weights), Path(args.out))
    print(json.dumps({"synthetic": metrics["synthetic_held_out"]["all"], "tum": metrics["tum_real"].get("all"),
                      "ms": metrics["inference_ms_per_frame_320x240"]}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
