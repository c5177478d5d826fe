"""Static-scene views of the map: renders at estimated poses, saved as labelled PNGs, scored on static pixels.

A view is what to compare a render with: a frame's estimated pose, its sensor image and the pixels that count
(static ones: the complement of a dynamic mask; evaluation passes the ground-truth mask where a dataset has one).
Two kinds of views are scored, as 3DGS work is judged: the keyframes the map was trained on, and held-out
frames between them (`held_out_indices`), which the mapper never saw.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import cv2
import numpy as np

from dy3dgs.types import Intrinsics

# Dynamic-mask overlay in the third panel: translucent red fill, yellow outline (RGB).
MASK_FILL_RGB = (255, 40, 40)
MASK_FILL_ALPHA = 0.45
MASK_OUTLINE_RGB = (255, 230, 0)
HEADER_PX = 22  # height of the label strip above each panel


@dataclass
class StaticView:
    """index: frame index; T_wc 4x4; rgb HxWx3 uint8 target; static HxW bool (True = scored)."""

    index: int
    T_wc: np.ndarray
    rgb: np.ndarray
    static: np.ndarray


@dataclass
class ViewScores:
    """Mean PSNR (dB) and SSIM over the views (each on its static pixels); per_view: (index, psnr, ssim)."""

    psnr_static: float
    ssim_static: float
    per_view: list[tuple[int, float, float]]

    def as_metrics(self, suffix: str = "") -> dict[str, float]:
        return {f"psnr_static{suffix}": self.psnr_static, f"ssim_static{suffix}": self.ssim_static}


def held_out_indices(frames: int, keyframes: Iterable[int], count: int) -> list[int]:
    """Up to `count` frame indices in [1, frames) that are not keyframes, spread evenly over the sequence
    (frame 0 is left out: it has no motion estimate). Sorted; deterministic."""
    keyframes = set(int(k) for k in keyframes)
    candidates = [i for i in range(1, frames) if i not in keyframes]
    if count <= 0 or not candidates:
        return []
    if len(candidates) <= count:
        return candidates
    picks = np.linspace(0, len(candidates) - 1, count).round().astype(int)
    return sorted({candidates[p] for p in picks})


def score_static_views(mapper, views: Iterable[StaticView], intrinsics: Intrinsics,
                       out_dir: Path | None = None, save_every: int = 1, prefix: str = "kf",
                       mask_label: str = "dynamic (not scored)") -> ViewScores:
    """Render `mapper` at each view's pose with `intrinsics` (the targets' resolution), score PSNR and SSIM on
    the static pixels, and, with `out_dir`, write every `save_every`-th view as `<prefix>_<index>.png`
    (`save_view`: render | input | mask over input, labelled)."""
    from dy3dgs.eval.images import psnr, ssim

    rows = []
    for n, view in enumerate(views):
        render, _, _ = mapper.render(view.T_wc, intrinsics)
        score = psnr(render, view.rgb, view.static)
        rows.append((view.index, score, ssim(render, view.rgb, view.static)))
        if out_dir is not None and n % max(1, save_every) == 0:
            save_view(Path(out_dir) / f"{prefix}_{view.index:06d}.png", render, view.rgb, view.static,
                      labels=(f"render ({prefix} {view.index}, static PSNR {score:.1f} dB)",
                              "input", f"mask over input: {mask_label}"))
    finite = [r for r in rows if np.isfinite(r[1])]
    return ViewScores(
        psnr_static=float(np.mean([r[1] for r in finite])) if finite else float("nan"),
        ssim_static=float(np.mean([r[2] for r in finite])) if finite else float("nan"),
        per_view=rows)


def mask_overlay(image: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """HxWx3 uint8 RGB with the HxW bool `mask` drawn over it: translucent red fill and a 2-px yellow outline,
    so both small and large masked regions are visible at a glance."""
    out = image.astype(np.float32)
    fill = np.asarray(MASK_FILL_RGB, np.float32)
    out[mask] = (1 - MASK_FILL_ALPHA) * out[mask] + MASK_FILL_ALPHA * fill
    out = np.clip(out + 0.5, 0, 255).astype(np.uint8)
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    cv2.drawContours(out, contours, -1, MASK_OUTLINE_RGB, thickness=2 if min(mask.shape) >= 120 else 1)
    return out


def _labelled(panel: np.ndarray, text: str) -> np.ndarray:
    """Panel HxWx3 uint8 -> (HEADER_PX+H)xWx3 with `text` in white on a dark strip above it (cut to fit)."""
    h, w = panel.shape[:2]
    header = np.full((HEADER_PX, w, 3), 32, np.uint8)
    scale = 0.45
    while len(text) > 1 and cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0] > w - 6:
        text = text[:-1]  # cut at the panel's edge rather than shrink the font past legibility
    cv2.putText(header, text, (3, HEADER_PX - 7), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1,
                cv2.LINE_AA)
    return np.concatenate([header, panel], axis=0)


def save_view(path: Path, render: np.ndarray, target: np.ndarray, static: np.ndarray | None = None,
              labels: tuple[str, ...] = ("render", "input", "mask over input: dynamic (not scored)")) -> Path:
    """Write render | input (| input with the non-static pixels as a red overlay) side by side as one RGB PNG,
    each panel with its label on a strip above it: (HEADER_PX + H) x (2 or 3) W pixels."""
    panels = [render, target]
    if static is not None:
        panels.append(mask_overlay(target, ~np.asarray(static, bool)))
    labelled = [_labelled(p, t) for p, t in zip(panels, labels)]
    path.parent.mkdir(parents=True, exist_ok=True)
    image = cv2.cvtColor(np.concatenate(labelled, axis=1), cv2.COLOR_RGB2BGR)
    if not cv2.imwrite(str(path), image):
        raise OSError(f"could not write {path}")
    return path
