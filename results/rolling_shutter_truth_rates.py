"""Diagnosis only, never a default: the rolling-shutter correction fed the ground truth's rotation rate.

    python results/rolling_shutter_truth_rates.py [--where both|pose|ba] -- <bench.py overrides>
    e.g. ... --where both -- seq=synth_box seq.seed=10 seq.frames=300 tracking.rolling_shutter_s=0.02 \
             +seq.knobs.trajectory=../shared/data/real/handheld_trajectory/groundtruth.txt

The tracker's own rate (the motion prior in the pose solve, a central difference of tracked frames in bundle
adjustment) is replaced by the ground truth's rotation over the frame interval on either side of the frame
(`--where`: pose solve, bundle adjustment, or both). This says whether the correction's model fits the sequence,
apart from how well the tracker knows its rotation rate. Prints the run's Sim(3) ATE (cm); writes the run under
/tmp.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir
from scipy.spatial.transform import Rotation, Slerp

import dy3dgs.pipeline as pipeline
from dy3dgs.tracking.local_map import LocalMap
from dy3dgs.tracking.rolling_shutter import correct_rolling_shutter
from dy3dgs.tracking.tracker import Tracker

CONF = Path(__file__).resolve().parents[1] / "conf"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--where", choices=("both", "pose", "ba"), default="both")
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=args.overrides + ["mapping.enabled=false", "save_figures=false"])
    gt = pipeline.build_components(cfg)[0].ground_truth().trajectory
    slerp = Slerp(gt.timestamps, Rotation.from_matrix(gt.poses[:, :3, :3]))

    def truth_rate(stamp: float, half_s: float = 1 / 30) -> tuple[np.ndarray, float]:
        R_before, R_after = slerp([stamp - half_s, stamp + half_s]).as_matrix()
        return R_after.T @ R_before, 2 * half_s  # R_c1_c0 over the interval, its length

    def pose_side(self, uv, T_c1_c0, frame_dt_s):
        if self.fe.rolling_shutter_s <= 0 or frame_dt_s <= 0 or args.where == "ba":
            return uv
        R, dt = truth_rate(self._last_timestamp)
        return correct_rolling_shutter(uv, self.K, self.proc.height, R, self.fe.rolling_shutter_s, dt)

    def ba_side(self, kf):
        slot = self._kf_slots.get(kf)
        if slot is None or args.where == "pose":
            return None
        return truth_rate(self.frames[slot][0])

    Tracker._global_shutter = pose_side
    LocalMap._rotation_rate = ba_side
    with tempfile.TemporaryDirectory() as tmp:
        cfg.records_dir = str(Path(tmp) / "records")
        metrics = pipeline.run(cfg, Path(tmp) / "run", progress=False)
    print(f"{args.where}: Sim(3) ATE {100 * metrics['ate_rmse_sim3_m']:.2f} cm")


if __name__ == "__main__":
    main()
