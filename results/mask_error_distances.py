"""Where a run's dynamic-mask errors lie: false positives and false negatives by their distance to the true
mask's boundary (at the frame's resolution), as shares of the union of estimate and truth.

    python results/mask_error_distances.py synth_walking 10 150 [OVERRIDE ...]

Arguments: the sequence, its generator seed (use tuning seeds, 10-13), the number of frames; OVERRIDEs are Hydra
overrides of the run recipe (e.g. tracking.mask_colour_band_px=0). Mapping is off. The ground-truth masks are read
for scoring only.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from dy3dgs.report.mask_figure import tracker_for_run  # noqa: E402

BINS_PX = [0, 2, 4, 8, 16, 32, np.inf]


def main(argv: list[str]) -> None:
    if len(argv) < 3:
        raise SystemExit(__doc__)
    seq, seed, frames = argv[0], int(argv[1]), int(argv[2])
    sequence, tracker = tracker_for_run([f"seq={seq}", f"seq.seed={seed}", f"seq.frames={frames}", *argv[3:]])
    mask_for = sequence.ground_truth().mask_for
    if mask_for is None:
        raise SystemExit(f"{seq} has no ground-truth masks")
    fp_hist, fn_hist, tp = np.zeros(len(BINS_PX) - 1), np.zeros(len(BINS_PX) - 1), 0
    for index in range(len(sequence)):
        result = tracker.track(sequence.frame(index))
        truth = mask_for(index) if index > 0 else None  # frame 0 has no flow and so no mask
        if truth is None:
            continue
        truth, estimate = truth.astype(bool), np.asarray(result.mask, bool)
        outside = cv2.distanceTransform((~truth).astype(np.uint8), cv2.DIST_L2, 3)
        inside = cv2.distanceTransform(truth.astype(np.uint8), cv2.DIST_L2, 3)
        fp_hist += np.histogram(outside[estimate & ~truth], BINS_PX)[0]
        fn_hist += np.histogram(inside[truth & ~estimate], BINS_PX)[0]
        tp += int((estimate & truth).sum())
    union = tp + fp_hist.sum() + fn_hist.sum()
    print(f"{seq} seed {seed}, {frames} frames: IoU {tp / union:.3f}, precision {tp / (tp + fp_hist.sum()):.3f}, "
          f"recall {tp / (tp + fn_hist.sum()):.3f}")
    print("| distance to the true boundary (px) | " + " | ".join(
        f"{a:g}-{b:g}" for a, b in zip(BINS_PX[:-1], BINS_PX[1:])) + " |")
    print("|---" * len(BINS_PX) + "|")
    print("| false positives (share of union) | " + " | ".join(f"{v / union:.3f}" for v in fp_hist) + " |")
    print("| false negatives (share of union) | " + " | ".join(f"{v / union:.3f}" for v in fn_hist) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
