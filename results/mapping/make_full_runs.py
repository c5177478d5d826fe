"""Map quality in full runs (estimated poses and masks, monocular default): loss=paper vs loss=uniform.

The runs are the cells of conf/experiment/full_runs.yaml (each scene and generator seed with loss=paper and
loss=uniform, 300 frames, everything else default), run by the project's sweep into one records folder per
configuration. This reads their records and writes

  <out>/<name>.json   every run's image metrics (static PSNR / SSIM on keyframes and on held-out frames),
                      ATE, mapping ms per keyframe, FPS, and the paper - uniform gains
  <out>/<name>.md     the same as a table, with each run's command
  <out>/<name>_<scene>_s<seed>.png   the ghosting figure: the same held-out frames rendered from both maps
                      (each at its own run's estimated pose), beside the input with the dynamic mask drawn

A run whose record has no map outputs (no `gaussians`: it ran with `mapping.enabled=false`) is the tracking-only
run of its scene and seed: its end-to-end FPS goes beside the loss=paper run's ("speed"). Every run of the folder
must be complete and ok, one per cell. The figures are rendered from the runs' exported maps (map.ply) and
trajectories (trajectory.txt), so they need the run folders on this machine (else `--no-figures`); the scores in
the tables are the runs' own records. Ground truth is read only for scoring: the mask that decides which pixels
count, and nothing else.

Run from the repository root:
  DY3DGS_RECORDS=records/full_runs_tuning make ablation experiment=full_runs                       # seed 10
  DY3DGS_RECORDS=records/full_runs_tuning make ablation experiment=full_runs \\
      OVERRIDES="seq=synth_walking loss=paper mapping.enabled=false save_figures=false"           # tracking only
  python results/mapping/make_full_runs.py records/full_runs_tuning --name full_runs_tuning
  DY3DGS_RECORDS=records/full_runs make ablation experiment=full_runs OVERRIDES=seq.seed=0,1,2     # reported seeds
  python results/mapping/make_full_runs.py records/full_runs --name full_runs
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

from dy3dgs.errors import Dy3dgsError

REPO = Path(__file__).resolve().parents[2]
EXPERIMENT = "full_runs"
KEYS = ("psnr_static", "ssim_static", "psnr_static_heldout", "ssim_static_heldout", "heldout_views",
        "ate_rmse_m", "mapping_ms_per_kf", "tracking_fps", "fps_end_to_end", "keyframes", "optimised_keyframes",
        "gaussians", "wall_s")
# The experiment's axes: what tells the cells apart, not a setting shared by its runs.
AXES = ("seq", "seq.seed", "loss")


class FullRunsError(Dy3dgsError):
    """The records cannot make the full-runs table (none, a run not ok, two runs in one cell)."""


def _rank(declared):
    """Sort key: the declared values in their order, then any others in their natural order."""
    return lambda value: (declared.index(value), value) if value in declared else (len(declared), value)


def scene_of(record: dict) -> str:
    """The scene of a generated sequence's run: synth_walking -> walking."""
    return str(record.get("sequence", "")).removeprefix("synth_")


def load_runs(records, axes: dict[str, list[str]]) -> tuple[dict, dict]:
    """({(scene, seed, loss): record} of the runs with a map, {(scene, seed): record} of the tracking-only runs),
    each in the experiment's declared order (scene, seed, loss). Raises FullRunsError when there is no run, a run is
    not ok, two runs fall in one cell, or the runs differ in their frame count."""
    latest: dict[str, dict] = {}
    for record in sorted(records, key=lambda r: str(r.get("recorded_at") or "")):
        latest[str(record.get("run_id"))] = record  # a folder and its export hold the same run: it counts once
    mapped, tracking = {}, {}
    for record in latest.values():
        if (record.get("variant") or {}).get("method", "dy3dgs") != "dy3dgs":
            continue
        scene, seed = scene_of(record), record.get("sequence_seed")
        loss = (record.get("variant") or {}).get("loss")
        if record.get("status") != "ok":
            raise FullRunsError(f"run {record.get('run_id')} ({scene} seed {seed} loss={loss}) is "
                                f"{record.get('status')}: {record.get('error') or 'not complete'}; run the sweep "
                                "again, or leave its record out")
        key, runs = ((scene, seed, loss), mapped) if "gaussians" in record else ((scene, seed), tracking)
        if key in runs:
            raise FullRunsError(f"two runs in the cell {' '.join(map(str, key))} ({runs[key]['run_id']}, "
                                f"{record['run_id']}): keep one configuration's runs per records folder")
        runs[key] = record
    if not mapped:
        raise FullRunsError(f"no complete runs with a map in these records; run `make ablation experiment="
                            f"{EXPERIMENT}` into them first")
    frames = sorted({r.get("frames_in_sequence") for r in [*mapped.values(), *tracking.values()]}, key=str)
    if len(frames) > 1:
        raise FullRunsError(f"runs of {' and '.join(map(str, frames))} frames in one table: keep one "
                            "configuration's runs per records folder")
    scenes = _rank([s.removeprefix("synth_") for s in axes.get("seq", [])])
    seeds = _rank([int(s) for s in axes.get("seq.seed", [])])
    losses = _rank(axes.get("loss", []))
    mapped = dict(sorted(mapped.items(), key=lambda kv: (scenes(kv[0][0]), seeds(kv[0][1]), losses(kv[0][2]))))
    tracking = dict(sorted(tracking.items(), key=lambda kv: (scenes(kv[0][0]), seeds(kv[0][1]))))
    return mapped, tracking


def run_overrides(record: dict) -> list[str] | None:
    """The run's command-line overrides as Hydra recorded them in its folder (.hydra/overrides.yaml), or None when
    the folder is not on this machine."""
    import yaml

    path = Path(str(record.get("run_dir", ""))) / ".hydra" / "overrides.yaml"
    if not record.get("run_dir") or not path.is_file():
        return None
    return [str(o) for o in yaml.safe_load(path.read_text(encoding="utf-8")) or []]


def shared_overrides(runs: list[dict]) -> list[str]:
    """The overrides every run had besides the experiment, its axes and the settings that change no result (records_dir,
    save_figures, ...): what the configuration changed from the experiment's (e.g. mapping=low); [] when a run folder
    is not here to say."""
    lists = [run_overrides(r) for r in runs]
    if not lists or any(o is None for o in lists):
        return []
    from dy3dgs.pipeline import NON_IDENTITY_KEYS

    shared = [o for o in lists[0] if all(o in other for other in lists[1:])]
    return [o for o in shared if not o.startswith("+experiment=")
            and o.split("=", 1)[0] not in (*AXES, *NON_IDENTITY_KEYS)]


def figure(path: Path, scene: str, seed: int, frames: int, runs: dict[str, Path], metrics: dict[str, dict],
           views: int = 3, setting: str = "monocular default") -> list[int]:
    """The frames with the most dynamic pixels, rendered from each loss's map at that run's estimated pose:
    rows = frames, columns = input with mask | loss=paper | loss=uniform (static PSNR of that frame on each).
    setting: what the runs changed from the default (their shared overrides), for the title."""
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
    from dy3dgs.mapping.ply import renderable_from_ply
    from dy3dgs.mapping.render.cpu_renderer import CpuRenderer
    from dy3dgs.mapping.views import mask_overlay

    cache = Path(os.environ.get("DY3DGS_CACHE", "~/.cache/dy3dgs")).expanduser()
    sequence = TumSequence(str(write_sequence(cache, scene, "tum", frames=frames, seed=seed)))
    gt = sequence.ground_truth()
    renderer = CpuRenderer()
    maps, trajectories = {}, {}
    for loss, run_dir in runs.items():
        maps[loss] = renderable_from_ply(run_dir / "map.ply")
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
    fig.suptitle(f"synthetic {scene}, generator seed {seed}, {frames} frames, {setting} run: held-out "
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
    return "\n".join(lines + ["", "Commands (one per run: its overrides as Hydra recorded them in its run folder; "
                                  "`python bench.py` with them runs that cell alone):",
                              "", *[f"    {c}" for c in commands], ""])


def summary(mapped: dict, tracking: dict) -> dict:
    """The JSON record of load_runs()'s runs, less the figures: rows, paper - uniform gains, the speed of the
    tracking-only runs beside the mapped ones, the runs' commands, the overrides they shared."""
    rows = [{"scene": scene, "seed": seed, "loss": loss, "metrics": {k: r.get(k) for k in KEYS}}
            for (scene, seed, loss), r in mapped.items()]
    gains = {}
    for scene, seed in dict.fromkeys((scene, seed) for scene, seed, _ in mapped):
        by = {r["loss"]: r["metrics"] for r in rows if r["scene"] == scene and r["seed"] == seed}
        if {"paper", "uniform"} <= set(by):
            gains[f"{scene}_s{seed}"] = {
                "psnr_gain_db_heldout": by["paper"]["psnr_static_heldout"] - by["uniform"]["psnr_static_heldout"],
                "psnr_gain_db_keyframes": by["paper"]["psnr_static"] - by["uniform"]["psnr_static"]}
    speed = {}
    for (scene, seed), alone in tracking.items():
        if (scene, seed, "paper") not in mapped:
            raise FullRunsError(f"the tracking-only run of {scene} seed {seed} has no loss=paper run with a map "
                                "beside it in these records")
        mapped_run = mapped[(scene, seed, "paper")]
        speed[f"{scene}_s{seed}"] = {
            "fps_end_to_end_mapping": mapped_run["fps_end_to_end"], "fps_end_to_end_tracking_only":
            alone["fps_end_to_end"], "ratio": mapped_run["fps_end_to_end"] / alone["fps_end_to_end"],
            "ratio_within_run": mapped_run["fps_end_to_end"] / mapped_run["tracking_fps"],
            "note": "runs one after the other on the shared machine, not at once: the ratio carries the "
                    "load's drift between them"}
    runs = [*mapped.values(), *tracking.values()]
    commands = [" ".join(["python", "bench.py", *o]) for o in map(run_overrides, runs) if o is not None]
    frames = next(iter(mapped.values())).get("frames_in_sequence")
    extra = shared_overrides(list(mapped.values()))
    setting = ", ".join(extra) if extra else "monocular default"  # e.g. depth=sensor: the RGB-D runs
    return {"what": f"full runs, {setting} (estimated poses and masks), loss=paper vs loss=uniform",
            "frames": frames, "extra_overrides": extra, "rows": rows,
            "gains": gains, "figures": {}, "speed": speed, "commands": commands}


def write_summary(record: dict, out: Path, name: str, command: str) -> str:
    """Write `out/<name>.json` and `out/<name>.md` from summary()'s record (figures added); returns the Markdown."""
    from dy3dgs.report.records import provenance, write_text_atomic

    record = {**record, "load_average_1min_at_write": os.getloadavg()[0], **provenance()}
    write_text_atomic(out / f"{name}.json", json.dumps(record, indent=2) + "\n")
    overrides = f" with {' '.join(record['extra_overrides'])}" if record["extra_overrides"] else ""
    md = [f"# {record['what']}", "", f"Written by `{command}` from the runs of `make ablation experiment="
          f"{EXPERIMENT}`{overrides} (conf/experiment/{EXPERIMENT}.yaml).",
          "Static PSNR/SSIM at the frames' resolution on ground-truth static pixels; held-out = 30 non-keyframe "
          "frames rendered at their estimated poses.", "", table(record["rows"], record["commands"]),
          "## paper - uniform", ""]
    md += [f"- {k}: held-out {v['psnr_gain_db_heldout']:+.2f} dB, keyframes {v['psnr_gain_db_keyframes']:+.2f} dB"
           for k, v in record["gains"].items()]
    md += ["", "## End-to-end FPS with mapping against tracking only", ""]
    md += [f"- {k}: {v['fps_end_to_end_mapping']:.2f} FPS with mapping, {v['fps_end_to_end_tracking_only']:.2f} "
           f"FPS with mapping.enabled=false: ratio {v['ratio']:.2f} (end-to-end / tracking within the mapped run "
           f"{v['ratio_within_run']:.2f})" for k, v in record["speed"].items()]
    md += ["", "Figures: " + ", ".join(f"`{v['path']}` (frames {v['frames']})" for v in record["figures"].values()),
           ""]
    write_text_atomic(out / f"{name}.md", "\n".join(md))
    return "\n".join(md)


def main(argv: list[str] | None = None) -> int:
    from dy3dgs.report.records import raw_records
    from dy3dgs.sweep import experiment_params

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("records", nargs="+", help="records folders (or .jsonl exports) of one configuration's runs")
    parser.add_argument("--out", default=str(REPO / "results" / "mapping"))
    parser.add_argument("--name", default="full_runs_tuning")
    parser.add_argument("--no-figures", action="store_true", help="tables only (the run folders are not needed)")
    parser.add_argument("--figure-seeds", type=int, nargs="+", metavar="SEED",
                        help="ghosting figures only for these generator seeds (each is ~1.5 MB; default: all)")
    args = parser.parse_args(argv)
    missing = [s for s in args.records if not Path(s).exists()]
    if missing:
        print(f"error: {missing[0]} does not exist; pass the records_dir the sweep wrote to "
              f"(DY3DGS_RECORDS=records/NAME make ablation experiment={EXPERIMENT})", file=sys.stderr)
        return 2
    out = Path(args.out)
    try:
        mapped, tracking = load_runs(raw_records(*args.records), experiment_params(EXPERIMENT))
        record = summary(mapped, tracking)
        for scene, seed in dict.fromkeys((scene, seed) for scene, seed, _ in mapped):
            runs = {loss: mapped.get((scene, seed, loss)) for loss in ("paper", "uniform")}
            if args.no_figures or None in runs.values() or (args.figure_seeds and seed not in args.figure_seeds):
                continue
            folders = {loss: Path(str(r.get("run_dir", ""))) for loss, r in runs.items()}
            absent = [f for f in folders.values() if not (f / "map.ply").is_file()]
            if absent:
                raise FullRunsError(f"{absent[0]} has no map.ply (the run folder is not on this machine?): the "
                                    "figures are drawn from the maps; pass --no-figures for the tables alone")
            path = out / f"{args.name}_{scene}_s{seed}.png"
            out.mkdir(parents=True, exist_ok=True)
            record["figures"][f"{scene}_s{seed}"] = {"path": path.name, "frames": figure(
                path, scene, seed, record["frames"], folders, runs,
                setting=", ".join(record["extra_overrides"]) or "monocular default")}
        command = " ".join(["python results/mapping/make_full_runs.py",
                            *(argv if argv is not None else sys.argv[1:])])
        print(write_summary(record, out, args.name, command))
    except Dy3dgsError as exc:  # no runs, a run not ok, two in a cell, an unreadable export
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
