"""Jitter or drift: how far a run's frame-to-frame steps are from the ground truth's, after Sim(3) alignment.

    python results/frame_step_errors.py [--out FILE.md] LABEL=RUN_DIR [LABEL=RUN_DIR ...]

RUN_DIR is a folder bench.py wrote (config.yaml, trajectory.txt); the ground truth is the sequence's own
groundtruth.txt. Per run: ATE (Sim(3), cm); the ground truth's median camera step (cm per frame) and step rotation
(deg); the RMS and median error of the aligned camera centres' steps (cm); the RMS error of each step's rotation
(deg). A step error far above the true step, with ATE of the same size, is jitter of each frame's pose rather than
drift. `results/rolling_shutter_notes.md` (session 21) reads these figures for the handheld box replay.

With --conditioning, a second table says how well ATE itself is conditioned on the run: the ground truth's extent
(cm, the largest of its three ranges); the orientation the position-only Sim(3) alignment leaves between the
aligned estimate and the truth (deg, the angle of their chordal mean relative rotation: a few degrees where the path
is large against its errors, tens where a path of a few centimetres lets the alignment turn it to fit its noise);
the rotation drift, alignment-free (deg, RMS over the frames of the angle between the estimated and the true
rotation from the middle frame); and ATE split into its slow part (the error smoothed over 15 frames) and the
rest (RMS, cm; ATE^2 is about the sum of their squares).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from dy3dgs import registry
from dy3dgs.eval.ate import ate
from dy3dgs.eval.trajectory_io import read_tum_trajectory
from dy3dgs.report.records import write_text_atomic


def _angle_deg(R: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations -> (n,) rotation angles (deg)."""
    return np.degrees(np.arccos(np.clip((np.trace(R, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)))


def _aligned(run_dir: Path):
    """The Sim(3) ATE result of one run folder against its sequence's ground truth (aligned_est, gt_matched)."""
    cfg = OmegaConf.load(run_dir / "config.yaml")
    sequence = registry.build("dataset", cfg.seq)
    return ate(read_tum_trajectory(Path(sequence.root) / "groundtruth.txt"),
               read_tum_trajectory(run_dir / "trajectory.txt"))


def step_errors(run_dir: Path) -> dict:
    """The figures of one run folder (see the module docstring)."""
    result = _aligned(run_dir)
    est, gt = result.aligned_est.poses, result.gt_matched.poses
    step_est, step_gt = np.diff(est[:, :3, 3], axis=0), np.diff(gt[:, :3, 3], axis=0)
    centre_error = np.linalg.norm(step_est - step_gt, axis=1)
    rel_est = np.einsum("nji,njk->nik", est[:-1, :3, :3], est[1:, :3, :3])
    rel_gt = np.einsum("nji,njk->nik", gt[:-1, :3, :3], gt[1:, :3, :3])
    rotation_error = _angle_deg(np.einsum("nji,njk->nik", rel_gt, rel_est))
    return {"ate_cm": 100 * result.rmse_m, "frames": len(est),
            "gt_step_cm": 100 * float(np.median(np.linalg.norm(step_gt, axis=1))),
            "gt_step_deg": float(np.median(_angle_deg(rel_gt))),
            "centre_step_error_rms_cm": 100 * float(np.sqrt(np.mean(centre_error ** 2))),
            "centre_step_error_median_cm": 100 * float(np.median(centre_error)),
            "rotation_step_error_rms_deg": float(np.sqrt(np.mean(rotation_error ** 2)))}


def _chordal_mean_angle_deg(R: np.ndarray) -> float:
    """Angle (deg) of the chordal mean of (n, 3, 3) rotations (their sum projected onto SO(3))."""
    u, _, vt = np.linalg.svd(R.sum(axis=0))
    mean = u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))]) @ vt
    return float(_angle_deg(mean[None])[0])


def conditioning(run_dir: Path, smooth_frames: int = 15) -> dict:
    """The --conditioning figures of one run folder (see the module docstring)."""
    result = _aligned(run_dir)
    est, gt = result.aligned_est.poses, result.gt_matched.poses
    offset = _chordal_mean_angle_deg(np.einsum("nji,njk->nik", gt[:, :3, :3], est[:, :3, :3]))
    mid = len(est) // 2
    rel_est = np.einsum("ji,njk->nik", est[mid, :3, :3], est[:, :3, :3])
    rel_gt = np.einsum("ji,njk->nik", gt[mid, :3, :3], gt[:, :3, :3])
    drift = _angle_deg(np.einsum("nji,njk->nik", rel_gt, rel_est))
    error = 100 * (est[:, :3, 3] - gt[:, :3, 3])
    half = smooth_frames // 2
    padded = np.pad(error, ((half, half), (0, 0)), mode="edge")
    slow = np.stack([np.convolve(padded[:, j], np.ones(smooth_frames) / smooth_frames, mode="valid")
                     for j in range(3)], axis=1)
    rms = lambda x: float(np.sqrt(np.mean(np.sum(x ** 2, axis=1))))  # noqa: E731
    return {"ate_cm": 100 * result.rmse_m, "extent_cm": 100 * float(np.ptp(gt[:, :3, 3], axis=0).max()),
            "orientation_offset_deg": offset, "rotation_drift_rms_deg": float(np.sqrt(np.mean(drift ** 2))),
            "slow_cm": rms(slow), "fast_cm": rms(error - slow)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", metavar="LABEL=RUN_DIR")
    parser.add_argument("--out", type=Path, help="also write the table to this markdown file")
    parser.add_argument("--title", default="Frame-to-frame step errors")
    parser.add_argument("--how", default="", help="how the runs were made (written above the table)")
    parser.add_argument("--conditioning", action="store_true",
                        help="add the table of the path's extent, alignment and slow / fast error")
    args = parser.parse_args()
    lines = ["| run | frames | ATE (cm) | true step (cm) | true step (deg) | centre step error RMS / median (cm) | "
             "rotation step error RMS (deg) |", "| --- | --- | --- | --- | --- | --- | --- |"]
    runs = [(label or folder, Path(folder)) for label, _, folder in (spec.rpartition("=") for spec in args.runs)]
    for label, folder in runs:
        e = step_errors(folder)
        lines.append(f"| {label} | {e['frames']} | {e['ate_cm']:.2f} | {e['gt_step_cm']:.2f} | "
                     f"{e['gt_step_deg']:.3f} | {e['centre_step_error_rms_cm']:.3f} / "
                     f"{e['centre_step_error_median_cm']:.3f} | {e['rotation_step_error_rms_deg']:.3f} |")
    if args.conditioning:
        lines += ["", "| run | ATE (cm) | true path extent (cm) | orientation left by the alignment (deg) | "
                  "rotation drift RMS (deg) | ATE slow (15 frames) / fast (cm) |", "| --- | --- | --- | --- | --- | --- |"]
        for label, folder in runs:
            c = conditioning(folder)
            lines.append(f"| {label} | {c['ate_cm']:.2f} | {c['extent_cm']:.1f} | "
                         f"{c['orientation_offset_deg']:.1f} | {c['rotation_drift_rms_deg']:.2f} | "
                         f"{c['slow_cm']:.2f} / {c['fast_cm']:.2f} |")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.out:
        header = ("<!-- written by python results/frame_step_errors.py; edit the command, not the table -->\n"
                  f"# {args.title}\n\n" + (f"{args.how}\n\n" if args.how else ""))
        write_text_atomic(args.out, header + text)


if __name__ == "__main__":
    main()
