"""Figures (matplotlib, Agg backend, PNG written atomically): trajectory against ground truth, ATE bars per
sequence and variant, and a strip of dynamic-mask overlays."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from dy3dgs.report.records import write_bytes_atomic
from dy3dgs.types import Trajectory

MASK_COLOUR = np.array([255, 40, 40], dtype=np.float64)  # red tint for pixels marked dynamic


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str | Path, dpi: int = 120) -> Path:
    plt = _pyplot()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return write_bytes_atomic(path, buffer.getvalue())


def plot_trajectory(gt: Trajectory, est: Trajectory, path: str | Path, align: str = "sim3",
                    max_diff_s: float = 0.01, title: str | None = None) -> Path:
    """Estimate (aligned to the ground truth as the ATE does) against ground truth: a top view on the two world
    axes of largest extent, and x, y, z over time. Returns the PNG path."""
    from dy3dgs.eval.ate import ate

    result = ate(gt, est, align=align, max_diff_s=max_diff_s)
    plt = _pyplot()
    ref, aligned = result.gt_matched, result.aligned_est
    t0 = ref.timestamps[0]
    extent = np.ptp(gt.positions, axis=0)
    a, b = sorted(np.argsort(extent)[-2:])
    names = "xyz"

    fig = plt.figure(figsize=(11, 4.5))
    grid = fig.add_gridspec(3, 2, width_ratios=(1.1, 1.4))
    top = fig.add_subplot(grid[:, 0])
    top.plot(gt.positions[:, a], gt.positions[:, b], color="0.4", lw=1.2, label="ground truth")
    top.plot(aligned.positions[:, a], aligned.positions[:, b], color="tab:blue", lw=1.2, label=f"estimate ({align})")
    top.scatter(*ref.positions[0, [a, b]], color="k", s=15, zorder=3, label="start")
    top.set_xlabel(f"{names[a]} (m)")
    top.set_ylabel(f"{names[b]} (m)")
    top.set_aspect("equal", adjustable="datalim")
    top.legend(loc="best", fontsize=8)
    top.grid(alpha=0.3)
    for axis in range(3):
        ax = fig.add_subplot(grid[axis, 1])
        ax.plot(gt.timestamps - t0, gt.positions[:, axis], color="0.4", lw=1.0)
        ax.plot(aligned.timestamps - t0, aligned.positions[:, axis], color="tab:blue", lw=1.0)
        ax.set_ylabel(f"{names[axis]} (m)")
        ax.grid(alpha=0.3)
        if axis < 2:
            ax.tick_params(labelbottom=False)
    ax.set_xlabel("time (s)")
    heading = title or "Trajectory"
    fig.suptitle(f"{heading}: ATE RMSE {100 * result.rmse_m:.2f} cm ({align}, {result.matched} poses"
                 f"{f', scale {result.scale:.3f}' if align == 'sim3' else ''})", fontsize=10)
    return _save(fig, path)


def plot_ate_bars(records, path: str | Path, metric: str = "ate_rmse_kf_m", title: str | None = None) -> Path:
    """Grouped bars: one group per sequence, one bar per configuration (collate.assign_rows; mean over its runs,
    sample std as error bar, cut at zero ATE), in cm; cells whose runs all failed are marked X, cells with some
    failed runs "k/n X" above the bar. `records` is a read_records() or prepare_records() DataFrame."""
    from dy3dgs.report import collate

    frame = records if "table_dataset" in records else collate.prepare_records(records)
    work = collate.assign_rows(frame)
    cells = collate.cells_by_row(work, "column", metric, 100.0)
    sequences = sorted(set(work["column"]), key=collate.sequence_sort_key)
    rows = sorted(dict.fromkeys(work["_row"]), key=lambda r: work.loc[work["_row"] == r, "_label"].iloc[0])
    labels = {r: work.loc[work["_row"] == r, "_label"].iloc[0] for r in rows}
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(sequences) * max(1, len(rows)) ** 0.5 + 2), 4))
    width = 0.8 / max(1, len(rows))
    x = np.arange(len(sequences))
    tallest = max([c.mean + (c.std or 0) for c in cells.values() if c.mean is not None] or [1.0])
    for k, row in enumerate(rows):
        offsets = x - 0.4 + width * (k + 0.5)
        row_cells = [cells.get((row, s)) for s in sequences]
        heights = [c.mean if c is not None and c.mean is not None else 0.0 for c in row_cells]
        # an ATE is never below zero: the lower bar stops at zero (asymmetric error bar)
        upper = [(c.std or 0.0) if c is not None and c.mean is not None else 0.0 for c in row_cells]
        lower = [min(e, h) for e, h in zip(upper, heights)]
        # single runs have no spread to show: no error bar rather than a zero-length one
        ax.bar(offsets, heights, width, yerr=[lower, upper] if any(upper) else None, capsize=2, label=labels[row])
        for offset, cell, height in zip(offsets, row_cells, heights):
            if cell is not None and cell.is_failure:
                ax.text(offset, 0.02 * tallest, "X", ha="center", va="bottom", color="red", fontweight="bold")
            elif cell is not None and cell.failed:
                ax.text(offset, height + 0.02 * tallest, f"{cell.failed}/{cell.runs} X", ha="center",
                        va="bottom", color="red", fontsize=6)
    ax.set_xticks(x)
    ax.set_xticklabels([s.split("_", 1)[-1] for s in sequences], rotation=30, ha="right")
    ax.set_ylabel(f"ATE RMSE (cm, {'keyframes' if metric.endswith('_kf_m') else 'all frames'})")
    ax.set_ylim(bottom=0.0)
    ax.set_title(title or "ATE per sequence and configuration", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return _save(fig, path)


def overlay_mask(rgb: np.ndarray, mask: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    """HxWx3 uint8 image with the True pixels of HxW bool `mask` tinted red."""
    out = rgb.astype(np.float64).copy()
    mask = np.asarray(mask, dtype=bool)
    out[mask] = (1 - alpha) * out[mask] + alpha * MASK_COLOUR
    return out.round().clip(0, 255).astype(np.uint8)


def mask_strip(rgbs: Sequence[np.ndarray], masks: Mapping[str, Sequence[np.ndarray]], path: str | Path,
               frame_titles: Sequence[str] | None = None) -> Path:
    """A grid of dynamic-mask overlays: one row per frame, one column per mask kind (e.g. "flow", "depth",
    "fused", "ground truth") after the input frame. `masks[kind][i]` is the HxW bool mask of `rgbs[i]`."""
    for kind, per_frame in masks.items():
        if len(per_frame) != len(rgbs):
            raise ValueError(f"mask kind {kind!r} has {len(per_frame)} masks for {len(rgbs)} frames")
    plt = _pyplot()
    kinds = list(masks)
    rows, cols = len(rgbs), 1 + len(kinds)
    height, width = rgbs[0].shape[:2]
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.6 * height / width * rows),
                             squeeze=False)
    for i, rgb in enumerate(rgbs):
        axes[i, 0].imshow(rgb)
        axes[i, 0].set_ylabel(frame_titles[i] if frame_titles else f"frame {i}", fontsize=8)
        for j, kind in enumerate(kinds, start=1):
            mask = np.asarray(masks[kind][i], dtype=bool)
            axes[i, j].imshow(overlay_mask(rgb, mask))
            axes[i, j].set_xlabel(f"{100 * mask.mean():.1f}% dynamic", fontsize=7)
        for j in range(cols):
            axes[i, j].set_xticks([])
            axes[i, j].set_yticks([])
    for j, name in enumerate(["input", *kinds]):
        axes[0, j].set_title(name, fontsize=9)
    fig.tight_layout()
    return _save(fig, path)
