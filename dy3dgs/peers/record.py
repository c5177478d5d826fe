"""A peer's run record: the same files and keys as ours (dy3dgs.pipeline), from the peer's trajectory and process.

Written with the pipeline's and the records module's own functions (run identity, labels, trajectory metrics,
atomic writes, provenance), so a peer's row is read by the same tables as ours. Keys that only our pipeline can
fill (mapping time, mask scores, rendering quality) are None.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from omegaconf import DictConfig, OmegaConf

from dy3dgs.types import Trajectory


@dataclass
class PeerRun:
    """What a peer run produced.

    trajectory: poses of the tracked frames at our frame timestamps (s); keyframe_timestamps: the peer's
    keyframes (s), empty when it does not say; frames_in_sequence: frames of the sequence (after selection);
    frames_given: frames written for the peer (less those our reader could not read); skipped_frames: frames our
    reader could not read; wall_s: wall time of the peer's process (s); mem_peak_mb: its peak RSS (MB);
    cpu_s: its user + system CPU time (s); frames_processed: frames it consumed before it stopped (all of
    `frames_given` unless it gave up); status/error: 'ok', or 'failed' with the one-line reason; extra: peer-specific
    fields for the record (`dso_*`, reinitialisations, ...).
    """

    trajectory: Trajectory
    keyframe_timestamps: list[float]
    frames_in_sequence: int
    frames_given: int
    skipped_frames: int
    wall_s: float
    mem_peak_mb: float | None
    cpu_s: float | None
    frames_processed: int
    status: str = "ok"
    error: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def write_peer_record(cfg: DictConfig, out_dir: Path, sequence, result: PeerRun) -> dict[str, Any]:
    """Write config.yaml, trajectory.txt, metrics.json (and trajectory.png when figures are on) into `out_dir`,
    append the record to `cfg.records_dir`, and return the metrics.

    Accuracy is our evaluation over the frames the peer tracked (Sim(3) ATE: a peer here is monocular);
    `lost_frames` counts the frames it gave no pose to (initialisation included), `tracking_fps` and
    `fps_end_to_end` are frames processed / wall time of its process, `mem_peak_mb` its process's peak RSS.
    """
    from dy3dgs.eval.trajectory_io import write_tum_trajectory
    from dy3dgs.pipeline import (_ground_truth_free_metrics, _plot_trajectory, _trajectory_metrics, run_identity,
                                 sequence_label, variant_label, variant_of)
    from dy3dgs.report import records
    from dy3dgs.run_config import run_seed

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    records.write_text_atomic(out_dir / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    run_id = run_identity(cfg)
    variant = variant_of(cfg)
    est = result.trajectory
    write_tum_trajectory(out_dir / "trajectory.txt", est)
    ground_truth = sequence.ground_truth()
    tracked = len(est)
    fps = result.frames_processed / result.wall_s if result.wall_s > 0 else None
    method = OmegaConf.to_container(cfg.method, resolve=True)
    metrics: dict[str, Any] = {
        "run_id": run_id,
        "status": result.status,
        "error": result.error,
        "run_dir": str(out_dir.resolve()),
        "sequence": sequence_label(cfg),
        "variant": variant,
        "variant_label": variant_label(variant),
        **{f"variant_{axis}": name for axis, name in variant.items()},
        "peer_settings": {k: v for k, v in method.items() if k not in ("name", "binary")},
        "timing_group": cfg.get("timing_group"),
        "seed": int(cfg.seed),
        "sequence_seed": cfg.seq.get("seed"),
        "repeat": int(cfg.repeat),
        "run_seed": run_seed(cfg),
        "data_kind": sequence.data_kind,
        "frames": tracked,
        "frames_in_sequence": result.frames_in_sequence,
        "frames_processed": result.frames_processed,
        "skipped_frames": result.skipped_frames,
        "lost_frames": result.frames_given - tracked,
        "keyframes": len(result.keyframe_timestamps),
        "tracking_fps": fps,
        "fps_end_to_end": fps,
        "fps_basis": "frames processed / wall time of the peer's process (start-up and image reading included)",
        "mapping_ms_per_kf": None,
        "network_update_ms": None,
        "stage_ms": {},
        "mem_peak_mb": result.mem_peak_mb,
        "cuda_mem_peak_mb": None,
        "cpu_s": result.cpu_s,
        "wall_s": result.wall_s,
        **_trajectory_metrics(ground_truth.trajectory, est, result.keyframe_timestamps, monocular=True),
        # frames_tracked, reinitialisations and, without ground truth, the plane drift, as ours reports them:
        # every pose a peer writes is a tracked frame (it writes none for the frames it lost)
        **_ground_truth_free_metrics(ground_truth.trajectory, est, SimpleNamespace(
            lost_frames=0, reinitialisations=result.extra.get("reinitialisations"))),
        "mask_iou": None, "mask_precision": None, "mask_recall": None,
        "ground_truth_note": ground_truth.note,
        **result.extra,
    }
    if cfg.save_figures and ground_truth.trajectory is not None and tracked >= 3:
        _plot_trajectory(ground_truth.trajectory, est, out_dir / "trajectory.png", monocular=True)
    return records.finish_run_record(OmegaConf.to_container(cfg, resolve=True), out_dir, run_id, metrics,
                                     Path(str(cfg.records_dir)))
