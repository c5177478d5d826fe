"""How well a run knows its frame-to-frame rotation: the rotation of each step against the ground truth's.

    python results/rotation_rate_error.py RUN_DIR [RUN_DIR ...]     (folders bench.py wrote: config.yaml, trajectory.txt)

Per run, medians over its steps (degrees): the ground truth's rotation per frame step, the error of the run's step
rotation, and how much the truth's step rotation changes from one step to the next (a hand's shake). The
rolling-shutter correction needs the rotation rate; `results/rolling_shutter_notes.md` uses these figures.
"""

from __future__ import annotations

import sys

import numpy as np
from omegaconf import OmegaConf

from dy3dgs import registry
from dy3dgs.eval.ate import _associate_and_align
from dy3dgs.eval.trajectory_io import read_tum_trajectory
from dy3dgs.geometry import so3_log


def step_rotations(poses: np.ndarray) -> np.ndarray:
    """(N, 4, 4) T_wc -> (N-1, 3) rotation vectors of R_c1_c0 (rad)."""
    return np.array([so3_log(poses[i + 1][:3, :3].T @ poses[i][:3, :3]) for i in range(len(poses) - 1)])


def main(run_dirs: list[str]) -> None:
    if not run_dirs:
        sys.exit(__doc__)
    print("| run | truth's step rotation (deg) | error of the run's step (deg) | truth's change from step to step (deg) |")
    print("|---|---|---|---|")
    for run in run_dirs:
        cfg = OmegaConf.load(f"{run}/config.yaml")
        truth = registry.build("dataset", cfg.seq).ground_truth().trajectory
        ref, aligned, _ = _associate_and_align(truth, read_tum_trajectory(f"{run}/trajectory.txt"), "sim3", 0.01)
        w_truth, w_run = step_rotations(ref.poses_se3), step_rotations(aligned.poses_se3)
        medians = [np.median(np.linalg.norm(x, axis=1)) for x in (w_truth, w_run - w_truth, np.diff(w_truth, axis=0))]
        print(f"| {run} | " + " | ".join(f"{np.degrees(m):.3f}" for m in medians) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
