"""Diagnosis only, never a feature: a full `bench.py` run whose mapper is handed ground truth in place of one of
the tracker's estimates, to find which input limits the map (issue 13). The tracker itself sees nothing of it.

    python results/mapping/diagnose_full_run.py --mask {estimate,truth,union,intersection} [--truth-poses]
        [--truth-depth-scale S] -- seq=synth_walking seq.seed=10 seq.frames=300 [depth=sensor] hydra.run.dir=DIR

--mask: the keyframe's dynamic mask the mapper gets: the tracker's (estimate), the ground-truth one (truth),
  estimate | truth (union: the estimate without its misses) or estimate & truth (intersection: without its false
  alarms).
--truth-poses: keyframe poses from the ground truth, expressed relative to the first frame (RGB-D only: a
  monocular estimate has its own scale); the tracker's pose updates are then ignored.
--truth-depth-scale S: keyframe depth = the sensor depth / S (S: the run's Sim(3) scale, `ate_scale` of a plain
  run), for a monocular run.
Scores are the run's own (metrics.json: psnr_static_heldout at the tracker's poses, on ground-truth static pixels).
The GUIDE forbids ground truth in an estimate; this script exists to measure what an estimate costs, and its runs
are labelled as such wherever they are quoted (results/mapping/full_run_levers.md).
"""

from __future__ import annotations

import argparse
import runpy
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mask", choices=("estimate", "truth", "union", "intersection"), default="estimate")
    parser.add_argument("--truth-poses", action="store_true")
    parser.add_argument("--truth-depth-scale", type=float, default=None)
    parser.add_argument("overrides", nargs="*", help="bench.py overrides (after --)")
    args = parser.parse_args()

    import dy3dgs.mapping.mapper as mapper_module
    import dy3dgs.pipeline as pipeline

    state: dict = {}
    check = pipeline.check_ground_truth

    def keep_sequence(sequence) -> None:  # the pipeline calls this once, before the first frame
        check(sequence)
        state["sequence"], state["truth"] = sequence, sequence.ground_truth()

    pipeline.check_ground_truth = keep_sequence
    add = mapper_module.Mapper.add_keyframe

    def add_with_truth(self, kf) -> None:
        truth, sequence = state["truth"], state["sequence"]
        gt_mask = truth.mask_for(kf.index)
        kf.dynamic_mask = {"estimate": kf.dynamic_mask, "truth": gt_mask, "union": kf.dynamic_mask | gt_mask,
                           "intersection": kf.dynamic_mask & gt_mask}[args.mask]
        if args.truth_poses:
            poses, times = truth.trajectory.poses, truth.trajectory.timestamps
            nearest = lambda t: poses[int(np.argmin(np.abs(times - t)))]  # noqa: E731
            if "origin" not in state:
                state["origin"] = np.linalg.inv(nearest(sequence.timestamps()[0]))
            kf.T_wc = state["origin"] @ nearest(kf.timestamp)
        if args.truth_depth_scale:
            kf.depth = (sequence.frame(kf.index).depth / args.truth_depth_scale).astype(np.float32)
        add(self, kf)

    mapper_module.Mapper.add_keyframe = add_with_truth
    if args.truth_poses:
        mapper_module.Mapper.update_poses = lambda self, poses: None
    sys.argv = ["bench.py", *args.overrides]
    runpy.run_path(str(REPO / "bench.py"), run_name="__main__")


if __name__ == "__main__":
    main()
