"""The mapper alone on the tuning seeds: which mapping settings buy held-out static PSNR, and at what cost.

Mapper measured alone, as in make_ghosting.py: keyframes every 10th frame of a generated sequence with the
ground-truth poses, the ground-truth dynamic masks (standing in for the fused mask) and the sensor depth, loss=paper,
scored at 320x240 on the ground-truth static pixels of every keyframe and of every held-out frame between them.
Only generator seeds 10 and 11 are used here (tables report seeds 0-2). Each setting is a set of overrides of
conf/mapping/default.yaml; times are per optimised keyframe in sync mode, on whatever load the machine has (the
1-minute load average is written beside each), so compare them within one run of this script only.

Run from the repository root:  python results/mapping/make_tuning.py   [--seeds 10 11 --frames 120]
(the committed tuning.md is seed 10 only: the shared machine left no time for seed 11)
Writes results/mapping/tuning.json and tuning.md.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from dy3dgs.eval.map_gates import mapper_alone as run  # the mapper-alone run of make_ghosting.py and the gates

REPO = Path(__file__).resolve().parents[2]

# name -> overrides of conf/mapping/default.yaml
SETTINGS = {
    "low (the former default: 160x120, window views only)": {"resolution": [160, 120], "past_views": 0,
                                                             "error_weighted_views": False, "max_gaussians": 30000,
                                                             "seed_depth_margin": 0.1},
    "320x240, window views only": {"past_views": 0, "error_weighted_views": False, "seed_depth_margin": 0.1},
    "320x240, 160x120 training crops": {"train_crop": [160, 120]},
    "default (320x240, error-weighted views, 1 past view, seed_depth_margin 0.3)": {},
    "default + exposure compensation": {"exposure_compensation": True},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--preset", default="walking")
    parser.add_argument("--seeds", nargs="+", type=int, default=[10])
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--out", default=str(REPO / "results" / "mapping"))
    args = parser.parse_args()
    from dy3dgs.data.synthetic import write_sequence
    from dy3dgs.data.tum import TumSequence
    from dy3dgs.report.records import provenance

    cache = Path(os.environ.get("DY3DGS_CACHE", "~/.cache/dy3dgs")).expanduser()
    rows = []
    for seed in args.seeds:
        sequence = TumSequence(str(write_sequence(cache, args.preset, "tum", frames=args.frames, seed=seed)),
                               resize=[320, 240])
        for name, overrides in SETTINGS.items():
            start = time.perf_counter()
            result, _, _ = run(sequence, "paper", "cpu", 10, **overrides)
            row = {"setting": name, "overrides": overrides, "seed": seed, "wall_s": time.perf_counter() - start,
                   "load_average_1min": os.getloadavg()[0], **result}
            rows.append(row)
            print(f"s{seed} {name}: held-out {row['psnr_static_held_out']:.2f} dB, "
                  f"{row['mapping_ms_per_kf']:.0f} ms/kf (load {row['load_average_1min']:.1f})", flush=True)
    out = Path(args.out)
    record = {"what": f"mapper alone (GT poses, GT masks, sensor depth), synthetic {args.preset}, {args.frames} "
                      "frames, keyframe every 10th, loss=paper, scored at 320x240 on GT static pixels",
              "seeds": args.seeds, "rows": rows, **provenance()}
    (out / "tuning.json").write_text(json.dumps(record, indent=2) + "\n")
    lines = [f"# {record['what']}", "",
             f"Written by `python results/mapping/make_tuning.py --seeds {' '.join(map(str, args.seeds))}` "
             "(tuning seeds only). Times: ms per optimised keyframe, sync mode, under the load shown.", "",
             "| setting | " + " | ".join(f"held-out PSNR s{s} | SSIM s{s} | keyframes PSNR s{s} | ms/kf s{s} (load)"
                                         for s in args.seeds) + " | mean held-out |",
             "| --- |" + " --- | --- | --- | --- |" * len(args.seeds) + " --- |"]
    for name in SETTINGS:
        cells, held = [], []
        for seed in args.seeds:
            r = next(r for r in rows if r["setting"] == name and r["seed"] == seed)
            held.append(r["psnr_static_held_out"])
            cells.append(f"{r['psnr_static_held_out']:.2f} | {r['ssim_static_held_out']:.3f} | "
                         f"{r['psnr_static_keyframes']:.2f} | {r['mapping_ms_per_kf']:.0f} "
                         f"({r['load_average_1min']:.1f})")
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {np.mean(held):.2f} |")
    (out / "tuning.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
