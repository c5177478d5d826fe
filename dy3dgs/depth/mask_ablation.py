"""The tables of the depth-mask ablation: mask IoU and ATE of mask=none/flow/depth/fused per depth source.

    DY3DGS_RECORDS=records/depth_mask_ablation make ablation experiment=depth_mask_ablation
    python -m dy3dgs.depth.mask_ablation records/depth_mask_ablation [MORE_RECORDS...] [--out results/depth_network]

The runs are the cells of conf/experiment/depth_mask_ablation.yaml (the project's sweep runs them and skips the
cells already complete); this reads their records (records folders as runs write them, or exported `.jsonl`
files) and writes `mask_ablation.md` / `mask_ablation.csv` into `--out`: per depth source and mask, per scene
and over all, the mean and spread over seeds of the mask IoU, the ATE RMSE (cm, Sim(3)-aligned), the lost frames,
the static-pixel PSNR of the map at held-out frames (the mapping depth loss L_d is supervised by the source's
depth) and, for a network depth, its agreement with the map on static points (`depth_map_*` metrics,
`map_aligned.py`). A failed run counts in `failed` (and has no IoU or ATE); runs not complete are left out. Rows
follow the experiment's declared order of depth sources and scenes, so a subset of cells lays out as the full
table does.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from dy3dgs.errors import Dy3dgsError

EXPERIMENT = "depth_mask_ablation"
MASKS = ("none", "flow", "depth", "fused")


class AblationError(Dy3dgsError):
    """The records cannot make one ablation table (none found, or two runs in one cell)."""


def _rank(declared: Sequence[Any]):
    """Sort key: the declared values in their order, then any others in their natural order."""
    return lambda value: (declared.index(value), value) if value in declared else (len(declared), value)


def ablation_rows(records: Iterable[dict], axes: dict[str, list[str]]) -> list[dict]:
    """One row per complete run (ok or failed) of ours on a generated scene: the record with `depth`, `scene`,
    `generator_seed` and `mask` in front, ordered as the cells run (generator seed, scene, depth, mask, each in the
    experiment's declared order `axes`). A failed run has no IoU and ATE and counts all its frames lost. Raises
    AblationError when no run is found, two runs fall in one cell, or the runs differ in their frame count."""
    latest: dict[str, dict] = {}
    for record in sorted(records, key=lambda r: str(r.get("recorded_at") or "")):
        latest[str(record.get("run_id"))] = record  # a folder and its export hold the same run: it counts once
    rows = []
    for record in latest.values():
        variant = record.get("variant") or {}
        if (record.get("status") not in ("ok", "failed") or record.get("sequence_seed") is None
                or variant.get("method", "dy3dgs") != "dy3dgs"):
            continue
        rows.append({"depth": variant.get("depth"), "scene": record.get("sequence"),
                     "generator_seed": int(record["sequence_seed"]), "mask": variant.get("mask"),
                     "mask_iou": None, "ate_rmse_m": None, "lost_frames": None, **record})
    if not rows:
        raise AblationError("no complete runs with a generator seed in these records; run "
                            f"`make ablation experiment={EXPERIMENT}` into them first")
    frames = sorted({r["frames_in_sequence"] for r in rows if r.get("frames_in_sequence") is not None})
    if len(frames) > 1:
        raise AblationError(f"runs of {' and '.join(map(str, frames))} frames in one table: keep one "
                            "configuration's runs per records folder")
    for row in rows:  # a failed run's record has no frame counts: all of the run's frames count as lost
        if row["lost_frames"] is None:
            row["lost_frames"] = frames[0] if frames else 0
    cell_of: dict[tuple, str] = {}
    for row in rows:
        cell = (row["depth"], row["scene"], row["generator_seed"], row["mask"])
        if cell in cell_of:
            raise AblationError(f"two runs in the cell depth={cell[0]} {cell[1]} seed {cell[2]} mask={cell[3]} "
                                f"({cell_of[cell]}, {row['run_id']}): keep one configuration's runs per records "
                                "folder")
        cell_of[cell] = row["run_id"]
    order = {"generator_seed": _rank([int(s) for s in axes.get("seq.seed", [])]), "scene": _rank(axes.get("seq", [])),
             "depth": _rank(axes.get("depth", [])), "mask": _rank(list(MASKS))}
    return sorted(rows, key=lambda r: tuple(rank(r[field]) for field, rank in order.items()))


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
                              "seeds": ";".join(str(r["generator_seed"]) for r in cell)})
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


def write_tables(rows: list[dict], axes: dict[str, list[str]], out: Path, command: str) -> str:
    """Write `out/mask_ablation.csv` and `out/mask_ablation.md` from ablation_rows() (`command`: what wrote them,
    for the header); returns the tables' Markdown."""
    from dy3dgs.report.records import write_text_atomic

    depths = sorted({r["depth"] for r in rows}, key=_rank(axes.get("depth", [])))
    scenes = sorted({r["scene"] for r in rows}, key=_rank(axes.get("seq", [])))
    table, markdown = summarise(rows, depths, scenes)
    buffer = io.StringIO(newline="")
    writer = csv.DictWriter(buffer, fieldnames=list(table[0]))
    writer.writeheader()
    writer.writerows(table)
    write_text_atomic(out / "mask_ablation.csv", buffer.getvalue())
    frames = next((r["frames_in_sequence"] for r in rows if r.get("frames_in_sequence") is not None), "?")
    seeds = sorted({r["generator_seed"] for r in rows})
    header = (f"# Masks with a network depth: IoU and ATE over held-out generator seeds\n\nGenerated by `{command}` "
              f"(dy3dgs/depth/mask_ablation.py) from the runs of `make ablation experiment={EXPERIMENT}` "
              f"(conf/experiment/{EXPERIMENT}.yaml); {frames} frames per run, monocular, default settings otherwise "
              f"(mapping on). Means ± standard deviation over the seeds run of {', '.join(map(str, seeds))} (the runs "
              "column counts them).\n\nA cell not in the table was not run (a sweep can run a subset of the cells, "
              "e.g. `OVERRIDES=\"depth=map mask=fused seq.seed=100\"`).\n\n")
    write_text_atomic(out / "mask_ablation.md", header + markdown)
    return markdown


def main(argv: list[str] | None = None) -> int:
    from dy3dgs.report.records import raw_records
    from dy3dgs.sweep import REPO, experiment_params

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("records", nargs="+", help="records folders (or .jsonl exports) of the sweep's runs")
    parser.add_argument("--out", default=str(REPO / "results" / "depth_network"))
    args = parser.parse_args(argv)
    missing = [s for s in args.records if not Path(s).exists()]
    if missing:
        print(f"error: {missing[0]} does not exist; pass the records_dir the sweep wrote to "
              f"(DY3DGS_RECORDS=records/{EXPERIMENT} make ablation experiment={EXPERIMENT})", file=sys.stderr)
        return 2
    try:
        axes = experiment_params(EXPERIMENT)
        rows = ablation_rows(raw_records(*args.records), axes)
        command = "python -m dy3dgs.depth.mask_ablation " + " ".join(argv if argv is not None else sys.argv[1:])
        markdown = write_tables(rows, axes, Path(args.out), command)
    except Dy3dgsError as exc:  # no runs, two in a cell, an unreadable export, an unknown experiment
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(markdown)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
