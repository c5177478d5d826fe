"""The dynamic-mask strip: the flow, depth and fused masks (and the ground truth, where the sequence has it)
on a few frames of one sequence, each mask from a tracker run with that mask strategy.

    python -m dy3dgs.report.mask_figure [--seq synth_walking] [--frames 10 20 30] [--out PATH] [OVERRIDE ...]

OVERRIDEs are Hydra overrides of the run recipe (conf/config.yaml), e.g. `flow=farneback` or `data_root=DIR`.
Mapping is off (the masks come from the tracking front end). The ground-truth mask is read for the figure only.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from dy3dgs.report.plots import mask_strip

REPO = Path(__file__).resolve().parents[2]
MASK_KINDS = ("flow", "depth", "fused")


def _compose(overrides: Sequence[str]):
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def tracker_for_run(overrides: Sequence[str]):
    """-> (the sequence, a Tracker with its components) of the run recipe with `overrides` (Hydra key=value
    strings) and mapping off: the tracker alone, as the mask tools run it frame by frame."""
    from omegaconf import OmegaConf

    from dy3dgs.pipeline import build_components
    from dy3dgs.tracking.tracker import Tracker

    cfg = _compose(["mapping.enabled=false", *overrides])
    sequence, flow, depth, mask, pose = build_components(cfg)
    return sequence, Tracker(sequence.intrinsics, flow, depth, mask, pose,
                             **OmegaConf.to_container(cfg.tracking, resolve=True))


def masks_on_frames(seq: str, frames: Sequence[int], kinds: Sequence[str] = MASK_KINDS,
                    overrides: Sequence[str] = ()) -> tuple[list[np.ndarray], dict[str, list[np.ndarray]]]:
    """Run the tracker once per mask strategy over frames 0..max(frames) of `seq`; -> (rgb of each requested
    frame, {kind: [HxW bool mask per requested frame]}, plus "ground truth" when the sequence has masks)."""
    wanted = sorted(set(int(f) for f in frames))
    rgbs: list[np.ndarray] = []
    masks: dict[str, list[np.ndarray]] = {}
    for kind in kinds:
        sequence, tracker = tracker_for_run([f"seq={seq}", f"mask={kind}", *overrides])
        collected = []
        for index in range(min(len(sequence), wanted[-1] + 1)):
            frame = sequence.frame(index)
            result = tracker.track(frame)
            if index in wanted:
                collected.append(np.asarray(result.mask, dtype=bool))
                if kind == kinds[0]:
                    rgbs.append(frame.rgb)
        masks[kind] = collected
        if kind == kinds[0]:
            mask_for = sequence.ground_truth().mask_for
            if mask_for is not None:
                truth = [mask_for(i) for i in wanted[: len(collected)]]
                if all(t is not None for t in truth):
                    masks["ground truth"] = [np.asarray(t, dtype=bool) for t in truth]
    if "ground truth" in masks:  # ground truth last, after the estimates
        masks["ground truth"] = masks.pop("ground truth")
    return rgbs, masks


def make_mask_strip(path: str | Path, seq: str = "synth_walking", frames: Sequence[int] = (10, 20, 30),
                    overrides: Sequence[str] = ()) -> Path:
    """Write the mask strip PNG of `seq` at `frames` to `path`."""
    rgbs, masks = masks_on_frames(seq, frames, overrides=overrides)
    if not rgbs:
        raise ValueError(f"{seq} has none of the frames {list(frames)}")
    titles = [f"{seq} #{i}" for i in sorted(set(frames))[: len(rgbs)]]
    return mask_strip(rgbs, masks, path, frame_titles=titles)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dy3dgs.report.mask_figure", description=__doc__.split("\n")[0])
    parser.add_argument("--seq", default="synth_walking", help="conf/seq entry (default synth_walking)")
    parser.add_argument("--frames", type=int, nargs="+", default=[10, 20, 30], help="frame indices to show")
    parser.add_argument("--out", default="results/figures/mask_strip.png", help="output PNG")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. flow=farneback")
    args = parser.parse_args(argv)
    path = make_mask_strip(args.out, args.seq, args.frames, args.overrides)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
