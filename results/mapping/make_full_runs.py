"""Map quality in full runs (estimated poses and masks, monocular default): loss=paper vs loss=uniform.

For each scene and generator seed it runs `bench.py` twice (loss=paper, loss=uniform; everything else default,
300 frames) unless the run folder already holds a finished metrics.json, then writes

  <out>/<name>.json   every run's image metrics (static PSNR / SSIM on keyframes and on held-out frames),
                      ATE, mapping ms per keyframe, FPS, and the paper - uniform gains
  <out>/<name>.md     the same as a table, with the commands
  <out>/<name>_<scene>_s<seed>.png   the ghosting figure: the same held-out frames rendered from both maps
                      (each at its own run's estimated pose), beside the input with the dynamic mask drawn

The figures are rendered from the runs' exported maps (map.ply) and trajectories (trajectory.txt); the scores in
the tables are the runs' own metrics.json. Ground truth is read only for scoring: the mask that decides which
pixels count, and nothing else.

Run from the repository root:
  python results/mapping/make_full_runs.py --seeds 10 --work /tmp/m13/full      # tuning seed
  python results/mapping/make_full_runs.py --seeds 0 1 2 --name full_runs       # the reported seeds
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
SCENES = ("walking", "balloon", "box")
KEYS = ("psnr_static", "ssim_static", "psnr_static_heldout", "ssim_static_heldout", "heldout_views",
        "ate_rmse_m", "mapping_ms_per_kf", "tracking_fps", "fps_end_to_end", "keyframes", "optimised_keyframes",
        "gaussians", "wall_s")


def command(scene: str, seed: int, loss: str, frames: int, run_dir: Path, records: Path, extra: list[str]) -> list:
    return [sys.executable, "bench.py", f"seq=synth_{scene}", f"seq.seed={seed}", f"seq.frames={frames}",
            f"loss={loss}", "save_figures=true", f"hydra.run.dir={run_dir}", f"records_dir={records}", *extra]


def ensure_run(cmd: list, run_dir: Path) -> dict:
    metrics = run_dir / "metrics.json"
    if not (metrics.exists() and json.loads(metrics.read_text()).get("status") == "ok"):
        print(" ".join(cmd[1:]), flush=True)
        subprocess.run(cmd, cwd=REPO, check=True)
    return json.loads(metrics.read_text())


def figure(path: Path, scene: str, seed: int, frames: int, runs: dict[str, Path], metrics: dict[str, dict],
           views: int = 3) -> list[int]:
    """The frames with the most dynamic pixels, rendered from each loss's map at that run's estimated pose:
    rows = frames, columns = input with mask | loss=paper | loss=uniform (static PSNR of that frame on each)."""
    import cv2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import torch

    from dy3dgs.data.synthetic import write_sequence
    from dy3dgs.data.tum import TumSequence
    from dy3dgs.eval.images import psnr
    from dy3dgs.eval.trajectory_io import read_tum_trajectory
    from dy3dgs.mapping.mapper import _renderer_K
    from dy3dgs.mapping.ply import read_ply
    from dy3dgs.mapping.render.cpu_renderer import CpuRenderer
    from dy3dgs.mapping.views import mask_overlay

    cache = Path(os.environ.get("DY3DGS_CACHE", "~/.cache/dy3dgs")).expanduser()
    sequence = TumSequence(str(write_sequence(cache, scene, "tum", frames=frames, seed=seed)))
    gt = sequence.ground_truth()
    renderer = CpuRenderer()
    maps, trajectories = {}, {}
    for loss, run_dir in runs.items():
        ply = read_ply(run_dir / "map.ply")
        maps[loss] = {"means": torch.from_numpy(ply["means"]), "quats": torch.from_numpy(ply["quats"]),
                      "scales": torch.exp(torch.from_numpy(ply["log_scales"])),
                      "opacities": torch.sigmoid(torch.from_numpy(ply["opacity_logits"])),
                      "colors": torch.from_numpy(np.clip(ply["colors"], 0, 1))}
        trajectories[loss] = read_tum_trajectory(run_dir / "trajectory.txt")
    times = sequence.timestamps()
    # every 5th frame, those with the most dynamic pixels first (where ghosts would show)
    candidates = list(range(1, len(sequence), 5))
    dynamic_share = {i: float(gt.mask_for(i).mean()) for i in candidates}
    shown = sorted(sorted(candidates, key=lambda i: -dynamic_share[i])[:views])
    K = _renderer_K(sequence.intrinsics)[None]
    w, h = sequence.intrinsics.width, sequence.intrinsics.height
    fig, axes = plt.subplots(len(shown), 1 + len(runs), figsize=(4.2 * (1 + len(runs)), 3.4 * len(shown)),
                             squeeze=False)
    for row, index in enumerate(shown):
        frame = sequence.frame(index)
        mask = gt.mask_for(index)
        axes[row, 0].imshow(mask_overlay(frame.rgb, mask))
        axes[row, 0].set_title(f"input, frame {index} (red: dynamic, not scored)", fontsize=9)
        for col, loss in enumerate(runs, start=1):
            traj = trajectories[loss]
            nearest = int(np.argmin(np.abs(traj.timestamps - times[index])))
            viewmat = torch.from_numpy(np.linalg.inv(traj.poses[nearest]).astype(np.float32))[None]
            g = maps[loss]
            with torch.no_grad():
                colors, _, _ = renderer.rasterize(g["means"], g["quats"], g["scales"], g["opacities"], g["colors"],
                                                  viewmat, K, w, h, render_mode="RGB")
            render = np.clip(colors[0].numpy() * 255 + 0.5, 0, 255).astype(np.uint8)
            outline = render.copy()  # outline only: the fill would hide what the map put there
            contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
            cv2.drawContours(outline, contours, -1, (255, 230, 0), 2)
            axes[row, col].imshow(outline)
            axes[row, col].set_title(f"map, loss={loss}: {psnr(render, frame.rgb, ~mask):.1f} dB static "
                                     f"(yellow: where people are)", fontsize=9)
    for ax in axes.flat:
        ax.axis("off")
    p, u = metrics["paper"], metrics["uniform"]
    fig.suptitle(f"synthetic {scene}, generator seed {seed}, {frames} frames, monocular default run: held-out "
                 f"static PSNR paper {p['psnr_static_heldout']:.2f} dB vs uniform {u['psnr_static_heldout']:.2f} dB",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return shown


def table(rows: list[dict], commands: list[str]) -> str:
    lines = ["| scene | seed | loss | PSNR static held-out | SSIM held-out | PSNR static keyframes | SSIM keyframes "
             "| ATE (cm) | mapping ms/kf | optimised / keyframes | Gaussians | tracking FPS | end-to-end FPS |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        m = r["metrics"]
        lines.append(f"| {r['scene']} | {r['seed']} | {r['loss']} | {m['psnr_static_heldout']:.2f} dB | "
                     f"{m['ssim_static_heldout']:.3f} | {m['psnr_static']:.2f} dB | {m['ssim_static']:.3f} | "
                     f"{100 * m['ate_rmse_m']:.2f} | {m['mapping_ms_per_kf']:.0f} | "
                     f"{m['optimised_keyframes']} / {m['keyframes']} | {m['gaussians']} | "
                     f"{m['tracking_fps']:.2f} | {m['fps_end_to_end']:.2f} |")
    return "\n".join(lines + ["", "Commands (one per run; the script runs them when a run folder has no metrics):",
                              "", *[f"    {c}" for c in commands], ""])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenes", nargs="+", default=list(SCENES))
    parser.add_argument("--seeds", nargs="+", type=int, default=[10])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--losses", nargs="+", default=["paper", "uniform"])
    parser.add_argument("--work", default="/tmp/dy3dgs_full_runs", help="run folders <work>/<scene>_<seed>_<loss>")
    parser.add_argument("--out", default=str(REPO / "results" / "mapping"))
    parser.add_argument("--name", default="full_runs_tuning")
    parser.add_argument("--no-figures", action="store_true")
    parser.add_argument("--tracking-only", nargs="*", default=[], metavar="SCENE",
                        help="also run these scenes with mapping.enabled=false (same seeds) and report the paper "
                             "run's end-to-end FPS over that run's (mapping keeping up or not)")
    parser.add_argument("extra", nargs="*", help="further bench.py overrides for every run (key=value)")
    args = parser.parse_args()
    work, out = Path(args.work), Path(args.out)
    rows, commands, figures = [], [], {}
    for scene in args.scenes:
        for seed in args.seeds:
            runs, metrics = {}, {}
            for loss in args.losses:
                run_dir = work / f"{scene}_{seed}_{loss}"
                cmd = command(scene, seed, loss, args.frames, run_dir, work / "records", args.extra)
                commands.append(" ".join(["python", *cmd[1:]]))
                metrics[loss] = ensure_run(cmd, run_dir)
                runs[loss] = run_dir
                rows.append({"scene": scene, "seed": seed, "loss": loss,
                             "metrics": {k: metrics[loss].get(k) for k in KEYS}})
            if not args.no_figures and {"paper", "uniform"} <= set(runs):
                path = out / f"{args.name}_{scene}_s{seed}.png"
                figures[f"{scene}_s{seed}"] = {"path": path.name, "frames": figure(
                    path, scene, seed, args.frames, {k: runs[k] for k in ("paper", "uniform")}, metrics)}
    gains = {}
    for scene in args.scenes:
        for seed in args.seeds:
            by = {r["loss"]: r["metrics"] for r in rows if r["scene"] == scene and r["seed"] == seed}
            if {"paper", "uniform"} <= set(by):
                gains[f"{scene}_s{seed}"] = {
                    "psnr_gain_db_heldout": by["paper"]["psnr_static_heldout"] - by["uniform"]["psnr_static_heldout"],
                    "psnr_gain_db_keyframes": by["paper"]["psnr_static"] - by["uniform"]["psnr_static"]}
    speed = {}
    for scene in args.tracking_only:
        for seed in args.seeds:
            run_dir = work / f"{scene}_{seed}_tracking_only"
            cmd = command(scene, seed, "paper", args.frames, run_dir, work / "records",
                          [*args.extra, "mapping.enabled=false", "save_figures=false"])
            commands.append(" ".join(["python", *cmd[1:]]))
            alone = ensure_run(cmd, run_dir)
            mapped = next(r["metrics"] for r in rows if (r["scene"], r["seed"], r["loss"]) == (scene, seed, "paper"))
            speed[f"{scene}_s{seed}"] = {
                "fps_end_to_end_mapping": mapped["fps_end_to_end"], "fps_end_to_end_tracking_only":
                alone["fps_end_to_end"], "ratio": mapped["fps_end_to_end"] / alone["fps_end_to_end"],
                "ratio_within_run": mapped["fps_end_to_end"] / mapped["tracking_fps"],
                "note": "runs one after the other on the shared machine, not at once: the ratio carries the "
                        "load's drift between them"}
    from dy3dgs.report.records import provenance

    record = {"what": "full runs, monocular default (estimated poses and masks), loss=paper vs loss=uniform",
              "frames": args.frames, "extra_overrides": args.extra, "rows": rows, "gains": gains,
              "figures": figures, "speed": speed, "commands": commands, "load_average_1min_at_write": os.getloadavg()[0],
              **provenance()}
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{args.name}.json").write_text(json.dumps(record, indent=2) + "\n")
    md = [f"# {record['what']}", "", "Written by `python results/mapping/make_full_runs.py "
          f"{' '.join(sys.argv[1:])}`.",
          "Static PSNR/SSIM at the frames' resolution on ground-truth static pixels; held-out = 30 non-keyframe "
          "frames rendered at their estimated poses.", "", table(rows, commands), "## paper - uniform", ""]
    md += [f"- {k}: held-out {v['psnr_gain_db_heldout']:+.2f} dB, keyframes {v['psnr_gain_db_keyframes']:+.2f} dB"
           for k, v in gains.items()]
    md += ["", "## End-to-end FPS with mapping against tracking only", ""]
    md += [f"- {k}: {v['fps_end_to_end_mapping']:.2f} FPS with mapping, {v['fps_end_to_end_tracking_only']:.2f} "
           f"FPS with mapping.enabled=false: ratio {v['ratio']:.2f} (end-to-end / tracking within the mapped run "
           f"{v['ratio_within_run']:.2f})" for k, v in speed.items()]
    md += ["", "Figures: " + ", ".join(f"`{v['path']}` (frames {v['frames']})" for v in figures.values()), ""]
    (out / f"{args.name}.md").write_text("\n".join(md))
    print("\n".join(md))


if __name__ == "__main__":
    main()
