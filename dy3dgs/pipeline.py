"""One SLAM run end to end: sequence -> tracker (+ mapper) -> trajectory -> evaluation -> run record.

`run(cfg, out_dir)` is what `bench.py` calls for every run, single or in a sweep. The estimator side (tracker,
mapper) sees only `Frame`s; ground truth is read by the evaluation step at the end (and, for the mask scores,
frame by frame by `eval.masks`, which never hands anything back to the tracker).

Nothing is lost on a crash or Ctrl-C: the trajectory so far is saved and the record is marked `partial`, every
file is written atomically, and the record is the last thing written, so a complete record means a complete run.
"""

from __future__ import annotations

import logging
import signal
import time
import traceback
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from dy3dgs import registry
from dy3dgs.errors import ConfigError, DatasetError, Dy3dgsError
from dy3dgs.run_config import check_config, run_seed, seeded
from dy3dgs.threads import blas_threads
from dy3dgs.types import Trajectory

log = logging.getLogger(__name__)

# The metrics.json keys every run writes (others may follow); `None` where a value cannot be measured.
VARIANT_AXES = ("mask", "pose", "flow", "depth", "loss", "renderer")


class RunInterrupted(BaseException):
    """SIGTERM (a killed sweep job) turned into an exception, so the run can save what it has, like Ctrl-C."""


@contextmanager
def _interrupts_as_exceptions():
    """For the duration: SIGTERM raises RunInterrupted, and SIGINT raises KeyboardInterrupt even when the process
    inherited it ignored (a run started as a background job of a script: such shells start their jobs with SIGINT
    ignored, and Python then never installs its Ctrl-C handler), so either saves the partial run."""
    def handler(signum, frame):  # noqa: ARG001 - signal handler signature
        raise RunInterrupted(f"signal {signum}")

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread (e.g. a joblib worker thread): leave signals alone
        yield
        return
    previous_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
        signal.signal(signal.SIGINT, previous_int)


def method_of(cfg: DictConfig) -> str:
    """The run's method (conf/method/): "dy3dgs" (ours) or a peer's name ("dso"); a config without the group is
    ours."""
    method = cfg.get("method")
    return str(method.name) if method is not None else "dy3dgs"


def variant_of(cfg: DictConfig) -> dict[str, str]:
    """The method and component names that make up this run's variant, e.g. {"method": "dy3dgs", "mask": "fused",
    "pose": "single_pass", ...}; a peer's (dy3dgs.peers.peer_variant) has "none" where it has no such component."""
    if method_of(cfg) != "dy3dgs":
        from dy3dgs.peers import peer_variant

        return peer_variant(cfg)
    return {"method": "dy3dgs", **{axis: str(cfg[axis].name) for axis in VARIANT_AXES}}


def variant_label(variant: dict[str, str]) -> str:
    if variant.get("method", "dy3dgs") != "dy3dgs":
        return str(variant["method"])
    return f"{variant['mask']}+{variant['pose']}"


def sequence_label(cfg: DictConfig) -> str:
    label = cfg.seq.get("label")
    if label:
        return str(label)
    if "path" in cfg.seq and cfg.seq.path:
        return Path(str(cfg.seq.path)).name
    return str(cfg.seq.name)


@dataclass
class RunState:
    """What the loop has produced so far; enough to write a partial record at any moment."""

    frames_done: int = 0
    skipped_frames: int = 0
    track_ms: list[float] = field(default_factory=list)
    stage_ms: dict[str, list[float]] = field(default_factory=dict)
    keyframe_timestamps: list[float] = field(default_factory=list)
    keyframe_indices: list[int] = field(default_factory=list)


def check_data_root(cfg: DictConfig) -> None:
    """A named real sequence under a data root that does not exist: say which root, and how to set it."""
    from dy3dgs.errors import DatasetError

    path = cfg.seq.get("path")
    data_root = Path(str(cfg.data_root))
    if path and not data_root.is_dir() and Path(str(path)).is_relative_to(data_root):
        raise DatasetError(
            f"data_root={data_root} does not exist (expected the sequence at {path}); set data_root=DIR or "
            f"DY3DGS_DATA to the folder holding your sequences, or run `dy3dgs download {cfg.seq.get('label', '')}`"
        )


def build_components(cfg: DictConfig):
    """Instantiate the sequence and every estimator component named by the config."""
    if str(cfg.bad_frames) not in ("skip", "stop"):
        raise ConfigError(f"bad_frames={cfg.bad_frames!r} must be 'skip' or 'stop'")
    check_data_root(cfg)
    sequence = registry.build("dataset", cfg.seq)
    flow = registry.build("flow", cfg.flow)
    depth = registry.build("depth", cfg.depth)
    seed = run_seed(cfg)
    mask = registry.build("mask", seeded(cfg.mask, seed))
    pose = registry.build("pose", seeded(cfg.pose, seed))
    if getattr(depth, "requires_sensor", False) and not sequence.has_depth:
        raise ConfigError(
            f"depth={cfg.depth.name} needs sensor depth but {sequence_label(cfg)} has none; "
            "use depth=map or depth=depth_anything_v2"
        )
    if hasattr(mask, "attach_depth_source"):
        mask.attach_depth_source(depth)  # a network depth's map reference for the depth cue (masks/depth_mask.py)
    return sequence, flow, depth, mask, pose


def build_mapper(cfg: DictConfig, intrinsics):
    mapping_cfg = seeded(cfg.mapping, run_seed(cfg))
    if not mapping_cfg.pop("enabled", True):
        return None
    from dy3dgs.mapping.mapper import Mapper

    renderer = registry.build("renderer", cfg.renderer)
    loss = registry.build("loss", cfg.loss)
    return Mapper(intrinsics, renderer, loss, **mapping_cfg)


# Settings that change where outputs go or how much is drawn, not what is computed: left out of the run's identity.
NON_IDENTITY_KEYS = ("records_dir", "cache_dir", "data_root", "save_figures", "bad_frames")
# Keys added after records existed: at these values they are left out of the identity, so that the records
# written before them keep their ids (a resumed sweep does not run its finished cells again).
IDENTITY_DEFAULTS = {"method": {"name": "dy3dgs"}, "timing_group": None}


def run_identity(cfg: DictConfig) -> str:
    """Stable id of what a run computes (its config less output settings); a sweep cell is done when a complete
    record with this id exists."""
    from dy3dgs.report import records

    if method_of(cfg) != "dy3dgs":
        from dy3dgs.peers import peer_identity

        return peer_identity(cfg)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    for key in NON_IDENTITY_KEYS:
        resolved.pop(key, None)
    for key, default in IDENTITY_DEFAULTS.items():
        if key in resolved and resolved[key] == default:
            del resolved[key]
    if isinstance(resolved.get("seq"), dict):
        resolved["seq"] = {k: v for k, v in resolved["seq"].items() if k not in ("cache_dir",)}
    return records.config_hash(resolved)


def check_ground_truth(sequence) -> None:
    """Parse the sequence's ground truth before the first frame (a corrupt file fails now, naming its line, not
    after the run) and check that it covers some of the frames (else no frame could be evaluated).

    Only the evaluation reads what this parses: nothing here is handed to the tracker.
    """
    trajectory = sequence.ground_truth().trajectory
    if trajectory is None or len(trajectory) == 0 or len(sequence) == 0:
        return
    times = sequence.timestamps()
    start, end = float(trajectory.timestamps[0]), float(trajectory.timestamps[-1])
    slack = 0.02  # s: evaluation associates frames with ground-truth poses within this (TUM's associate.py)
    if not ((times >= start - slack) & (times <= end + slack)).any():
        raise DatasetError(
            f"{sequence.ground_truth().extras.get('folder', sequence.label)}: the ground truth spans "
            f"{start:.3f}..{end:.3f} s but the frames {times[0]:.3f}..{times[-1]:.3f} s, so no frame could be "
            f"evaluated; check that the ground-truth file belongs to this sequence")


def _mean(values) -> float | None:
    return float(np.mean(values)) if len(values) else None


def run(cfg: DictConfig, out_dir: Path, progress: bool = True) -> dict[str, Any]:
    """Run one sequence with one variant, write its outputs into `out_dir`, append its record, return metrics.

    progress: show frames done, rate and time left on a terminal (dy3dgs.progress; never in logs or CI); sweeps
    pass False.

    Raises Dy3dgsError for the user's mistakes (bad data, bad config) before any output is written. A peer method
    (`method=dso`) is run by dy3dgs.peers, which writes the same record.
    """
    if method_of(cfg) != "dy3dgs":
        from dy3dgs.peers import run_peer

        return run_peer(cfg, out_dir)
    from dy3dgs.eval.memory import PeakMemory
    from dy3dgs.progress import Progress
    from dy3dgs.report import records
    from dy3dgs.tracking.tracker import Tracker

    check_config(cfg)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    run_id = run_identity(cfg)
    variant = variant_of(cfg)
    label = sequence_label(cfg)
    np.random.seed(run_seed(cfg))  # for anything left on numpy's global generator; components get seeded()

    sequence, flow, depth, mask, pose = build_components(cfg)
    check_ground_truth(sequence)
    intrinsics = sequence.intrinsics
    tracking_cfg = seeded(cfg.tracking, run_seed(cfg))
    tracker = Tracker(intrinsics, flow, depth, mask, pose, **tracking_cfg)
    mapper = build_mapper(cfg, intrinsics)
    if mapper is not None:
        tracker.attach_map(mapper.render_depth)

    records.write_text_atomic(out_dir / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    state = RunState()
    status, error = "ok", None
    mask_scores = _MaskScoring(sequence)
    memory = PeakMemory()
    wall_start = time.perf_counter()
    try:
        with memory, _interrupts_as_exceptions(), blas_threads(1), \
                Progress(len(sequence), label, enabled=progress) as shown:
            _track_sequence(cfg, sequence, tracker, mapper, state, mask_scores, shown)
            mapping_summary = mapper.finish() if mapper is not None else None
    except (KeyboardInterrupt, RunInterrupted) as exc:
        status, error = "partial", f"interrupted ({type(exc).__name__})"
        mapping_summary = mapper.finish() if mapper is not None else None
        _write_outputs(cfg, out_dir, run_id, variant, label, sequence, tracker, mapper, mapping_summary,
                       state, mask_scores, memory, wall_start, status, error)
        raise
    wall_s = time.perf_counter() - wall_start
    return _write_outputs(cfg, out_dir, run_id, variant, label, sequence, tracker, mapper, mapping_summary,
                          state, mask_scores, memory, wall_start, status, error, wall_s=wall_s)


def _track_sequence(cfg, sequence, tracker, mapper, state: RunState, mask_scores: "_MaskScoring",
                    shown) -> None:
    """The main loop: every frame through the tracker; keyframes to the mapper; `shown` told each frame."""
    from dy3dgs.mapping.mapper import Keyframe

    from dy3dgs.data.base import readable_frames

    def count_skipped(_index: int) -> None:
        state.skipped_frames += 1

    # frames are decoded a few ahead on the second core (PNG decoding is a sixth of a 640x480 frame's time)
    frames = readable_frames(sequence, str(cfg.bad_frames) == "skip", count_skipped, prefetch=4)
    # A keyframe without a mask estimate (the first frame: no flow yet) waits for the next frame's mask: handed
    # over with its own empty mask, it seeded every person in view into the static map, where with a measured
    # depth they stood as ghosts for the rest of the run (results/mapping/README.md, "first keyframe")
    unmasked: Keyframe | None = None
    for index, frame in frames:
        t0 = time.perf_counter()
        result = tracker.track(frame)
        state.track_ms.append((time.perf_counter() - t0) * 1e3)
        for stage, ms in result.timings_ms.items():
            state.stage_ms.setdefault(stage, []).append(ms)
        state.frames_done += 1
        shown.update(index + 1)
        if index > 0:  # frame 0 has no flow and so no mask estimate
            mask_scores.add(index, result.mask)
        if mapper is not None and unmasked is not None and result.mask_estimated:
            unmasked.dynamic_mask = result.unsafe  # the next frame's: its people have moved a pixel or two
            mapper.add_keyframe(unmasked)
            unmasked = None
        if result.is_keyframe:
            state.keyframe_timestamps.append(frame.timestamp)
            state.keyframe_indices.append(index)
            if mapper is not None:
                depth = result.depth if result.depth is not None else np.zeros(frame.shape, np.float32)
                keyframe = Keyframe(index=index, timestamp=frame.timestamp, rgb=frame.rgb, depth=depth,
                                    dynamic_mask=result.unsafe, T_wc=result.T_wc,
                                    depth_measured=result.depth_measured)
                if result.mask_estimated:
                    mapper.add_keyframe(keyframe)
                else:
                    unmasked = keyframe
    if mapper is not None:
        if unmasked is not None:  # a one-frame run: no later mask came
            mapper.add_keyframe(unmasked)
        mapper.update_poses(tracker.keyframe_poses())


class _MaskScoring:
    """Scores estimated masks against ground-truth ones, when the sequence has them (evaluation only)."""

    def __init__(self, sequence) -> None:
        from dy3dgs.eval.masks import MaskAccumulator

        self.mask_for = sequence.ground_truth().mask_for
        self.accumulator = MaskAccumulator()

    def add(self, index: int, mask: np.ndarray) -> None:
        if self.mask_for is None:
            return
        gt = self.mask_for(index)
        if gt is not None:
            self.accumulator.add(mask, gt)

    def summary(self) -> dict[str, float | None]:
        if self.mask_for is None or self.accumulator.count == 0:
            return {"mask_iou": None, "mask_precision": None, "mask_recall": None}
        return {f"mask_{k}": v for k, v in self.accumulator.summary().items()}


def _trajectory_metrics(gt_traj: Trajectory | None, est: Trajectory, keyframe_ts: list[float],
                        monocular: bool) -> dict[str, Any]:
    from dy3dgs.eval.ate import ate, rpe

    empty = {"ate_rmse_m": None, "ate_rmse_kf_m": None, "ate_rmse_sim3_m": None, "rpe_trans_m": None,
             "rpe_rot_deg": None, "ate_alignment": None, "ate_scale": None}
    if gt_traj is None:
        return empty
    if len(est) < 3:
        # a run that posed fewer than three frames (DSO lost at the start) cannot be aligned: a failure in the
        # tables, not a cell without a number
        return dict(empty, evaluation_error=f"only {len(est)} frames have a pose; an alignment needs 3")
    align = "sim3" if monocular else "se3"
    out = dict(empty, ate_alignment=align)
    try:
        full = ate(gt_traj, est, align=align)
        out["ate_rmse_m"], out["ate_scale"] = full.rmse_m, full.scale
        # the shape of the trajectory whatever its scale: how an RGB-D run compares with a monocular one
        out["ate_rmse_sim3_m"] = full.rmse_m if align == "sim3" else ate(gt_traj, est, align="sim3").rmse_m
        kf_mask = np.isin(est.timestamps, np.asarray(keyframe_ts))
        if kf_mask.sum() >= 3:
            out["ate_rmse_kf_m"] = ate(gt_traj, est.subset(np.flatnonzero(kf_mask)), align=align).rmse_m
        relative = rpe(gt_traj, est, delta=1, align=align)
        out["rpe_trans_m"], out["rpe_rot_deg"] = relative.trans_rmse_m, relative.rot_rmse_deg
    except Dy3dgsError as exc:  # e.g. no timestamps in common: a result to report, not a crash
        log.warning("trajectory evaluation failed: %s", exc)
        out["evaluation_error"] = str(exc)
    return out


def _ground_truth_free_metrics(gt_traj: Trajectory | None, est: Trajectory, tracker) -> dict[str, Any]:
    """What a run on footage without ground truth reports: frames with a pose that were not lost,
    re-initialisations, and (only there) the plane drift of the camera centres (dy3dgs.eval.drift)."""
    from dy3dgs.eval.drift import DriftError, trajectory_plane_drift

    out: dict[str, Any] = {"frames_tracked": len(est) - int(tracker.lost_frames),
                           "reinitialisations": getattr(tracker, "reinitialisations", None)}
    if gt_traj is None:
        try:
            out["plane_drift"] = trajectory_plane_drift(est.poses)
        except DriftError as exc:
            log.warning("plane drift not computed: %s", exc)
            out["plane_drift"] = None
    return out


def _write_outputs(cfg, out_dir: Path, run_id: str, variant, label, sequence, tracker, mapper, mapping_summary,
                   state: RunState, mask_scores: _MaskScoring, memory, wall_start: float, status: str,
                   error: str | None, wall_s: float | None = None) -> dict[str, Any]:
    from dy3dgs.eval.memory import peak_rss_mb
    from dy3dgs.eval.trajectory_io import write_tum_trajectory
    from dy3dgs.report import records

    wall_s = wall_s if wall_s is not None else time.perf_counter() - wall_start
    est = tracker.trajectory()
    if len(est) > state.frames_done:
        # interrupted inside track(): keep only the frames whose tracking finished
        est = est.subset(slice(0, state.frames_done))
    write_tum_trajectory(out_dir / "trajectory.txt", est)
    ground_truth = sequence.ground_truth()
    monocular = str(cfg.depth.name) != "sensor"
    metrics: dict[str, Any] = {
        "run_id": run_id,
        "status": status,
        "error": error,
        "run_dir": str(out_dir.resolve()),
        "sequence": label,
        "variant": variant,
        "variant_label": variant_label(variant),
        **{f"variant_{axis}": name for axis, name in variant.items()},
        "seed": int(cfg.seed),
        "sequence_seed": cfg.seq.get("seed"),
        "repeat": int(cfg.repeat),
        "run_seed": run_seed(cfg),
        "data_kind": sequence.data_kind,
        "frames": state.frames_done,
        "frames_in_sequence": len(sequence),
        "skipped_frames": state.skipped_frames + int(getattr(sequence, "skipped_frames", 0)),
        "lost_frames": int(tracker.lost_frames),
        "keyframes": len(state.keyframe_indices),
        "tracking_fps": (1e3 * len(state.track_ms) / sum(state.track_ms)) if state.track_ms else None,
        "fps_end_to_end": state.frames_done / wall_s if wall_s > 0 else None,
        "mapping_ms_per_kf": mapping_summary.mapping_ms_per_kf if mapping_summary else None,
        "network_update_ms": _mean(state.stage_ms.get("network_update", [])),
        "stage_ms": {stage: _mean(v) for stage, v in state.stage_ms.items()},
        "cuda_mem_peak_mb": memory.cuda_peak_mb,
        "wall_s": wall_s,
        "timing_group": cfg.get("timing_group"),
        **_trajectory_metrics(ground_truth.trajectory, est, state.keyframe_timestamps, monocular),
        **_ground_truth_free_metrics(ground_truth.trajectory, est, tracker),
        **mask_scores.summary(),
        # a network depth source reports how well its aligned depth agrees with the map (map_aligned.py)
        **(tracker.depth.run_metrics() if hasattr(tracker.depth, "run_metrics") else {}),
        "ground_truth_note": ground_truth.note,
    }
    if mapper is not None and mapping_summary is not None:
        metrics.update(_mapping_outputs(cfg, out_dir, sequence, tracker, mapper, mapping_summary, state))
    if cfg.save_figures and ground_truth.trajectory is not None and len(est) >= 3:
        _plot_trajectory(ground_truth.trajectory, est, out_dir / "trajectory.png", monocular)
    # the process's high-water mark now, after the map's export and scoring too (as /usr/bin/time reports it)
    metrics["mem_peak_mb"] = peak_rss_mb()
    return records.finish_run_record(OmegaConf.to_container(cfg, resolve=True), out_dir, run_id, metrics,
                                     Path(str(cfg.records_dir)))


# Held-out (non-keyframe) frames rendered at their estimated poses and scored, spread evenly over the run.
HELD_OUT_VIEWS = 30


def _mapping_outputs(cfg, out_dir, sequence, tracker, mapper, summary, state: RunState) -> dict[str, Any]:
    """Static-scene quality of the map (scored on ground-truth static pixels where the sequence has masks, else
    on all pixels) at the keyframes' poses (psnr_static, ssim_static) and at held-out non-keyframe frames'
    estimated poses (psnr_static_heldout, ssim_static_heldout), the PLY, and a few labelled renders."""
    from dy3dgs.mapping.views import StaticView, held_out_indices, score_static_views

    out: dict[str, Any] = {"gaussians": summary.gaussians, "nan_recoveries": summary.nan_recoveries,
                           "optimised_keyframes": getattr(summary, "optimised_keyframes", None),
                           "psnr_static": None, "ssim_static": None,
                           "psnr_static_heldout": None, "ssim_static_heldout": None, "heldout_views": 0}
    try:
        mapper.export_ply(out_dir / "map.ply")
    except Exception as exc:  # noqa: BLE001 - an export failure must not lose the run's metrics
        log.warning("PLY export failed: %s", exc)
    mask_for = sequence.ground_truth().mask_for
    poses = tracker.keyframe_poses()
    trajectory = tracker.trajectory()
    est_times = np.asarray(trajectory.timestamps, dtype=np.float64)
    mask_label = "ground-truth dynamic (not scored)" if mask_for else "none (all pixels scored)"

    def view(index: int, T_wc) -> StaticView:
        frame = sequence.frame(index)
        gt_mask = mask_for(index) if mask_for is not None else None
        static = ~gt_mask if gt_mask is not None else np.ones(frame.shape, bool)
        return StaticView(index, T_wc, frame.rgb, static)

    def keyframe_views():
        for index in state.keyframe_indices:
            if index in poses:
                yield view(index, poses[index])

    def held_out_views():
        times = sequence.timestamps()
        for index in held_out_indices(state.frames_done, state.keyframe_indices, HELD_OUT_VIEWS):
            nearest = int(np.argmin(np.abs(est_times - times[index]))) if len(est_times) else -1
            if nearest >= 0 and abs(est_times[nearest] - times[index]) < 1e-3:  # a frame without an estimate
                yield view(index, trajectory.poses[nearest])                   # has nothing to render from

    renders = out_dir / "renders" if cfg.save_figures else None
    scores = score_static_views(mapper, keyframe_views(), sequence.intrinsics, out_dir=renders,
                                save_every=max(1, len(state.keyframe_indices) // 4), mask_label=mask_label)
    if scores.per_view:
        out["psnr_static"], out["ssim_static"] = scores.psnr_static, scores.ssim_static
    held = score_static_views(mapper, held_out_views(), sequence.intrinsics, out_dir=renders,
                              save_every=max(1, HELD_OUT_VIEWS // 4), prefix="heldout", mask_label=mask_label)
    if held.per_view:
        out["psnr_static_heldout"], out["ssim_static_heldout"] = held.psnr_static, held.ssim_static
        out["heldout_views"] = len(held.per_view)
    out["psnr_static_on"] = "ground-truth static pixels" if mask_for else "all pixels"
    return out


def _plot_trajectory(gt, est, path: Path, monocular: bool) -> None:
    try:
        from dy3dgs.report.plots import plot_trajectory

        plot_trajectory(gt, est, path, align="sim3" if monocular else "se3")
    except Exception as exc:  # noqa: BLE001 - a plotting failure must not lose the run's metrics
        log.warning("trajectory plot failed: %s\n%s", exc, traceback.format_exc(limit=2))
