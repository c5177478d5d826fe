"""Mask IoU and ATE of mask=none/flow/depth/fused with a depth source, over generated scenes and held-out seeds.

    python -m dy3dgs.depth.mask_ablation --depth learned map --seeds 100 101 102 \
        --scenes synth_walking synth_balloon synth_box [--frames 150] [--out results/depth_network]

Runs `bench.py` once per (depth, scene, seed, mask), one after the other, with the default settings otherwise
(mapping on, monocular), its records kept apart from the project's (`--records`, default
outputs/depth_mask_ablation/records); a cell whose metrics.json exists is not run again. Then writes
`mask_ablation.md` / `mask_ablation.csv` into `--out`: per depth source and mask, per scene and over all, the
mean and spread over seeds of the mask IoU, the ATE RMSE (cm, Sim(3)-aligned), the lost frames, the static-pixel
PSNR of the map at held-out frames (the mapping depth loss L_d is supervised by the source's depth) and, for a
network depth, its agreement with the map on static points (`depth_map_*` metrics, `map_aligned.py`).
Seeds 100-104 are held out from the depth network's training (seeds 1000-1199) and are not the tracker
tables' seeds (0-2) nor its tuning seeds (10, 11).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
MASKS = ("none", "flow", "depth", "fused")


def cell_dir(root: Path, depth: str, scene: str, seed: int, mask: str) -> Path:
    return root / f"{depth}_{scene}_s{seed}_{mask}"


def run_cell(root: Path, records: Path, depth: str, scene: str, seed: int, mask: str, frames: int,
             extra: list[str]) -> dict | None:
    """One bench.py run (skipped when its metrics.json exists) -> its metrics, or None when it failed."""
    out = cell_dir(root, depth, scene, seed, mask)
    metrics_file = out / "metrics.json"
    if not metrics_file.exists():
        command = [sys.executable, str(REPO / "bench.py"), f"seq={scene}", f"seq.seed={seed}", f"seq.frames={frames}",
                   f"depth={depth}", f"mask={mask}", "save_figures=false", f"hydra.run.dir={out}",
                   f"records_dir={records}", *extra]
        print(" ".join(command[1:]), flush=True)
        done = subprocess.run(command, cwd=REPO, env={**os.environ, "PYTHONUNBUFFERED": "1"}, capture_output=True,
                              text=True)
        tail = (done.stdout + done.stderr).strip().splitlines()[-1:] or [""]
        print("  " + tail[0], flush=True)
        if not metrics_file.exists():
            return None
    return json.loads(metrics_file.read_text())


def _mean_std(values: list[float | None]) -> tuple[float | None, float | None, int]:
    v = [x for x in values if x is not None]
    if not v:
        return None, None, 0
    return float(np.mean(v)), float(np.std(v)), len(v)


def _fmt(mean: float | None, std: float | None, scale: float = 1.0, digits: int = 3) -> str:
    return "n/a" if mean is None else f"{mean * scale:.{digits}f} ± {std * scale:.{digits}f}"


def summarise(rows: list[dict], depths: list[str], scenes: list[str]) -> tuple[list[dict], str]:
    """(csv rows, markdown) of the per (depth, mask, scene) means over seeds, with an 'all' scene."""
    table = []
    for depth in depths:
        for mask in MASKS:
            for scene in [*scenes, "all"]:
                cell = [r for r in rows if r["depth"] == depth and r["mask"] == mask
                        and (scene == "all" or r["scene"] == scene)]
                if not cell:
                    continue
                iou = _mean_std([r["mask_iou"] for r in cell])
                ate = _mean_std([r["ate_rmse_m"] for r in cell])
                agree = _mean_std([r.get("depth_map_median_rel_error") for r in cell])
                psnr = _mean_std([r.get("psnr_static_heldout") for r in cell])
                table.append({"depth": depth, "mask": mask, "scene": scene, "runs": len(cell),
                              "failed": sum(r["status"] != "ok" for r in cell),
                              "mask_iou_mean": iou[0], "mask_iou_std": iou[1], "ate_cm_mean": None if ate[0] is None
                              else 100 * ate[0], "ate_cm_std": None if ate[1] is None else 100 * ate[1],
                              "lost_frames_mean": float(np.mean([r["lost_frames"] for r in cell])),
                              "depth_map_median_rel_error": agree[0], "psnr_static_heldout": psnr[0],
                              "seeds": ";".join(str(r["seed"]) for r in cell)})
    lines = []
    for depth in depths:
        lines += [f"### depth={depth}", "",
                  "| mask | scene | runs | mask IoU | ATE RMSE (cm) | lost frames | static PSNR held-out (dB) "
                  "| depth vs map (median rel. error) |",
                  "|---|---|---|---|---|---|---|---|"]
        for t in table:
            if t["depth"] != depth:
                continue
            agree = "n/a" if t["depth_map_median_rel_error"] is None else f"{t['depth_map_median_rel_error']:.3f}"
            psnr = "n/a" if t["psnr_static_heldout"] is None else f"{t['psnr_static_heldout']:.2f}"
            lines.append(f"| {t['mask']} | {t['scene']} | {t['runs']} | "
                         f"{_fmt(t['mask_iou_mean'], t['mask_iou_std'])} | "
                         f"{_fmt(t['ate_cm_mean'], t['ate_cm_std'], digits=2)} | {t['lost_frames_mean']:.1f} | {psnr} | {agree} |")
        lines.append("")
    return table, "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--depth", nargs="+", default=["learned"])
    parser.add_argument("--scenes", nargs="+", default=["synth_walking", "synth_balloon", "synth_box"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[100, 101, 102])
    parser.add_argument("--masks", nargs="+", default=list(MASKS))
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--runs", default=str(REPO / "outputs" / "depth_mask_ablation"))
    parser.add_argument("--out", default=str(REPO / "results" / "depth_network"))
    parser.add_argument("--no-run", action="store_true", help="only summarise the cells already run")
    parser.add_argument("overrides", nargs="*", help="extra bench.py overrides for every run")
    args = parser.parse_args(argv)
    root = Path(args.runs)
    rows = []
    # seeds outermost: a sweep cut short still has every scene and mask for its first seeds
    for seed in args.seeds:
        for scene in args.scenes:
            for depth in args.depth:
                for mask in args.masks:
                    done = (cell_dir(root, depth, scene, seed, mask) / "metrics.json").exists()
                    if args.no_run and not done:
                        continue
                    m = run_cell(root, root / "records", depth, scene, seed, mask, args.frames, args.overrides)
                    if m is None:
                        rows.append({"depth": depth, "scene": scene, "seed": seed, "mask": mask, "status": "crashed",
                                     "mask_iou": None, "ate_rmse_m": None, "lost_frames": args.frames})
                        continue
                    rows.append({"depth": depth, "scene": scene, "seed": seed, "mask": mask, **m})
    table, markdown = summarise(rows, args.depth, args.scenes)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "mask_ablation.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(table[0]))
        writer.writeheader()
        writer.writerows(table)
    command = "python -m dy3dgs.depth.mask_ablation " + " ".join(
        a for a in (argv if argv is not None else sys.argv[1:]) if a != "--no-run")
    header = (f"# Masks with a network depth: IoU and ATE over held-out generator seeds\n\nGenerated by `{command}` "
              f"(dy3dgs/depth/mask_ablation.py); {args.frames} frames per run, monocular, default settings "
              f"otherwise (mapping on). Means ± standard deviation over the seeds run of {', '.join(map(str, args.seeds))} "
              f"(the runs column counts them).\n\n")
    if args.no_run:
        header += ("Summarised with `--no-run` from the cells already run (each by an invocation of this script, "
                   "e.g. with `--masks fused --seeds 100` for a subset); a cell not in the table was not run.\n\n")
    (out / "mask_ablation.md").write_text(header + markdown)
    print(markdown)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
