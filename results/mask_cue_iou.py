"""How good each cue inside a run's dynamic mask is: the final mask's IoU in frame t, and, in frame t-1 at the
processing resolution, the mask strategy's own output, its flow cue and its depth cue, each against the true mask.

    python results/mask_cue_iou.py synth_balloon 10 150 [OVERRIDE ...]

Arguments: the sequence, its generator seed (use tuning seeds, 10-13), the number of frames; OVERRIDEs are Hydra
overrides of the run recipe (e.g. depth=learned mask.depth_gate_per_object=false). Mapping is off. The
ground-truth masks are read for scoring only. Prints one markdown table row per mask.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from dy3dgs.report.mask_figure import tracker_for_run  # noqa: E402


class _Recorder:
    """The mask strategy, keeping the MaskResult of its latest call."""

    def __init__(self, inner) -> None:
        self.inner, self.last = inner, None

    def __getattr__(self, key):
        return getattr(self.inner, key)

    def __call__(self, inputs):
        self.last = self.inner(inputs)
        return self.last


def main(argv: list[str]) -> None:
    if len(argv) < 3:
        raise SystemExit(__doc__)
    seq, seed, frames = argv[0], int(argv[1]), int(argv[2])
    sequence, tracker = tracker_for_run([f"seq={seq}", f"seq.seed={seed}", f"seq.frames={frames}", *argv[3:]])
    recorder = _Recorder(tracker.mask)
    tracker.mask = recorder
    mask_for = sequence.ground_truth().mask_for
    if mask_for is None:
        raise SystemExit(f"{seq} has no ground-truth masks")
    counts: dict[str, np.ndarray] = {}

    def add(name: str, estimate: np.ndarray, truth: np.ndarray) -> None:
        c = counts.setdefault(name, np.zeros(3))
        c += [(estimate & truth).sum(), (estimate & ~truth).sum(), (~estimate & truth).sum()]

    for index in range(len(sequence)):
        recorder.last = None
        result = tracker.track(sequence.frame(index))
        if index == 0:
            continue  # no flow, no mask
        truth_now = mask_for(index)
        if truth_now is not None:
            add("final mask (frame t)", np.asarray(result.mask, bool), truth_now.astype(bool))
        truth_before, r = mask_for(index - 1), recorder.last
        if truth_before is None or r is None:
            continue
        h, w = r.mask.shape
        truth = cv2.resize(truth_before.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST).astype(bool)
        add("strategy's mask (frame t-1)", r.mask, truth)
        if r.flow_mask is not None:
            add("flow cue (frame t-1)", r.flow_mask, truth)
        if r.depth_mask is not None:
            add("depth cue (frame t-1)", r.depth_mask, truth)
    label = f"{seq} s{seed} {' '.join(argv[3:]) or '(defaults)'}"
    for name, (tp, fp, fn) in counts.items():
        print(f"| {label} | {name} | {tp / (tp + fp + fn):.3f} | {tp / max(tp + fp, 1):.3f} | {tp / max(tp + fn, 1):.3f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
