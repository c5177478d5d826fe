"""Learning rates for few steps per keyframe: does a larger rate buy more per Adam step?

A full run's concurrent mapper gives most keyframes `keep_up_min_iterations` (6) steps, so a rate that converges
faster per step would be worth more there than in the 12-step tuning runs. Measured on the mapper alone
(dy3dgs.eval.map_gates.mapper_alone: ground-truth poses, masks and sensor depth; sync mode, so the figures are the
same on any machine), tuning seed 10, 120 frames, a keyframe every 10th, 6 steps each. Writes
results/mapping/learning_rates.md.

Run from the repository root:  python results/mapping/make_learning_rates.py
"""

from __future__ import annotations

import os
from pathlib import Path

from dy3dgs.data.synthetic import write_sequence
from dy3dgs.data.tum import TumSequence
from dy3dgs.eval.map_gates import mapper_alone
from dy3dgs.report.records import write_text_atomic

HERE = Path(__file__).resolve().parent
SETTINGS = {"default": {}, "lr_colors x2 (0.1)": {"lr_colors": 0.1}, "lr_colors x4 (0.2)": {"lr_colors": 0.2},
            "lr_opacity x2 (0.2)": {"lr_opacity": 0.2}, "lr_means x2 (0.006)": {"lr_means": 0.006},
            "lr_log_scales x2 (0.02)": {"lr_log_scales": 0.02}}


def main() -> None:
    cache = Path(os.environ.get("DY3DGS_CACHE", "~/.cache/dy3dgs")).expanduser()
    rows = []
    for preset in ("walking", "balloon"):
        sequence = TumSequence(str(write_sequence(cache, preset, "tum", frames=120, seed=10)), resize=[320, 240])
        for name, setting in SETTINGS.items():
            scores, _, _ = mapper_alone(sequence, "paper", keyframe_every=10, iterations=6, **setting)
            rows.append(f"| {preset} s10 | {name} | {scores['psnr_static_held_out']:.2f} dB | "
                        f"{scores['psnr_static_keyframes']:.2f} dB |")
            print(rows[-1], flush=True)
    md = ["<!-- written by python results/mapping/make_learning_rates.py -->",
          "# Learning rates for few steps per keyframe (mapper alone: ground-truth poses, masks and sensor depth; "
          "tuning seed 10, 120 frames, a keyframe every 10th, 6 steps each)", "",
          "| sequence | setting | PSNR static held-out | PSNR static keyframes |", "| --- | --- | --- | --- |",
          *rows, ""]
    write_text_atomic(HERE / "learning_rates.md", "\n".join(md))


if __name__ == "__main__":
    main()
