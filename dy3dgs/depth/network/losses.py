"""Losses and metrics of relative depth: MiDaS's scale-and-shift-invariant loss and gradient matching.

Ranftl et al. (MiDaS, TPAMI 2022), sections 4-5: a monocular network cannot know the scale of the world (nor,
across datasets, the shift of the disparity), so the loss compares prediction and target only after the best
affine map between them.

- Target: ground-truth disparity 1/depth, normalised per image to zero median and unit mean absolute deviation
  (`normalise_disparity`), so every image weighs the same whatever its depth range.
- `align_scale_shift`: the least-squares (s, t) that maps the prediction onto the normalised target per image
  (closed form, MiDaS eq. 4), over the valid pixels only.
- `ssi_loss`: mean absolute residual of the aligned prediction (L1: robust to the target's outliers, e.g. the
  thin furniture legs a 128x96 view cannot resolve).
- `gradient_matching_loss`: the mean absolute x and y differences of the residual at 4 scales (MiDaS eq. 11):
  it rewards sharp, correctly placed depth edges, which the depth mask needs to outline objects.
- `scale_only_loss`: the same L1 after the best scale alone, against disparity over its median. Why: with only
  the shift-invariant term the network may output any shift, and then 1 / output is not proportional to depth;
  our generator's depth is exact, so we can ask for disparity up to scale, which median scaling (the usual
  monocular protocol) and a scale-only fit to a few map points both need. The shift-invariant term stays, as
  MiDaS's, so that the network is also usable with the scale-and-shift fit (`depth.fit_shift`).

Metrics in depth space (`depth_metrics`): AbsRel and delta < 1.25 after median scaling, the usual protocol for
monocular depth when the scale is unknown.
"""

from __future__ import annotations

import torch


def normalise_disparity(disparity: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """B x H x W disparity, B x H x W bool valid -> per image (d - median) / mean|d - median| over valid pixels
    (0 at invalid pixels)."""
    out = torch.zeros_like(disparity)
    for b in range(disparity.shape[0]):
        d = disparity[b][valid[b]]
        if d.numel() < 2:
            continue
        median = d.median()
        spread = (d - median).abs().mean().clamp_min(1e-6)
        out[b] = torch.where(valid[b], (disparity[b] - median) / spread, torch.zeros_like(disparity[b]))
    return out


def align_scale_shift(prediction: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """B x H x W prediction mapped by the per-image least-squares scale and shift onto `target` over `valid`
    -> B x H x W aligned prediction (the solve is differentiable: gradients flow through s and t)."""
    m = valid.to(prediction.dtype)
    n = m.sum(dim=(1, 2)).clamp_min(1.0)
    a00 = (m * prediction * prediction).sum(dim=(1, 2))
    a01 = (m * prediction).sum(dim=(1, 2))
    b0 = (m * prediction * target).sum(dim=(1, 2))
    b1 = (m * target).sum(dim=(1, 2))
    det = (a00 * n - a01 * a01).clamp_min(1e-9)
    scale = (n * b0 - a01 * b1) / det
    shift = (a00 * b1 - a01 * b0) / det
    return scale[:, None, None] * prediction + shift[:, None, None]


def align_scale(prediction: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """B x H x W prediction times the per-image least-squares scale onto `target` over `valid`."""
    m = valid.to(prediction.dtype)
    scale = (m * prediction * target).sum(dim=(1, 2)) / (m * prediction * prediction).sum(dim=(1, 2)).clamp_min(1e-9)
    return scale[:, None, None] * prediction


def scale_only_loss(prediction: torch.Tensor, disparity: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Mean absolute residual after the best scale alone, against each image's disparity over its median."""
    target = torch.zeros_like(disparity)
    for b in range(disparity.shape[0]):
        if valid[b].any():
            target[b] = torch.where(valid[b], disparity[b] / disparity[b][valid[b]].median().clamp_min(1e-9), 0.0)
    return ssi_loss(align_scale(prediction, target, valid), target, valid)


def ssi_loss(aligned: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Mean absolute residual over valid pixels (scalar)."""
    m = valid.to(aligned.dtype)
    return ((aligned - target).abs() * m).sum() / m.sum().clamp_min(1.0)


def gradient_matching_loss(aligned: torch.Tensor, target: torch.Tensor, valid: torch.Tensor,
                           scales: int = 4) -> torch.Tensor:
    """Multi-scale gradient matching of the residual R = aligned - target (scalar): at scale k (every 2^k-th
    pixel) the mean of |dR/dx| + |dR/dy| over pixel pairs that are both valid, averaged over the scales."""
    residual = (aligned - target) * valid.to(aligned.dtype)
    total = aligned.new_zeros(())
    for k in range(scales):
        step = 2 ** k
        r = residual[:, ::step, ::step]
        m = valid[:, ::step, ::step].to(aligned.dtype)
        mx = m[:, :, 1:] * m[:, :, :-1]
        my = m[:, 1:, :] * m[:, :-1, :]
        gx = ((r[:, :, 1:] - r[:, :, :-1]).abs() * mx).sum()
        gy = ((r[:, 1:, :] - r[:, :-1, :]).abs() * my).sum()
        total = total + (gx + gy) / (mx.sum() + my.sum()).clamp_min(1.0)
    return total / scales


def relative_depth_loss(prediction: torch.Tensor, depth: torch.Tensor, grad_weight: float = 0.5,
                        scale_only_weight: float = 1.0) -> torch.Tensor:
    """The training loss: B x H x W predicted disparity, B x H x W ground-truth depth in metres (0 = unknown)
    -> ssi_loss + grad_weight x gradient_matching_loss (MiDaS uses 0.5) + scale_only_weight x scale_only_loss."""
    valid = depth > 0
    disparity = torch.where(valid, 1.0 / depth.clamp_min(1e-6), torch.zeros_like(depth))
    target = normalise_disparity(disparity, valid)
    aligned = align_scale_shift(prediction, target, valid)
    loss = ssi_loss(aligned, target, valid) + grad_weight * gradient_matching_loss(aligned, target, valid)
    if scale_only_weight > 0:
        loss = loss + scale_only_weight * scale_only_loss(prediction, disparity, valid)
    return loss


def median_scaled(depth_prediction, depth_truth, valid):
    """numpy HxW predicted depth scaled so its median over `valid` matches the truth's -> HxW depth."""
    import numpy as np

    scale = float(np.median(depth_truth[valid]) / max(np.median(depth_prediction[valid]), 1e-9))
    return depth_prediction * scale


def depth_metrics(depth_prediction, depth_truth, valid) -> dict[str, float]:
    """numpy HxW depths (metres, already scaled) over HxW bool `valid` -> {"abs_rel", "delta_1.25"}:
    AbsRel = mean |d - d*| / d*, delta = fraction of pixels with max(d / d*, d* / d) < 1.25."""
    import numpy as np

    d = np.maximum(depth_prediction[valid].astype(np.float64), 1e-9)
    t = depth_truth[valid].astype(np.float64)
    ratio = np.maximum(d / t, t / d)
    return {"abs_rel": float(np.mean(np.abs(d - t) / t)), "delta_1.25": float(np.mean(ratio < 1.25))}
