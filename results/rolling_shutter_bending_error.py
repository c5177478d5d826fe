"""Diagnosis: how well the tracker's per-frame rolling-shutter bending (`tracking.rolling_shutter_estimate`) matches
the truth's rotation over the readout.

    python results/rolling_shutter_bending_error.py [--readout-s 0.02] -- <bench.py overrides>
    e.g. ... -- seq=synth_box seq.seed=10 seq.frames=300 \
             +seq.knobs.trajectory=../shared/data/real/handheld_trajectory/groundtruth.txt

Runs the sequence with the estimate on (mapping off) and wraps `rolling_shutter.refine_pose_bending` to log each
solve. The truth's bending is its rotation over the readout: the rotation between the ground truth's poses 10 ms
either side of the frame's instant (slerp), scaled to `--readout-s` (the generator's 20 ms by default). Prints the
run's Sim(3) ATE, the medians of |truth| and |estimate - truth| by tenths of the run, the per-axis correlation,
and the share of frames whose bending passed the significance test. The truth only ever reaches this printout.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir
from scipy.spatial.transform import Rotation, Slerp

import dy3dgs.pipeline as pipeline
import dy3dgs.tracking.tracker as tracker_module

CONF = Path(__file__).resolve().parents[1] / "conf"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--readout-s", type=float, default=0.02)
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=args.overrides + ["mapping.enabled=false", "save_figures=false",
                                                            "tracking.rolling_shutter_estimate=always"])
    gt = pipeline.build_components(cfg)[0].ground_truth().trajectory
    slerp = Slerp(gt.timestamps, Rotation.from_matrix(gt.poses[:, :3, :3]))
    solve_bending = tracker_module.refine_pose_bending
    trackers: list = []
    log: list[tuple[np.ndarray, np.ndarray, float]] = []

    def logged(*a, **k):
        solve = solve_bending(*a, **k)
        t, half = trackers[-1]._last_timestamp, 0.01
        R_before, R_after = slerp(np.clip([t - half, t + half], gt.timestamps[0], gt.timestamps[-1])).as_matrix()
        rate = Rotation.from_matrix(R_after.T @ R_before).as_rotvec() / (2 * half)  # points' rotation, rad/s
        log.append((solve.bending, rate * args.readout_s, solve.significance))
        return solve

    init = tracker_module.Tracker.__init__

    def remembered(self, *a, **k):
        init(self, *a, **k)
        trackers.append(self)

    tracker_module.refine_pose_bending = logged
    tracker_module.Tracker.__init__ = remembered
    with tempfile.TemporaryDirectory() as tmp:
        cfg.records_dir = str(Path(tmp) / "records")
        metrics = pipeline.run(cfg, Path(tmp) / "run", progress=False)
    estimate = np.array([b for b, _, _ in log])
    truth = np.array([t for _, t, _ in log])
    significance = np.array([s for _, _, s in log])
    error = np.linalg.norm(estimate - truth, axis=1)
    print(f"Sim(3) ATE {100 * metrics['ate_rmse_sim3_m']:.2f} cm; {len(log)} solves, "
          f"{(significance >= tracker_module.BENDING_SIGNIFICANCE).mean():.0%} significant")
    print("tenth | median |truth| rad | median |estimate - truth| rad")
    for i, part in enumerate(np.array_split(np.arange(len(log)), 10)):
        print(f"{i + 1:5d} | {np.median(np.linalg.norm(truth[part], axis=1)):.4f} | {np.median(error[part]):.4f}")
    print("correlation per axis (x, y, z): " + ", ".join(
        f"{np.corrcoef(estimate[:, a], truth[:, a])[0, 1]:.2f}" for a in range(3)))


if __name__ == "__main__":
    main()
