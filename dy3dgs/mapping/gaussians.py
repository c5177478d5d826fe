"""The Gaussian map: learnable 3D Gaussians, their birth from keyframe depth, densification and pruning.

Each Gaussian has a world position (metres), a log-scale per axis, a rotation quaternion (w, x, y, z; gsplat's
order), an opacity logit and a colour logit (RGB = sigmoid(logit)), and is anchored to the keyframe that created
it (so a pose correction of that keyframe can carry it along). Book-keeping per Gaussian: whether its birth pixel
was dynamic, and how often its centre was seen inside a static / dynamic pixel of later keyframes.

Structural changes (add, densify, prune) keep the Adam moments of the surviving Gaussians, as 3DGS does, so
optimisation continues smoothly across keyframes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

# Tensors that are optimised, and the per-Gaussian book-keeping that travels with them.
PARAM_NAMES = ("means", "log_scales", "quats", "opacity_logits", "color_logits")
BOOK_NAMES = ("anchor", "born_dynamic", "seen_static", "seen_dynamic", "seen_in_front", "grad_accum", "grad_count",
              "hidden_streak")


def logit(p: np.ndarray | torch.Tensor, eps: float = 1e-4):
    """Inverse sigmoid, clipped away from 0 and 1 so the result stays finite."""
    if isinstance(p, torch.Tensor):
        p = p.clamp(eps, 1 - eps)
        return torch.log(p / (1 - p))
    p = np.clip(p, eps, 1 - eps)
    return np.log(p / (1 - p))


@dataclass
class Seeds:
    """Gaussians to add, in numpy: means (N,3) world metres, radii (N,) metres, colors (N,3) in [0,1],
    born_dynamic (N,) bool; all anchored to keyframe `anchor`."""

    means: np.ndarray
    radii: np.ndarray
    colors: np.ndarray
    born_dynamic: np.ndarray
    anchor: int

    def __len__(self) -> int:
        return len(self.means)


def seeds_from_depth(rgb: np.ndarray, depth: np.ndarray, dynamic: np.ndarray, K: np.ndarray, T_wc: np.ndarray,
                     anchor: int, stride: int = 2, where: np.ndarray | None = None,
                     include_dynamic: bool = False, size: float = 1.0) -> Seeds:
    """Back-project keyframe pixels to Gaussian seeds.

    rgb HxWx3 uint8, depth HxW metres (0 = unknown), dynamic HxW bool (True = dynamic), K 3x3 at that
    resolution, T_wc 4x4. Pixels on a `stride` grid with known depth (and `where` True, if given) become seeds;
    dynamic pixels are skipped unless `include_dynamic`, in which case they are seeded and flagged
    `born_dynamic` (the pruning step then removes them: the paper's "depth set to infinity"). Each seed's radius
    (its sigma, metres) is `size` times the seed spacing at its depth (size 1: it covers its `stride` x `stride`
    pixel block).
    """
    h, w = depth.shape
    grid = np.zeros((h, w), dtype=bool)
    offset = stride // 2
    grid[offset::stride, offset::stride] = True
    keep = grid & (depth > 0) & np.isfinite(depth)
    if where is not None:
        keep &= where
    if not include_dynamic:
        keep &= ~dynamic
    v, u = np.nonzero(keep)
    z = depth[v, u].astype(np.float64)
    x = (u - K[0, 2]) / K[0, 0] * z
    y = (v - K[1, 2]) / K[1, 1] * z
    pts_c = np.stack([x, y, z], axis=-1)
    pts_w = pts_c @ T_wc[:3, :3].T + T_wc[:3, 3]
    radii = size * z * stride / (0.5 * (K[0, 0] + K[1, 1]))
    return Seeds(means=pts_w.astype(np.float32), radii=radii.astype(np.float32),
                 colors=rgb[v, u].astype(np.float32) / 255.0, born_dynamic=dynamic[v, u].copy(), anchor=anchor)


class GaussianMap:
    """A set of N Gaussians as torch tensors, with an Adam optimiser whose state follows structural changes.

    means (N,3) metres; log_scales (N,3) log metres; quats (N,4) wxyz (unnormalised; normalised on use);
    opacity_logits (N,); color_logits (N,3); anchor (N,) int64 keyframe index; born_dynamic (N,) bool;
    seen_static / seen_dynamic (N,) int32 counts of keyframes that saw the centre on a static / dynamic pixel;
    seen_in_front (N,) int32 of those where it floated clearly in front of the observed static surface;
    grad_accum (N,) float32 / grad_count (N,) int32 for
    densification statistics; hidden_streak (N,) int32, how many of the latest keyframe renders that had the
    Gaussian in view, in a row, blended it with a total weight (sum over pixels of alpha_i T_i) below the
    contribution floor: a Gaussian hidden behind others in every recent view only costs rendering time.
    """

    def __init__(self, lrs: dict[str, float], init_opacity: float = 0.5) -> None:
        self.lrs = dict(lrs)
        self.init_opacity = init_opacity
        self.means = torch.zeros((0, 3), requires_grad=True)
        self.log_scales = torch.zeros((0, 3), requires_grad=True)
        self.quats = torch.zeros((0, 4), requires_grad=True)
        self.opacity_logits = torch.zeros((0,), requires_grad=True)
        self.color_logits = torch.zeros((0, 3), requires_grad=True)
        self.anchor = torch.zeros((0,), dtype=torch.int64)
        self.born_dynamic = torch.zeros((0,), dtype=torch.bool)
        self.seen_static = torch.zeros((0,), dtype=torch.int32)
        self.seen_dynamic = torch.zeros((0,), dtype=torch.int32)
        self.seen_in_front = torch.zeros((0,), dtype=torch.int32)
        self.grad_accum = torch.zeros((0,), dtype=torch.float32)
        self.grad_count = torch.zeros((0,), dtype=torch.int32)
        self.hidden_streak = torch.zeros((0,), dtype=torch.int32)
        self.optimizer = self._new_optimizer()

    # --- views ---------------------------------------------------------------------------------------------
    def __len__(self) -> int:
        return int(self.means.shape[0])

    def params(self) -> dict[str, torch.Tensor]:
        return {name: getattr(self, name) for name in PARAM_NAMES}

    def activated(self) -> dict[str, torch.Tensor]:
        """What a renderer takes: means (N,3), quats (N,4) unit wxyz, scales (N,3) metres, opacities (N,),
        colors (N,3) in [0,1]; differentiable w.r.t. the parameters."""
        return {
            "means": self.means,
            "quats": torch.nn.functional.normalize(self.quats, dim=-1),
            "scales": torch.exp(self.log_scales),
            "opacities": torch.sigmoid(self.opacity_logits),
            "colors": torch.sigmoid(self.color_logits),
        }

    def snapshot(self) -> dict:
        """A detached copy of parameters, book-keeping and optimiser state (for NaN recovery)."""
        state = {name: getattr(self, name).detach().clone() for name in PARAM_NAMES + BOOK_NAMES}
        state["optimizer"] = {
            name: {k: (v.clone() if isinstance(v, torch.Tensor) else v) for k, v in self._state(name).items()}
            for name in PARAM_NAMES
        }
        state["lrs"] = dict(self.lrs)
        return state

    def restore(self, state: dict) -> None:
        """Put back a `snapshot()` (the learning rates stay as they are now)."""
        for name in BOOK_NAMES:
            setattr(self, name, state[name].clone())
        for name in PARAM_NAMES:
            setattr(self, name, state[name].clone().requires_grad_(True))
        self.optimizer = self._new_optimizer()
        for name in PARAM_NAMES:
            saved = state["optimizer"][name]
            if saved:
                self.optimizer.state[getattr(self, name)] = {
                    k: (v.clone() if isinstance(v, torch.Tensor) else v) for k, v in saved.items()}

    def all_finite(self, grads: bool = False) -> bool:
        """Whether every parameter (or, with `grads`, every gradient present) is finite. One sum per tensor:
        a sum is finite only if all its terms are, and it is much cheaper than an element-wise check."""
        with torch.no_grad():
            tensors = [p.grad if grads else p for p in self.params().values()]
            sums = [t.sum() for t in tensors if t is not None and t.numel()]
            return not sums or bool(torch.isfinite(torch.stack(sums)).all())

    # --- optimiser -----------------------------------------------------------------------------------------
    def _new_optimizer(self) -> torch.optim.Adam:
        groups = [{"params": [getattr(self, name)], "lr": self.lrs[name], "name": name} for name in PARAM_NAMES]
        return torch.optim.Adam(groups, eps=1e-15)

    def scale_learning_rates(self, factor: float) -> None:
        for group in self.optimizer.param_groups:
            group["lr"] *= factor
        self.lrs = {name: lr * factor for name, lr in self.lrs.items()}

    def _state(self, name: str) -> dict:
        return self.optimizer.state.get(getattr(self, name), {})

    def _replace(self, new_params: dict[str, torch.Tensor], state_fn) -> None:
        """Swap every parameter for `new_params[name]`, mapping each Adam moment tensor through `state_fn`."""
        old_states = {name: self._state(name) for name in PARAM_NAMES}
        for name in PARAM_NAMES:
            setattr(self, name, new_params[name].detach().requires_grad_(True))
        self.optimizer = self._new_optimizer()
        for name in PARAM_NAMES:
            old = old_states[name]
            if not old:
                continue
            self.optimizer.state[getattr(self, name)] = {
                k: (state_fn(v) if isinstance(v, torch.Tensor) and v.dim() > 0 else v) for k, v in old.items()}

    def step(self) -> None:
        """One Adam step; accumulates the mean-gradient norms for densification first."""
        if self.means.grad is not None and len(self):
            self.grad_accum += self.means.grad.detach().norm(dim=-1)
            self.grad_count += 1
        self.optimizer.step()
        self.optimizer.zero_grad(set_to_none=True)

    # --- structure -----------------------------------------------------------------------------------------
    def add(self, seeds: Seeds) -> int:
        """Append Gaussians from `seeds` (isotropic, identity rotation, `init_opacity`); returns how many."""
        n = len(seeds)
        if n == 0:
            return 0
        new = {
            "means": torch.from_numpy(seeds.means).float(),
            "log_scales": torch.log(torch.from_numpy(seeds.radii).float().clamp_min(1e-6))[:, None].repeat(1, 3),
            "quats": torch.tensor([[1.0, 0.0, 0.0, 0.0]]).repeat(n, 1),
            "opacity_logits": torch.full((n,), float(logit(np.float64(self.init_opacity)))),
            "color_logits": logit(torch.from_numpy(seeds.colors).float(), eps=0.02),
        }
        book = {
            "anchor": torch.full((n,), seeds.anchor, dtype=torch.int64),
            "born_dynamic": torch.from_numpy(seeds.born_dynamic.astype(bool)),
        }
        self._append(new, book)
        return n

    def _append(self, new: dict[str, torch.Tensor], book: dict[str, torch.Tensor]) -> None:
        n = next(iter(new.values())).shape[0]
        params = {name: torch.cat([getattr(self, name).detach(), new[name]], dim=0) for name in PARAM_NAMES}
        self._replace(params, lambda v: torch.cat([v, torch.zeros((n,) + v.shape[1:], dtype=v.dtype)], dim=0))
        defaults = {
            "anchor": torch.zeros(n, dtype=torch.int64), "born_dynamic": torch.zeros(n, dtype=torch.bool),
            "seen_static": torch.zeros(n, dtype=torch.int32), "seen_dynamic": torch.zeros(n, dtype=torch.int32),
            "seen_in_front": torch.zeros(n, dtype=torch.int32), "grad_accum": torch.zeros(n),
            "grad_count": torch.zeros(n, dtype=torch.int32), "hidden_streak": torch.zeros(n, dtype=torch.int32),
        }
        for name in BOOK_NAMES:
            setattr(self, name, torch.cat([getattr(self, name), book.get(name, defaults[name])], dim=0))

    def keep_only(self, keep: torch.Tensor) -> int:
        """Drop the Gaussians where `keep` (N,) bool is False; returns how many were removed."""
        removed = int((~keep).sum())
        if removed == 0:
            return 0
        params = {name: getattr(self, name).detach()[keep] for name in PARAM_NAMES}
        self._replace(params, lambda v: v[keep])
        for name in BOOK_NAMES:
            setattr(self, name, getattr(self, name)[keep])
        return removed

    def densify(self, grad_threshold: float, split_scale: float, max_gaussians: int,
                generator: torch.Generator, max_fraction: float = 1.0) -> tuple[int, int]:
        """3DGS-style densification from the accumulated mean-gradient norms (reset afterwards).

        Gaussians whose average gradient exceeds `grad_threshold` are cloned when small (largest axis below
        `split_scale` metres: under-reconstruction) or split in two, sampled inside the Gaussian with scales
        divided by 1.6, when large (over-reconstruction). At most `max_fraction` of the map grows per call (the
        hottest first), and never beyond `max_gaussians`. Returns (cloned, split).
        """
        n = len(self)
        if n == 0:
            return 0, 0
        avg = self.grad_accum / self.grad_count.clamp_min(1).float()
        self.grad_accum.zero_()
        self.grad_count.zero_()
        budget = max(0, min(max_gaussians - n, int(max_fraction * n)))
        hot = (avg > grad_threshold) & torch.isfinite(avg)
        if budget == 0 or not bool(hot.any()):
            return 0, 0
        big = torch.exp(self.log_scales.detach()).max(dim=-1).values > split_scale
        clone_idx = torch.nonzero(hot & ~big).flatten()
        split_idx = torch.nonzero(hot & big).flatten()
        # largest gradients first when the budget does not cover all
        clone_idx = clone_idx[torch.argsort(avg[clone_idx], descending=True)][:budget]
        split_idx = split_idx[torch.argsort(avg[split_idx], descending=True)][:max(0, budget - len(clone_idx))]
        p = {name: getattr(self, name).detach() for name in PARAM_NAMES}
        new = {name: [p[name][clone_idx]] for name in PARAM_NAMES}
        if len(split_idx):
            scales = torch.exp(p["log_scales"][split_idx])
            offsets = torch.randn(scales.shape, generator=generator) * scales
            R = _quat_to_matrix(torch.nn.functional.normalize(p["quats"][split_idx], dim=-1))
            new["means"].append(p["means"][split_idx] + torch.einsum("nij,nj->ni", R, offsets))
            shrunk = p["log_scales"][split_idx] - math.log(1.6)
            new["log_scales"].append(shrunk)
            for name in ("quats", "opacity_logits", "color_logits"):
                new[name].append(p[name][split_idx])
            # the split parent shrinks too; its twin is the appended copy
            with torch.no_grad():
                self.log_scales[split_idx] = shrunk
        new = {name: torch.cat(parts, dim=0) for name, parts in new.items()}
        src = torch.cat([clone_idx, split_idx])
        self._append(new, {"anchor": self.anchor[src].clone(), "born_dynamic": self.born_dynamic[src].clone(),
                           "seen_static": self.seen_static[src].clone(),
                           "seen_dynamic": self.seen_dynamic[src].clone(),
                           "seen_in_front": self.seen_in_front[src].clone()})
        return len(clone_idx), len(split_idx)

    def observe(self, K: np.ndarray, T_wc: np.ndarray, dynamic: np.ndarray, depth: np.ndarray | None,
                depth_tolerance: float = 0.1) -> int:
        """Count, for each Gaussian whose centre a keyframe sees, whether it lands on a static or a dynamic
        pixel of that keyframe's mask. K 3x3 and dynamic HxW bool at one resolution; depth HxW metres
        (0 = unknown) or None. A centre farther than the keyframe's depth by more than `depth_tolerance`
        (relative) is occluded there (e.g. static background behind a walking person) and not counted, so
        only Gaussians sitting *on* moving objects accumulate dynamic hits. A centre nearer than the depth of a
        static pixel by more than `depth_tolerance` floats in free space there (typically a ghost left where a
        moving object was, that the mask missed): counted in `seen_in_front`. Returns how many were seen."""
        if len(self) == 0:
            return 0
        ok, on_dynamic, in_front = self._classify(K, T_wc, dynamic, depth, depth_tolerance)
        self.seen_in_front += torch.from_numpy(in_front.astype(np.int32))
        self.seen_dynamic += torch.from_numpy(on_dynamic.astype(np.int32))
        self.seen_static += torch.from_numpy((ok & ~on_dynamic).astype(np.int32))
        return int(ok.sum())

    def _classify(self, K: np.ndarray, T_wc: np.ndarray, dynamic: np.ndarray, depth: np.ndarray | None,
                  depth_tolerance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each Gaussian's centre in one keyframe (arguments as `observe`) -> (seen, on_dynamic, in_front), (N,)
        bool each: seen in view and not occluded; seen on a dynamic pixel; seen floating in front of the static
        surface around its pixel."""
        h, w = dynamic.shape
        T_cw = np.linalg.inv(T_wc).astype(np.float32)
        pts = self.means.detach().numpy() @ T_cw[:3, :3].T + T_cw[:3, 3]
        z = pts[:, 2]
        ok = z > 1e-3
        zs = np.where(ok, z, 1.0)
        u = np.round(K[0, 0] * pts[:, 0] / zs + K[0, 2]).astype(np.int64)
        v = np.round(K[1, 1] * pts[:, 1] / zs + K[1, 2]).astype(np.int64)
        ok &= (u >= 0) & (u < w) & (v >= 0) & (v < h)
        uc, vc = np.clip(u, 0, w - 1), np.clip(v, 0, h - 1)
        in_front = np.zeros_like(ok)
        if depth is not None:
            d = depth[vc, uc]
            ok &= (d <= 0) | (z <= d * (1 + depth_tolerance))
            # the nearest surface around the pixel: a centre on a depth edge is not floating
            near = _min_filter3(depth)[vc, uc]
            in_front = ok & (near > 0) & (z < near * (1 - depth_tolerance)) & ~dynamic[vc, uc]
        return ok, ok & dynamic[vc, uc], in_front

    def carve(self, K: np.ndarray, views: list[tuple[np.ndarray, np.ndarray, np.ndarray]], depth_tolerance: float,
              ratio: float, min_hits: int) -> int:
        """Free-space carving over many keyframes at once: remove the Gaussians that float in front of the
        measured static surface in at least `min_hits` of `views` and in at least `ratio` of those that saw them
        on a static pixel. views: (T_wc 4x4, dynamic HxW bool, measured depth HxW metres) per keyframe, at K's
        resolution. Unlike `observe` + `prune` it counts every keyframe given, also those no optimisation step
        visited, and keeps no tally. Returns how many were removed."""
        if len(self) == 0 or not views:
            return 0
        seen_static = np.zeros(len(self), np.int32)
        floating = np.zeros(len(self), np.int32)
        for T_wc, dynamic, depth in views:
            ok, on_dynamic, in_front = self._classify(K, T_wc, dynamic, depth, depth_tolerance)
            seen_static += ok & ~on_dynamic
            floating += in_front
        ghost = (floating >= min_hits) & (floating >= ratio * np.maximum(seen_static, 1))
        return self.keep_only(torch.from_numpy(~ghost))

    def record_contribution(self, weights: torch.Tensor, in_view: torch.Tensor, min_weight: float) -> None:
        """Book one keyframe render: weights (N,) each Gaussian's total blending weight there (pixels), in_view (N,)
        bool whether it projected into the view at all. A Gaussian in view blended below `min_weight` extends its
        hidden streak; one blended at least that much resets it; one out of view keeps it."""
        with torch.no_grad():
            below = weights.detach() < min_weight
            self.hidden_streak = torch.where(
                in_view, torch.where(below, self.hidden_streak + 1, torch.zeros_like(self.hidden_streak)),
                self.hidden_streak)

    def prune(self, min_opacity: float, max_scale_m: float, dynamic_ratio: float,
              min_dynamic_hits: int, hidden_streak: int = 0) -> dict[str, int]:
        """Remove Gaussians that are nearly transparent (opacity < `min_opacity`), huge (largest axis >
        `max_scale_m`), born on a dynamic pixel, or seen on dynamic pixels consistently (at least
        `min_dynamic_hits` times and in at least `dynamic_ratio` of the keyframes that saw them), or floating in
        front of the observed static surface as consistently (free-space violations: ghosts), or hidden: below the
        contribution floor in the latest `hidden_streak` keyframe renders that had it in view (0 = never pruned
        for that; see `record_contribution`).
        Returns the count removed per reason (a Gaussian is counted under the first reason that applies)."""
        if len(self) == 0:
            return {"transparent": 0, "huge": 0, "born_dynamic": 0, "seen_dynamic": 0, "floater": 0, "hidden": 0}
        with torch.no_grad():
            transparent = torch.sigmoid(self.opacity_logits) < min_opacity
            huge = torch.exp(self.log_scales).max(dim=-1).values > max_scale_m
            seen = (self.seen_static + self.seen_dynamic).clamp_min(1).float()
            dynamic_seen = (self.seen_dynamic >= min_dynamic_hits) & (self.seen_dynamic / seen >= dynamic_ratio)
            floater = (self.seen_in_front >= min_dynamic_hits) & (self.seen_in_front / seen >= dynamic_ratio)
            hidden = (self.hidden_streak >= hidden_streak) if hidden_streak > 0 else \
                torch.zeros(len(self), dtype=torch.bool)
            reasons = {"transparent": transparent, "huge": huge, "born_dynamic": self.born_dynamic.clone(),
                       "seen_dynamic": dynamic_seen, "floater": floater, "hidden": hidden}
        counts, removed = {}, torch.zeros(len(self), dtype=torch.bool)
        for name, hit in reasons.items():
            counts[name] = int((hit & ~removed).sum())
            removed |= hit
        self.keep_only(~removed)
        return counts

    def transform_anchored(self, anchor: int, delta: np.ndarray) -> int:
        """Move the Gaussians anchored to keyframe `anchor` by the world transform `delta` (4x4), rotating
        their orientation with it (used when tracking refines that keyframe's pose). Returns how many."""
        sel = self.anchor == anchor
        count = int(sel.sum())
        if count == 0:
            return 0
        D = torch.from_numpy(np.asarray(delta, dtype=np.float32))
        with torch.no_grad():
            self.means[sel] = self.means[sel] @ D[:3, :3].T + D[:3, 3]
            q_delta = _matrix_to_quat(D[:3, :3])
            self.quats[sel] = _quat_multiply(q_delta.expand(count, 4), self.quats[sel])
        return count


def _min_filter3(depth: np.ndarray) -> np.ndarray:
    """HxW depth -> the smallest known depth in each 3x3 neighbourhood (0 where none is known)."""
    import cv2

    known = np.where(depth > 0, depth, np.inf).astype(np.float32)
    near = cv2.erode(known, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_REPLICATE)
    return np.where(np.isfinite(near), near, 0.0)


def _quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """(N,4) unit wxyz -> (N,3,3)."""
    w, x, y, z = q.unbind(-1)
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], dim=-1).reshape(q.shape[:-1] + (3, 3))


def _matrix_to_quat(R: torch.Tensor) -> torch.Tensor:
    """3x3 rotation -> (4,) unit wxyz."""
    from dy3dgs.geometry import rotation_to_quat

    qx, qy, qz, qw = rotation_to_quat(R.double().numpy())
    return torch.tensor([qw, qx, qy, qz], dtype=torch.float32)


def _quat_multiply(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Hamilton product of (N,4) wxyz quaternions a * b (apply b, then a)."""
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], dim=-1)
