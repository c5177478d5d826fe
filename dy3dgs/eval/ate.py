"""Absolute trajectory error (ATE) and relative pose error (RPE), computed with evo.

Semantics are evo_ape's / evo_rpe's exactly (a test compares against the `evo_ape` command line):
- the ground truth is the reference (evo's first trajectory); poses are associated by nearest timestamp within
  `max_diff_s` (evo's default 0.01 s), each pose used at most once;
- the estimate is aligned to the matched ground truth with Umeyama: "sim3" (rotation, translation and scale:
  monocular runs, whose scale is unobservable), "se3" (rigid: runs with metric sensor depth) or "none";
- ATE is evo's APE on the translation part (metres). Keyframes-only ATE is the same with the estimate first
  restricted to the keyframes' timestamps (`restrict_to_timestamps`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np

from dy3dgs.errors import Dy3dgsError
from dy3dgs.types import Trajectory

ALIGNMENTS = ("sim3", "se3", "none")


class EvaluationError(Dy3dgsError):
    """A trajectory cannot be evaluated (no matching timestamps, too few poses to align, ...)."""


@dataclass
class AteResult:
    """ATE of one estimate. Distances in metres; `scale` is the Sim(3) scale applied (1.0 for se3/none);
    `aligned_est` and `gt_matched` are the associated, aligned pairs (same length `matched`); `errors_m` (matched,)
    the per-pose translation errors."""

    rmse_m: float
    mean_m: float
    median_m: float
    max_m: float
    matched: int
    scale: float
    aligned_est: Trajectory
    gt_matched: Trajectory
    errors_m: np.ndarray
    align: str = "sim3"


@dataclass
class RpeResult:
    """RPE over pose pairs `delta` frames apart (after the same alignment as ATE, which matters only for the
    scale): translation RMSE in metres, rotation-angle RMSE in degrees, number of pairs."""

    trans_rmse_m: float
    rot_rmse_deg: float
    pairs: int
    delta: int = 1
    align: str = "sim3"


def to_evo(traj: Trajectory, name: str = ""):
    """Trajectory -> evo.core.trajectory.PoseTrajectory3D (copies the poses)."""
    from evo.core.trajectory import PoseTrajectory3D

    return PoseTrajectory3D(
        timestamps=np.array(traj.timestamps, dtype=np.float64),
        poses_se3=[np.array(p, dtype=np.float64) for p in traj.poses],
        name=name,
    )


def from_evo(traj) -> Trajectory:
    """evo PoseTrajectory3D -> Trajectory."""
    return Trajectory(np.asarray(traj.timestamps), np.stack(traj.poses_se3) if traj.num_poses else np.zeros((0, 4, 4)))


def _check_align(align: str) -> str:
    if align not in ALIGNMENTS:
        raise EvaluationError(f"unknown alignment {align!r}; use one of {', '.join(ALIGNMENTS)}")
    return align


def _associate_and_align(gt: Trajectory, est: Trajectory, align: str, max_diff_s: float):
    """Associate (gt first = reference, as evo_ape) and align the estimate in place; -> (ref, est, scale)."""
    from evo import EvoException
    from evo.core import sync

    _check_align(align)
    if len(gt) == 0 or len(est) == 0:
        raise EvaluationError(f"cannot evaluate: ground truth has {len(gt)} poses, estimate {len(est)}")
    try:
        ref, aligned = sync.associate_trajectories(to_evo(gt, "ground truth"), to_evo(est, "estimate"),
                                                   max_diff=max_diff_s)
    except EvoException as exc:
        raise EvaluationError(f"cannot associate estimate with ground truth: {exc}") from None
    scale = 1.0
    if align != "none":
        needed = 3
        if aligned.num_poses < needed:
            raise EvaluationError(
                f"only {aligned.num_poses} poses match the ground truth within {max_diff_s} s; "
                f"{align} alignment needs at least {needed}"
            )
        if _is_constant(aligned.positions_xyz):
            # an estimate that never moved (a monocular tracker that could not initialise on a still camera) has no
            # shape to align: it is placed at the ground truth's centroid, so its error is how far the camera moved
            offset = np.eye(4)
            offset[:3, 3] = ref.positions_xyz.mean(axis=0) - aligned.positions_xyz.mean(axis=0)
            aligned.transform(offset)
            return ref, aligned, 1.0
        try:
            _, _, scale = aligned.align(ref, correct_scale=(align == "sim3"))
        except EvoException as exc:
            raise EvaluationError(f"{align} alignment failed: {exc}") from None
    return ref, aligned, float(scale)


def _is_constant(positions: np.ndarray, tolerance_m: float = 1e-9) -> bool:
    """(n, 3) positions that all coincide (within `tolerance_m`)."""
    return bool(np.abs(positions - positions.mean(axis=0)).max() <= tolerance_m)


def ate(gt: Trajectory, est: Trajectory, align: str = "sim3", max_diff_s: float = 0.01) -> AteResult:
    """ATE of `est` against `gt` (evo APE, translation part, metres) after `align` ("sim3" | "se3" | "none")."""
    from evo.core import metrics

    ref, aligned, scale = _associate_and_align(gt, est, align, max_diff_s)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, aligned))
    stats = ape.get_all_statistics()
    return AteResult(
        rmse_m=float(stats["rmse"]),
        mean_m=float(stats["mean"]),
        median_m=float(stats["median"]),
        max_m=float(stats["max"]),
        matched=int(aligned.num_poses),
        scale=scale,
        aligned_est=from_evo(aligned),
        gt_matched=from_evo(ref),
        errors_m=np.asarray(ape.error, dtype=np.float64),
        align=align,
    )


def rpe(gt: Trajectory, est: Trajectory, delta: int = 1, align: str = "sim3", max_diff_s: float = 0.01) -> RpeResult:
    """RPE of `est` against `gt` between associated poses `delta` frames apart (evo RPE: translation RMSE in
    metres and rotation-angle RMSE in degrees), after `align` so that a monocular scale does not count as error."""
    from evo.core import metrics

    if int(delta) < 1:
        raise EvaluationError(f"RPE delta must be a positive number of frames, got {delta}")
    ref, aligned, _ = _associate_and_align(gt, est, align, max_diff_s)
    if aligned.num_poses <= delta:
        raise EvaluationError(f"only {aligned.num_poses} matched poses: none are {delta} frames apart for RPE")
    values = {}
    for key, relation in (("trans", metrics.PoseRelation.translation_part),
                          ("rot", metrics.PoseRelation.rotation_angle_deg)):
        metric = metrics.RPE(relation, delta=int(delta), delta_unit=metrics.Unit.frames, all_pairs=False)
        metric.process_data((ref, aligned))
        values[key] = float(metric.get_statistic(metrics.StatisticsType.rmse))
        pairs = len(metric.error)
    return RpeResult(trans_rmse_m=values["trans"], rot_rmse_deg=values["rot"], pairs=pairs, delta=int(delta),
                     align=align)


def restrict_to_timestamps(traj: Trajectory, timestamps: Iterable[float], tol_s: float = 1e-6) -> Trajectory:
    """The poses of `traj` whose timestamps equal (within `tol_s`) one of `timestamps`, in order; e.g. the
    keyframes of an all-frames estimate, for keyframes-only ATE."""
    wanted = np.sort(np.asarray(list(timestamps), dtype=np.float64))
    if len(wanted) == 0 or len(traj) == 0:
        return traj.subset(np.zeros(0, dtype=int))
    after = np.searchsorted(wanted, traj.timestamps)
    lower = wanted[np.clip(after - 1, 0, len(wanted) - 1)]
    upper = wanted[np.clip(after, 0, len(wanted) - 1)]
    nearest = np.minimum(np.abs(lower - traj.timestamps), np.abs(upper - traj.timestamps))
    return traj.subset(np.flatnonzero(nearest <= tol_s))


def ate_keyframes(gt: Trajectory, est: Trajectory, keyframe_timestamps: Iterable[float], align: str = "sim3",
                  max_diff_s: float = 0.01) -> AteResult:
    """Keyframes-only ATE: `ate` on `est` restricted to `keyframe_timestamps` (the seed paper's protocol)."""
    return ate(gt, restrict_to_timestamps(est, keyframe_timestamps), align=align, max_diff_s=max_diff_s)
