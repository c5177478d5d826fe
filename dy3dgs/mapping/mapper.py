"""The mapper: keeps the Gaussian map of the static scene up to date from the tracker's keyframes.

For each new keyframe it seeds Gaussians on static pixels the map does not explain yet, then optimises a window
of the latest keyframes for `iterations` Adam steps of the rendering loss (each step renders the newest keyframe,
random others of the window and, optionally, random older ones so the map does not forget), densifies, and
prunes (transparent, huge, born on or consistently seen on dynamic pixels).

Speed note: on a loaded shared CPU, torch's and OpenMP's worker threads wait on each other in every small op;
one torch thread (`torch_threads: 1`, process-wide) made a keyframe about 3x faster here (results/mapping/).

Two modes: `concurrent=True` runs this in a worker thread beside tracking (the paper's design; `add_keyframe`
returns at once) and `concurrent=False` runs it inline and deterministically (tests, debugging). Concurrent, the
mapper follows tracking (`keep_up`): a keyframe's optimisation ends early once a newer keyframe waits, so every
keyframe gets the steps the keyframe interval pays for, and the run does not wait for a backlog at its end. Readers
(`render`, `render_depth`) use the last published copy of the map, so they never wait for an optimisation step
and are safe to call from the tracking thread. A non-finite loss, gradient or parameter is caught, logged and
recovered from: the map goes back to its last good state and the learning rates are lowered.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass, fields

import cv2
import numpy as np
import torch

from dy3dgs.errors import ConfigError
from dy3dgs.mapping.gaussians import GaussianMap, seeds_from_depth
from dy3dgs.types import Intrinsics

log = logging.getLogger(__name__)


@dataclass
class Keyframe:
    """A keyframe as the tracker hands it over: rgb HxWx3 uint8, depth HxW float32 metres (its estimate,
    0 = unknown; None when it has none), dynamic_mask HxW bool (True = dynamic), T_wc 4x4 camera-to-world;
    depth_measured False when the depth is the tracker's own map read back (`depth=map`), not an observation."""

    index: int
    timestamp: float
    rgb: np.ndarray
    depth: np.ndarray | None
    dynamic_mask: np.ndarray
    T_wc: np.ndarray
    depth_measured: bool = True


@dataclass
class MappingSummary:
    """mapping_ms_per_kf: mean wall time to integrate one optimised keyframe (seed, optimise, densify, prune);
    keyframes: keyframes integrated; gaussians: map size at the end; nan_recoveries: times the optimisation
    went non-finite and was rolled back; optimised_keyframes: keyframes followed by an optimisation (fewer than
    `keyframes` when a concurrent backlog was coalesced)."""

    mapping_ms_per_kf: float
    keyframes: int
    gaussians: int
    nan_recoveries: int
    optimised_keyframes: int = 0


@dataclass
class _MappingView:
    """A keyframe at mapping resolution, as torch tensors: rgb (H,W,3) [0,1], depth (H,W) the depth loss's target
    (0 = none), dynamic (H,W) bool, viewmat (4,4) world-to-camera, K (3,3); plus the numpy originals needed for
    seeding and observation (depth_np: the keyframe's depth, also where it is no loss target). `coarse` is the
    same view at `past_view_scale` of the mapping resolution (None at scale 1), for the steps that render it as
    a past view."""

    index: int
    rgb: torch.Tensor
    depth: torch.Tensor
    dynamic: torch.Tensor
    viewmat: torch.Tensor
    K: torch.Tensor
    T_wc: np.ndarray
    rgb_u8: np.ndarray
    depth_np: np.ndarray
    dynamic_np: np.ndarray
    coarse: "_CoarseView | None" = None
    depth_measured: bool = False  # depth_np observes the frame (sensor, network), not the tracker's map


@dataclass
class _CoarseView:
    """A keyframe's loss targets at a reduced mapping resolution (h, w): rgb (h,w,3) [0,1] (area mean), depth
    (h,w) (nearest: 0 stays unknown, no mixing across depth edges), dynamic (h,w) bool (dynamic where any full
    pixel under it is), K (3,3) in the renderer's convention."""

    rgb: torch.Tensor
    depth: torch.Tensor
    dynamic: torch.Tensor
    K: torch.Tensor


@dataclass(frozen=True)
class MappingSettings:
    """The mapper's settings (conf/mapping/default.yaml holds the same fields, each with a comment)."""

    concurrent: bool = True  # worker thread beside tracking (False: inline and deterministic)
    iterations: int = 12  # Adam steps per new keyframe
    window: int = 4  # latest keyframes optimised together
    views_per_iteration: int = 1  # views per step: newest + random others of the window (0 = all; 1: alternate)
    past_views: int = 1  # random keyframes older than the window added per step ...
    past_view_scale: float = 1.0  # ... rendered at this fraction of the mapping resolution (1 = full)
    resolution: tuple | list | None = (320, 240)  # mapping [width, height]; None = the frames' own
    seed_stride: int = 2  # new Gaussians on every n-th pixel (per axis) of unexplained static pixels
    seed_size: float = 0.5  # sigma of a new Gaussian in units of the seed spacing at its depth
    seed_alpha_threshold: float = 0.5  # unexplained: rendered alpha below this ...
    seed_depth_margin: float = 0.3  # ... or the keyframe surface this much (relative) in front of the map's
    dynamic_aware: bool | None = None  # seed static pixels only, prune on moving objects (None: as the loss says)
    mask_dilate_px: int = 1  # grow keyframe dynamic masks by this many mapping pixels ...
    mask_dilate_px_measured_depth: int | None = 6  # ... or this many where the keyframe's depth is measured
    seed_dynamic: bool = False  # also seed dynamic pixels, flagged born_dynamic and pruned (depth = infinity)
    fallback_depth_m: float = 2.0  # seed depth at finish for a keyframe without depth where the map renders none
    init_opacity: float = 0.8  # opacity of new Gaussians
    lr_means: float = 3e-3  # Adam learning rates ...
    lr_log_scales: float = 1e-2
    lr_quats: float = 2e-3
    lr_opacity: float = 0.1
    lr_colors: float = 0.05
    densify_grad_threshold: float = 8e-4  # clone/split above this mean position-gradient norm ...
    densify_max_fraction: float = 0.05  # ... growing the map by at most this share per keyframe
    densify_split_ratio: float = 0.02  # split (not clone) above this times the median scene depth
    max_gaussians: int = 50000  # hard cap on the map size
    prune_min_opacity: float = 0.02  # prune more transparent Gaussians
    prune_scale_ratio: float = 0.3  # prune Gaussians larger than this times the median scene depth
    prune_dynamic_ratio: float = 0.6  # prune when seen on dynamic pixels / floating in this share of views ...
    prune_min_dynamic_hits: int = 2  # ... and at least this many times
    prune_min_contribution_px: float = 0.0  # prune hidden Gaussians: total blending weight below this (pixels) ...
    prune_hidden_streak: int = 2  # ... in each of the latest this many keyframe renders that had them in view
    occlusion_tolerance: float = 0.1  # relative depth margin for occluded / floating
    nan_lr_factor: float = 0.5  # learning rates times this after each non-finite recovery
    final_iterations: int = 0  # extra steps over all keyframes at finish()
    fill_holes_at_finish: bool = True  # at finish(), seed every keyframe's still-unexplained static pixels
    carve_at_finish: bool = True  # ... then remove Gaussians floating in front of measured static surfaces in the
    #                              keyframes (free-space carving over all of them; dynamic-aware maps only)
    coalesce_backlog: bool = True  # concurrent: keyframes queued behind newer ones only become views
    keep_up: bool = True  # concurrent: a keyframe's optimisation ends early once a newer keyframe waits or the run
    #                       is finishing (`_should_yield`): the mapper follows tracking instead of falling behind
    keep_up_min_iterations: int = 6  # ... the fewest steps a keyframe gets before it yields to a newer one
    train_crop: tuple | list | None = None  # [width, height] random crop rendered per step (None: whole view)
    error_weighted_views: bool = True  # pick window / past views with probability ~ their last loss
    exposure_compensation: bool = False  # per-keyframe affine colour (gain, bias per channel) in the loss
    depth_loss_on_map_depth: bool = False  # the depth term L_d also where a keyframe's depth is the tracker's map
    lr_exposure: float = 0.01  # Adam learning rate of the per-keyframe gains (log) and biases
    torch_threads: int | None = 1  # torch.set_num_threads for the process (None: leave it)
    seed: int = 0  # random view picks and splits

    def __post_init__(self) -> None:
        if self.window < 1 or self.iterations < 0:
            raise ConfigError(f"mapping.window={self.window} must be >= 1 and mapping.iterations={self.iterations} "
                              ">= 0")
        if self.resolution is not None and (len(self.resolution) != 2 or min(self.resolution) < 8):
            raise ConfigError(f"mapping.resolution={list(self.resolution)} must be [width, height] in pixels, "
                              "or null")
        if self.train_crop is not None and (len(self.train_crop) != 2 or min(self.train_crop) < 8):
            raise ConfigError(f"mapping.train_crop={list(self.train_crop)} must be [width, height] in pixels, "
                              "or null")
        if not 0.0 < float(self.past_view_scale) <= 1.0:
            raise ConfigError(f"mapping.past_view_scale={self.past_view_scale} must be in (0, 1] (1 = past views at "
                              "the full mapping resolution)")
        if self.keep_up_min_iterations < 0:
            raise ConfigError(f"mapping.keep_up_min_iterations={self.keep_up_min_iterations} must be >= 0")
        if self.seed_stride < 1 or self.seed_size <= 0:
            raise ConfigError(f"mapping.seed_stride={self.seed_stride} must be >= 1 and mapping.seed_size="
                              f"{self.seed_size} > 0")


class Mapper:
    """Gaussian map optimisation from keyframes; see the module docstring.

    `Mapper(intrinsics, renderer, loss, **settings)`: renderer a `Renderer` (gsplat-style `rasterize`), loss a
    `RenderLoss`, settings the fields of `MappingSettings` (conf/mapping/default.yaml).
    """

    def __init__(self, intrinsics: Intrinsics, renderer, loss, **settings) -> None:
        known = {f.name for f in fields(MappingSettings)}
        unknown = sorted(set(settings) - known)
        if unknown:
            raise ConfigError(f"mapping has no option {unknown[0]!r}; its options are: {', '.join(sorted(known))}")
        self.cfg = cfg = MappingSettings(**settings)
        if cfg.torch_threads is not None and cfg.torch_threads != torch.get_num_threads():
            # process-wide: with mapping beside tracking on a small CPU, one core each beats both fighting over
            # two (torch's thread pools spin-wait on each other; 3x slower per keyframe here with 2 threads)
            torch.set_num_threads(int(cfg.torch_threads))
        self.intrinsics = intrinsics.undistorted()
        width, height = (int(v) for v in cfg.resolution) if cfg.resolution is not None else (intrinsics.width,
                                                                                               intrinsics.height)
        self.map_intrinsics = self.intrinsics.resized(width, height)
        self.renderer, self.loss = renderer, loss
        self.concurrent = cfg.concurrent
        # Dynamic awareness (seed only static pixels, prune Gaussians on moving objects) follows the loss unless
        # set: loss=uniform then ablates the whole dynamic handling of the map, not just its loss weights.
        self.dynamic_aware = bool(getattr(loss, "uses_dynamic_mask", True)) if cfg.dynamic_aware is None \
            else cfg.dynamic_aware
        self.gaussians = GaussianMap({"means": cfg.lr_means, "log_scales": cfg.lr_log_scales,
                                      "quats": cfg.lr_quats, "opacity_logits": cfg.lr_opacity,
                                      "color_logits": cfg.lr_colors}, init_opacity=cfg.init_opacity)
        self._generator = torch.Generator().manual_seed(cfg.seed)
        self._rng = np.random.default_rng(cfg.seed)
        self._views: list[_MappingView] = []
        # last photometric loss of each view (index into _views), for error-weighted view picks; new views start
        # high so they are visited first
        self._view_loss: list[float] = []
        # per-keyframe exposure (log-gain, bias) per channel, (2,3) each, optimised beside the map; the first
        # keyframe's stays the identity, so the map's colours keep that keyframe's exposure as their reference
        self._exposure: list[torch.Tensor] = []
        self._exposure_optimizer: torch.optim.Adam | None = None
        self._kf_ms: list[float] = []
        self.optimised_keyframes = 0
        self.nan_recoveries = 0
        self.prune_counts: dict[str, int] = {}
        self.loss_history: list[float] = []
        self._published: dict[str, torch.Tensor] | None = None
        self._state_lock = threading.RLock()  # guards the map and the keyframe list against pose updates
        self._summary: MappingSummary | None = None
        self._error: BaseException | None = None
        self._queue: queue.Queue = queue.Queue()
        self._worker: threading.Thread | None = None
        self._finishing = threading.Event()  # set by finish(): tracking has ended (see _should_yield)
        self._warm_up()
        if cfg.concurrent:
            self._worker = threading.Thread(target=self._work, name="dy3dgs-mapper", daemon=True)
            self._worker.start()

    # --- what the pipeline calls ---------------------------------------------------------------------------
    def add_keyframe(self, kf: Keyframe) -> None:
        """Integrate a keyframe: queued for the worker (concurrent) or done now (sync)."""
        self._raise_worker_error()
        if self._summary is not None:
            raise RuntimeError("Mapper.add_keyframe after finish()")
        if self.concurrent:
            self._queue.put(("keyframe", kf))
        else:
            self._integrate(kf)

    def update_poses(self, poses: dict[int, np.ndarray]) -> None:
        """Replace keyframe poses (keyframe index -> refined T_wc 4x4); Gaussians anchored to a moved keyframe
        move with it. Applied in order with the keyframes (after those already queued); after finish(), at once."""
        self._raise_worker_error()
        poses = {int(k): np.array(v, dtype=np.float64) for k, v in poses.items()}
        if self.concurrent and self._summary is None:
            self._queue.put(("poses", poses))
        else:
            self._apply_poses(poses)

    def render(self, T_wc: np.ndarray, intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The map seen from `T_wc` with `intrinsics` -> (rgb HxWx3 uint8, depth HxW float32 metres (expected
        depth D / alpha; 0 where alpha < 0.5), alpha HxW float32)."""
        h, w = intrinsics.height, intrinsics.width
        snapshot = self._published
        if snapshot is None or snapshot["means"].shape[0] == 0:
            return np.zeros((h, w, 3), np.uint8), np.zeros((h, w), np.float32), np.zeros((h, w), np.float32)
        rgb, depth, alpha = self._render_snapshot(snapshot, T_wc, intrinsics)
        return (np.clip(rgb * 255.0 + 0.5, 0, 255).astype(np.uint8), depth, alpha)

    def render_depth(self, T_wc: np.ndarray, intrinsics: Intrinsics) -> np.ndarray | None:
        """Map depth at `T_wc` for `depth=map` (HxW float32 metres at `intrinsics`' size, 0 = unknown), or None
        while the map is empty. Rendered at no more than the mapping resolution and upsampled (nearest), so it
        stays cheap for the tracker. Thread-safe: reads the last published map."""
        snapshot = self._published
        if snapshot is None or snapshot["means"].shape[0] == 0:
            return None
        mw, mh = self.map_intrinsics.width, self.map_intrinsics.height
        small = intrinsics if intrinsics.width <= mw else intrinsics.resized(mw, round(intrinsics.height * mw
                                                                                       / intrinsics.width))
        _, depth, _ = self._render_snapshot(snapshot, T_wc, small)
        if (small.width, small.height) != (intrinsics.width, intrinsics.height):
            depth = cv2.resize(depth, (intrinsics.width, intrinsics.height), interpolation=cv2.INTER_NEAREST)
        return depth

    def finish(self) -> MappingSummary:
        """Wait for queued keyframes, run `final_iterations` over all keyframes, and summarise (idempotent)."""
        if self._summary is not None:
            return self._summary
        if self._worker is not None:
            self._finishing.set()
            self._queue.put(("stop", None))
            self._worker.join()
        self._raise_worker_error()
        if self.cfg.fill_holes_at_finish and self._views:
            # A concurrent mapper that falls behind optimises only some keyframes (the backlog is coalesced),
            # and only those are seeded: static pixels that no optimised keyframe saw (e.g. behind a person
            # there) stay empty and render black. Seeding them from every keyframe's own colour and depth now
            # fills those holes with unrefined Gaussians, one render per keyframe, no optimisation.
            with self._state_lock:
                for view in self._views:
                    # no pruning follows: never seed what it would prune
                    self._seed(view, include_dynamic=False, guess_depth=True)
                self._publish()
        if self.cfg.carve_at_finish and self.dynamic_aware and self._views:
            self._carve()
        if self.cfg.final_iterations > 0 and self._views:
            with self._state_lock:
                self._optimise(self.cfg.final_iterations, list(range(len(self._views))))
                self._publish()
        self._summary = MappingSummary(
            mapping_ms_per_kf=float(np.mean(self._kf_ms)) if self._kf_ms else 0.0,
            keyframes=len(self._views), gaussians=len(self.gaussians), nan_recoveries=self.nan_recoveries,
            optimised_keyframes=self.optimised_keyframes)
        return self._summary

    def _carve(self) -> None:
        """Free-space carving at finish over every keyframe with a measured depth (sensor, network): a person's
        pixel the mask missed is seeded at the person's depth and floats in front of the static scene in every
        other view; the hole fill seeds such pixels of every keyframe at once and no optimisation or pruning
        follows, so those ghosts stood in the final map in a trail along the person's path. A Gaussian floating
        in front of the measured static surface in `prune_min_dynamic_hits` keyframes and `prune_dynamic_ratio`
        of those that saw it is removed (the same rule as the per-keyframe floater pruning, over all keyframes,
        also those no step optimised). The tracker's map depth is no measurement: with it nothing is carved."""
        views = [(v.T_wc, v.dynamic_np, v.depth_np) for v in self._views if v.depth_measured]
        with self._state_lock:
            removed = self.gaussians.carve(self.map_intrinsics.K, views, self.cfg.occlusion_tolerance,
                                           self.cfg.prune_dynamic_ratio, self.cfg.prune_min_dynamic_hits)
            self.prune_counts["carved"] = self.prune_counts.get("carved", 0) + removed
            self._publish()

    def keyframe_poses(self) -> dict[int, np.ndarray]:
        """Keyframe index -> the T_wc the map currently uses."""
        with self._state_lock:
            return {v.index: v.T_wc.copy() for v in self._views}

    def export_ply(self, path) -> None:
        """Write the map as a standard 3DGS PLY (see `dy3dgs.mapping.ply`)."""
        from dy3dgs.mapping.ply import write_ply

        with self._state_lock:
            write_ply(path, self.gaussians)

    # --- the worker ----------------------------------------------------------------------------------------
    def _work(self) -> None:
        try:
            while True:
                kind, payload = self._queue.get()
                if kind == "stop":
                    return
                if kind == "keyframe":
                    # with newer keyframes already waiting, only keep this one as a view: the optimisation after
                    # the newest trains on it (it is in that window), and mapping never falls behind tracking
                    backlog = self.cfg.coalesce_backlog and self._keyframe_waiting()
                    self._integrate(payload, optimise=not backlog)
                else:
                    self._apply_poses(payload)
        except BaseException as error:  # surfaced in the caller's thread by the next call
            log.exception("mapper worker failed")
            self._error = error

    def _keyframe_waiting(self) -> bool:
        with self._queue.mutex:  # a peek: Queue has no public one
            return any(kind == "keyframe" for kind, _ in self._queue.queue)

    def _raise_worker_error(self) -> None:
        if self._error is not None:
            raise RuntimeError(f"the mapping worker failed: {self._error!r}") from self._error

    # --- one keyframe ----------------------------------------------------------------------------------------
    def _integrate(self, kf: Keyframe, optimise: bool = True) -> None:
        """Seed, optimise, densify and prune for one keyframe; `optimise=False` (a backlog) only keeps it as a
        view that later windows train on: seeds that no step would refine only blot the map."""
        start = time.perf_counter()
        with self._state_lock:
            view = self._mapping_view(kf)
            self._views.append(view)
            self._view_loss.append(max(self._view_loss, default=1.0))
            self._add_exposure()
            if optimise or not len(self.gaussians):
                self._seed(view, measure_contribution=optimise and self.cfg.prune_min_contribution_px > 0)
            if optimise:
                newest = len(self._views) - 1
                window = list(range(max(0, newest - self.cfg.window + 1), newest + 1))
                self._optimise(self.cfg.iterations, window, may_yield=True)
                self._densify_and_prune(view)
                self.optimised_keyframes += 1
            self._publish()
        if optimise:  # the speed figure is what a mapped keyframe costs; a coalesced one costs almost nothing
            self._kf_ms.append((time.perf_counter() - start) * 1000.0)

    def _mapping_view(self, kf: Keyframe) -> _MappingView:
        w, h = self.map_intrinsics.width, self.map_intrinsics.height
        rgb = kf.rgb if kf.rgb.shape[:2] == (h, w) else cv2.resize(kf.rgb, (w, h), interpolation=cv2.INTER_AREA)
        depth = kf.depth if kf.depth is not None else np.zeros(kf.rgb.shape[:2], np.float32)
        depth = np.nan_to_num(depth.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0)
        if depth.shape != (h, w):
            depth = cv2.resize(depth, (w, h), interpolation=cv2.INTER_NEAREST)
        mask = kf.dynamic_mask.astype(np.uint8)
        if mask.shape != (h, w):
            # INTER_AREA then > 0: a mapping pixel is dynamic if any frame pixel under it is
            mask = cv2.resize(mask * 255, (w, h), interpolation=cv2.INTER_AREA) > 0
        mask = mask.astype(bool)
        grow = self.cfg.mask_dilate_px
        if kf.depth_measured and self.cfg.mask_dilate_px_measured_depth is not None:
            # with a measured depth a missed pixel of a person is seeded at the person's depth and floats in front
            # of the static scene in every later view; with the tracker's map depth it lands on the background
            # (results/mapping/diagnosis.md, rgbd_mask_dilation.md)
            grow = self.cfg.mask_dilate_px_measured_depth
        if grow > 0:
            # estimated masks miss object rims; a rim mapped as static is a ghost outline in every later view
            size = 2 * grow + 1
            mask = cv2.dilate(mask.astype(np.uint8), np.ones((size, size), np.uint8)).astype(bool)
        T_wc = np.array(kf.T_wc, dtype=np.float64)
        # The tracker's map depth (monocular `depth=map`) is its triangulated points splatted and interpolated over
        # up to ~16 px: seeds may start on it, but as L_d's target it pulls every Gaussian onto the interpolation
        # (held-out PSNR 1.1-2.0 dB lower on six tuning runs, results/mapping/depth_loss.md). L_d needs a measured
        # depth: a sensor's, or a depth network's (the paper's monocular choice, `depth=learned`).
        supervise_depth = kf.depth_measured or self.cfg.depth_loss_on_map_depth
        target = depth if supervise_depth else np.zeros_like(depth)
        return _MappingView(
            index=kf.index, rgb=torch.from_numpy(rgb.astype(np.float32) / 255.0),
            depth=torch.from_numpy(target), dynamic=torch.from_numpy(mask),
            viewmat=torch.from_numpy(np.linalg.inv(T_wc).astype(np.float32)),
            K=_renderer_K(self.map_intrinsics), T_wc=T_wc,
            rgb_u8=rgb, depth_np=depth, dynamic_np=mask, coarse=self._coarse_view(rgb, target, mask),
            depth_measured=bool(kf.depth_measured))

    def _coarse_view(self, rgb: np.ndarray, depth_target: np.ndarray, mask: np.ndarray) -> _CoarseView | None:
        """A view's targets at `past_view_scale` of the mapping resolution (None at 1). Arguments at the mapping
        resolution: rgb HxWx3 uint8, depth_target HxW metres (0 = none), mask HxW bool."""
        scale = float(self.cfg.past_view_scale)
        if scale >= 1.0:
            return None
        W, H = self.map_intrinsics.width, self.map_intrinsics.height
        w, h = max(8, round(W * scale)), max(8, round(H * scale))
        small_rgb = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA)
        small_depth = cv2.resize(depth_target, (w, h), interpolation=cv2.INTER_NEAREST)
        small_mask = cv2.resize(mask.astype(np.uint8) * 255, (w, h), interpolation=cv2.INTER_AREA) > 0
        return _CoarseView(rgb=torch.from_numpy(small_rgb.astype(np.float32) / 255.0),
                           depth=torch.from_numpy(np.ascontiguousarray(small_depth)),
                           dynamic=torch.from_numpy(small_mask), K=_renderer_K(self.map_intrinsics.resized(w, h)))

    def _seed(self, view: _MappingView, include_dynamic: bool | None = None,
              measure_contribution: bool = False, guess_depth: bool = False) -> None:
        """Add Gaussians where the map does not explain the keyframe yet: low rendered alpha, or a keyframe
        surface clearly in front of the rendered one (something new appeared). include_dynamic: seed (and flag)
        dynamic pixels too; None = `seed_dynamic`. measure_contribution: the render that decides this also books
        each Gaussian's blending weight in the view (`GaussianMap.record_contribution`), for pruning hidden ones."""
        room = max(0, self.cfg.max_gaussians - len(self.gaussians))  # the seeds are cut to this many
        if room == 0 and not measure_contribution:
            # a full map takes no seeds: skip the render that would pick them. A full run reaches the cap within
            # its first keyframes, and the hole fill at finish() would render every keyframe for nothing.
            return
        depth = view.depth_np
        rendered = None
        if len(self.gaussians):
            rendered = self._render_contribution(view) if measure_contribution else self._render_live(view)
        if (depth > 0).mean() < 0.01:
            # no depth at all (a monocular start: the tracker has no map yet): use the map's own depth; with no map
            # either, seed nothing while the run goes on (a fronto-parallel guess made a 2 m plane of the whole
            # first keyframe, a share of the map's budget in the wrong place); the hole fill at finish seeds it
            # from the map, or from the guess when no keyframe ever had depth (`guess_depth`)
            map_depth = rendered[1] if rendered is not None else np.zeros_like(depth)
            if not (map_depth > 0).any() and not guess_depth:
                return
            depth = np.where(map_depth > 0, map_depth, self.cfg.fallback_depth_m).astype(np.float32)
        where = None
        if rendered is not None:
            _, rendered_depth, alpha = rendered
            margin = self.cfg.seed_depth_margin * depth
            in_front = (depth > 0) & (rendered_depth > 0) & (rendered_depth - depth > margin)
            where = (alpha < self.cfg.seed_alpha_threshold) | in_front
        # a mask-blind map sees no dynamic pixels; an aware one skips them, or seeds and flags them (the paper's
        # "depth set to infinity": pruned after this keyframe's optimisation)
        dynamic = view.dynamic_np if self.dynamic_aware else np.zeros_like(view.dynamic_np)
        seeds = seeds_from_depth(view.rgb_u8, depth, dynamic, self.map_intrinsics.K, view.T_wc,
                                 anchor=view.index, stride=self.cfg.seed_stride, where=where,
                                 include_dynamic=self.cfg.seed_dynamic if include_dynamic is None
                                 else include_dynamic, size=self.cfg.seed_size)
        if len(seeds) > room:
            pick = np.sort(self._rng.choice(len(seeds), size=room, replace=False))
            seeds.means, seeds.radii = seeds.means[pick], seeds.radii[pick]
            seeds.colors, seeds.born_dynamic = seeds.colors[pick], seeds.born_dynamic[pick]
        self.gaussians.add(seeds)

    def _pick_views(self, window: list[int], step: int) -> tuple[list[int], list[int]]:
        """Keyframes to render at optimisation step `step`, as (window views, past views): the newest plus random
        others of the window, up to `views_per_iteration` (0 = all); with one view per step, the newest on even
        steps and a random other window keyframe on odd ones, so the whole window is still optimised. Past views:
        `past_views` random keyframes older than the window."""
        newest, rest = window[-1], window[:-1]
        count = len(window) if self.cfg.views_per_iteration <= 0 else min(self.cfg.views_per_iteration, len(window))
        if count == 1 and rest and step % 2 == 1:
            chosen = list(self._choose(rest, 1))
        else:
            chosen = [newest] + list(self._choose(rest, count - 1))
        older = window[0]
        past = []
        if self.cfg.past_views > 0 and older > 0:
            past = list(self._choose(list(range(older)), min(self.cfg.past_views, older)))
        return [int(i) for i in chosen], [int(i) for i in past]

    def _choose(self, candidates: list[int], count: int) -> list[int]:
        """`count` distinct views of `candidates`: uniformly, or (error_weighted_views) with probability
        proportional to each view's last loss, so steps go where the map is worst."""
        if count <= 0 or not candidates:
            return []
        p = None
        if self.cfg.error_weighted_views:
            weights = np.array([self._view_loss[i] for i in candidates], dtype=np.float64)
            if np.all(np.isfinite(weights)) and weights.sum() > 0:
                p = weights / weights.sum()
        return list(self._rng.choice(candidates, size=count, replace=False, p=p))

    def _add_exposure(self) -> None:
        """A new keyframe's exposure parameters (identity), and a fresh optimiser over all of them (Adam state
        of the old ones is kept)."""
        if not self.cfg.exposure_compensation:
            return
        self._exposure.append(torch.zeros(2, 3, requires_grad=len(self._exposure) > 0))
        trainable = [e for e in self._exposure if e.requires_grad]
        old = self._exposure_optimizer.state if self._exposure_optimizer is not None else {}
        if trainable:
            self._exposure_optimizer = torch.optim.Adam(trainable, lr=self.cfg.lr_exposure)
            for e in trainable:
                if e in old:
                    self._exposure_optimizer.state[e] = old[e]

    def _exposed(self, rgb: torch.Tensor, view_number: int) -> torch.Tensor:
        """(H,W,3) render -> as keyframe `view_number`'s camera exposed it: rgb * exp(log_gain) + bias."""
        if not self.cfg.exposure_compensation:
            return rgb
        e = self._exposure[view_number]
        return rgb * torch.exp(e[0]) + e[1]

    def _crop_for(self, view: _MappingView) -> tuple[int, int, int, int]:
        """(x0, y0, width, height) of this step's training crop of a view (the whole view without train_crop)."""
        W, H = self.map_intrinsics.width, self.map_intrinsics.height
        if self.cfg.train_crop is None:
            return 0, 0, W, H
        cw, ch = min(int(self.cfg.train_crop[0]), W), min(int(self.cfg.train_crop[1]), H)
        return int(self._rng.integers(W - cw + 1)), int(self._rng.integers(H - ch + 1)), cw, ch

    def _optimise(self, iterations: int, window: list[int], may_yield: bool = False) -> None:
        """`iterations` Adam steps over the views `window` (indices into the keyframe list); may_yield: a
        keyframe's optimisation, which `keep_up` may end early (`_should_yield`)."""
        if len(self.gaussians) == 0 or iterations == 0:
            return
        good = self.gaussians.snapshot()
        after_tracking = self._finishing.is_set()  # begun once tracking had ended (the run's last keyframe)
        for step in range(iterations):
            recent, past = self._pick_views(window, step)
            g = self.gaussians.activated()
            if past and self.cfg.past_view_scale < 1.0:
                # past views only keep the map from forgetting: at scale s they cost about s^2 of a full view
                losses = self._window_view_losses(g, recent) + self._coarse_view_losses(g, past)
            else:
                losses = self._window_view_losses(g, recent + past)
            total = sum(losses) / len(losses)
            if not bool(torch.isfinite(total)):
                good = self._recover(good, "loss")
                continue
            total.backward()
            grads_ok = self.gaussians.all_finite(grads=True)
            if not grads_ok:
                self.gaussians.optimizer.zero_grad(set_to_none=True)
                self._zero_exposure_grads()
                good = self._recover(good, "gradient")
                continue
            self.gaussians.step()
            self._step_exposure()
            if not self.gaussians.all_finite():
                good = self._recover(good, "parameter")
                continue
            self.loss_history.append(float(total.detach()))
            if may_yield and self._should_yield(step + 1, after_tracking):
                break

    def _window_view_losses(self, g: dict[str, torch.Tensor], picks: list[int]) -> list[torch.Tensor]:
        """One rasterize call over the views `picks` at the mapping resolution (or this step's training crops)
        -> their losses (scalar tensors), each also booked as the view's last loss."""
        views = [self._views[i] for i in picks]
        # Every view of a call is rendered at one crop size (the rasterizer takes one image size); a crop is the
        # same camera with its principal point moved, so its pixels are the full view's pixels.
        crops = [self._crop_for(v) for v in views]
        width, height = crops[0][2], crops[0][3]
        Ks = []
        for v, (x0, y0, _, _) in zip(views, crops):
            K = v.K.clone()
            K[0, 2] -= x0
            K[1, 2] -= y0
            Ks.append(K)
        targets = []
        for view, (x0, y0, _, _) in zip(views, crops):
            rows, cols = slice(y0, y0 + height), slice(x0, x0 + width)
            targets.append((view.rgb[rows, cols], view.depth[rows, cols], view.dynamic[rows, cols]))
        return self._render_losses(g, picks, torch.stack([v.viewmat for v in views]), torch.stack(Ks), width, height,
                                   targets)

    def _coarse_view_losses(self, g: dict[str, torch.Tensor], picks: list[int]) -> list[torch.Tensor]:
        """Like `_window_view_losses`, the whole views at `past_view_scale` of the mapping resolution."""
        coarse = [self._views[i].coarse for i in picks]
        height, width = coarse[0].dynamic.shape
        return self._render_losses(g, picks, torch.stack([self._views[i].viewmat for i in picks]),
                                   torch.stack([c.K for c in coarse]), width, height,
                                   [(c.rgb, c.depth, c.dynamic) for c in coarse])

    def _render_losses(self, g: dict[str, torch.Tensor], picks: list[int], viewmats: torch.Tensor, Ks: torch.Tensor,
                       width: int, height: int, targets: list[tuple]) -> list[torch.Tensor]:
        """One rasterize call of the views `picks` (viewmats (C,4,4), Ks (C,3,3), width x height) -> each view's
        loss against its (rgb (h,w,3), depth (h,w), dynamic (h,w)) targets, booked as its last loss
        (error_weighted_views)."""
        colors, alphas, _ = self.renderer.rasterize(g["means"], g["quats"], g["scales"], g["opacities"], g["colors"],
                                                    viewmats, Ks, width, height, render_mode="RGB+D")
        losses = []
        for c, (number, (rgb, depth, dynamic)) in enumerate(zip(picks, targets)):
            loss, _ = self.loss(self._exposed(colors[c, ..., :3], number), colors[c, ..., 3], alphas[c, ..., 0], rgb,
                                depth, dynamic)
            self._view_loss[number] = float(loss.detach())
            losses.append(loss)
        return losses

    def _should_yield(self, steps_done: int, after_tracking: bool) -> bool:
        """keep_up: whether a keyframe's optimisation should end after `steps_done` steps. Tracking does not wait
        for the map, so a mapper that spends a fixed number of steps on each keyframe falls behind: it then
        optimises only some keyframes (coalesce_backlog) and keeps the run waiting at its end. With keep_up it
        yields once a newer keyframe waits (after keep_up_min_iterations steps), and when finish() is called:
        at once if the optimisation was running while tracking went on, after keep_up_min_iterations steps for
        the run's last keyframe (begun after tracking ended: `after_tracking`), which no later keyframe covers."""
        if not (self.concurrent and self.cfg.keep_up):
            return False
        if self._finishing.is_set() and not after_tracking:
            return True
        return steps_done >= self.cfg.keep_up_min_iterations and (self._finishing.is_set()
                                                                   or self._keyframe_waiting())

    def _step_exposure(self) -> None:
        if self._exposure_optimizer is None:
            return
        if all(e.grad is None or bool(torch.isfinite(e.grad).all()) for e in self._exposure):
            self._exposure_optimizer.step()
        self._zero_exposure_grads()

    def _zero_exposure_grads(self) -> None:
        if self._exposure_optimizer is not None:
            self._exposure_optimizer.zero_grad(set_to_none=True)

    def _recover(self, good: dict, what: str) -> dict:
        self.nan_recoveries += 1
        log.warning("mapping %s went non-finite (recovery %d): restoring the last good map, learning rates x%g",
                    what, self.nan_recoveries, self.cfg.nan_lr_factor)
        self.gaussians.restore(good)
        self.gaussians.scale_learning_rates(self.cfg.nan_lr_factor)
        return self.gaussians.snapshot()

    def _densify_and_prune(self, view: _MappingView) -> None:
        valid = view.depth_np[view.depth_np > 0]
        scene_depth = float(np.median(valid)) if valid.size else self.cfg.fallback_depth_m
        self.gaussians.densify(self.cfg.densify_grad_threshold, self.cfg.densify_split_ratio * scene_depth,
                               self.cfg.max_gaussians, self._generator, self.cfg.densify_max_fraction)
        if self.dynamic_aware:
            self.gaussians.observe(self.map_intrinsics.K, view.T_wc, view.dynamic_np, view.depth_np,
                                   self.cfg.occlusion_tolerance)
        counts = self.gaussians.prune(self.cfg.prune_min_opacity, self.cfg.prune_scale_ratio * scene_depth,
                                      self.cfg.prune_dynamic_ratio, self.cfg.prune_min_dynamic_hits,
                                      self.cfg.prune_hidden_streak if self.cfg.prune_min_contribution_px > 0 else 0)
        for reason, count in counts.items():
            self.prune_counts[reason] = self.prune_counts.get(reason, 0) + count

    def _apply_poses(self, poses: dict[int, np.ndarray]) -> None:
        with self._state_lock:
            for view in self._views:
                new = poses.get(view.index)
                if new is None:
                    continue
                delta = new @ np.linalg.inv(view.T_wc)
                self.gaussians.transform_anchored(view.index, delta)
                view.T_wc = new
                view.viewmat = torch.from_numpy(np.linalg.inv(new).astype(np.float32))
            self._publish()

    # --- rendering helpers -----------------------------------------------------------------------------------
    def _warm_up(self) -> None:
        """Render one Gaussian now, so that loading (or compiling) a renderer's kernel happens before tracking
        starts rather than inside the first keyframe, where it would compete with the tracker."""
        one = {"means": torch.tensor([[0.0, 0.0, 1.0]]), "quats": torch.tensor([[1.0, 0.0, 0.0, 0.0]]),
               "scales": torch.full((1, 3), 0.1), "opacities": torch.full((1,), 0.5), "colors": torch.ones(1, 3)}
        self._render_snapshot(one, np.eye(4), self.map_intrinsics.resized(16, 12))

    def _publish(self) -> None:
        """Hand readers a detached copy (one reference swap, so a reader sees an old or a new map, never half)."""
        with torch.no_grad():
            self._published = {k: v.detach().clone() for k, v in self.gaussians.activated().items()}

    def _render_live(self, view: _MappingView) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        with torch.no_grad():
            snapshot = {k: v.detach() for k, v in self.gaussians.activated().items()}
        return self._render_snapshot(snapshot, view.T_wc, self.map_intrinsics)

    def _render_contribution(self, view: _MappingView) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`_render_live` that also books each Gaussian's total blending weight in this view. The weight of
        Gaussian i summed over pixels is the gradient of the summed alpha image with respect to a per-Gaussian
        colour of 1 (the alpha image is sum_i w_i(p) * 1), so one backward pass of the blending yields it.
        -> (rgb of ones (unused), expected depth HxW, alpha HxW), as `_render_snapshot`."""
        g = {k: v.detach() for k, v in self.gaussians.activated().items()}
        ones = torch.ones_like(g["colors"], requires_grad=True)
        colors, alphas, meta = self.renderer.rasterize(
            g["means"], g["quats"], g["scales"], g["opacities"], ones, *_camera(view.T_wc, self.map_intrinsics),
            self.map_intrinsics.width, self.map_intrinsics.height, render_mode="RGB+D")
        colors[0, ..., 0].sum().backward()
        self.gaussians.record_contribution(ones.grad[:, 0], meta["radii"][0].reshape(-1) > 0,
                                           self.cfg.prune_min_contribution_px)
        return _rgb_depth_alpha(colors.detach(), alphas.detach())

    def _render_snapshot(self, g: dict[str, torch.Tensor], T_wc: np.ndarray,
                         intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """-> (rgb HxWx3 float32 [0,1], expected depth HxW (0 where alpha < 0.5), alpha HxW)."""
        with torch.no_grad():
            colors, alphas, _ = self.renderer.rasterize(
                g["means"], g["quats"], g["scales"], g["opacities"], g["colors"], *_camera(T_wc, intrinsics),
                intrinsics.width, intrinsics.height, render_mode="RGB+D")
        return _rgb_depth_alpha(colors, alphas)


def _camera(T_wc: np.ndarray, intrinsics: Intrinsics) -> tuple[torch.Tensor, torch.Tensor]:
    """One camera for the renderer: (viewmat (1,4,4) world-to-camera, K (1,3,3)) from T_wc 4x4 camera-to-world."""
    viewmat = torch.from_numpy(np.linalg.inv(np.asarray(T_wc, dtype=np.float64)).astype(np.float32))[None]
    return viewmat, _renderer_K(intrinsics)[None]


def _rgb_depth_alpha(colors: torch.Tensor, alphas: torch.Tensor) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An RGB+D render of one camera, (1,H,W,4) and (1,H,W,1) without grad -> (rgb HxWx3 float32 [0,1],
    expected depth D / alpha HxW float32 (0 where alpha < 0.5), alpha HxW float32)."""
    rgb = colors[0, ..., :3].numpy().astype(np.float32)
    alpha = alphas[0, ..., 0].numpy().astype(np.float32)
    acc_depth = colors[0, ..., 3].numpy()
    depth = np.where(alpha >= 0.5, acc_depth / np.maximum(alpha, 1e-6), 0.0).astype(np.float32)
    return rgb, depth, alpha


def _renderer_K(intrinsics: Intrinsics) -> torch.Tensor:
    """(3,3) float32 camera matrix in the renderer's convention: it samples pixel (u, v) at (u + 0.5, v + 0.5),
    while our intrinsics put pixel centres at integers, so the principal point moves by half a pixel."""
    K = intrinsics.K.astype(np.float32)
    K[0, 2] += 0.5
    K[1, 2] += 0.5
    return torch.from_numpy(K)
