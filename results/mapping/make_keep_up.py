"""Does the map keep up with tracking? Mapped full runs of several mapping settings beside tracking-only runs.

Each setting is one records folder of `conf/experiment/full_runs.yaml` runs (loss=paper, figures off); the
tracking-only folder holds the same scenes and seeds with `mapping.enabled=false`. For every setting, scene and
seed this writes held-out static PSNR, mapping ms per optimised keyframe, how many keyframes were optimised, the
tracking FPS inside the mapped run, its end-to-end FPS, and that end-to-end FPS over the tracking-only run's
(the issue-13 target: at least 0.8). FPS are single runs on a shared 2-core machine: read them beside each other.

Time the two interleaved, each mapped run followed at once by its tracking-only run
(`scripts/keep_up_interleaved.sh OUT "0 1 2"`, then `--off OUT_off "LABEL=OUT_map"`). Sweeps run one after the other drift apart with the
machine: the same code read 0.91 in two batches (`keep_up_compiled.md`) and 0.71 interleaved
(`keep_up_interleaved.md`). The sweeps below are the batch form:

  DY3DGS_RECORDS=records/ku_off make ablation experiment=full_runs \\
      OVERRIDES="loss=paper mapping.enabled=false save_figures=false"
  DY3DGS_RECORDS=records/ku_fixed make ablation experiment=full_runs \\
      OVERRIDES="loss=paper mapping.keep_up=false save_figures=false"
  DY3DGS_RECORDS=records/ku_6 make ablation experiment=full_runs OVERRIDES="loss=paper save_figures=false"
  python results/mapping/make_keep_up.py --off records/ku_off "fixed 12 steps=records/ku_fixed" \\
      "keep_up, 6 steps=records/ku_6" [--out results/mapping --name keep_up]
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def _runs(folder: str) -> dict[tuple[str, int], dict]:
    """(scene, generator seed) -> the ok loss=paper record of that run in `folder` (the last recorded)."""
    from dy3dgs.report.records import raw_records

    rows = [r for r in raw_records(folder)
            if r.get("status") == "ok" and (r.get("variant") or {}).get("loss", "paper") == "paper"]
    if not rows:
        raise SystemExit(f"make_keep_up: no finished runs in {folder!r}: run the sweep into it first (see --help)")
    rows.sort(key=lambda r: r.get("recorded_at", ""))
    return {(str(r["sequence"]).removeprefix("synth_"), int(r.get("sequence_seed") or 0)): r for r in rows}


def table(settings: list[tuple[str, str]], off_folder: str) -> tuple[list[dict], str]:
    """(rows, Markdown table) of every setting's runs beside the tracking-only ones."""
    off = _runs(off_folder)
    rows = []
    for label, folder in settings:
        for (scene, seed), r in sorted(_runs(folder).items()):
            alone = off.get((scene, seed))
            ratio = r["fps_end_to_end"] / alone["fps_end_to_end"] if alone else None
            rows.append({"setting": label, "scene": scene, "seed": seed,
                         "psnr_static_heldout": r.get("psnr_static_heldout"),
                         "mapping_ms_per_kf": r.get("mapping_ms_per_kf"),
                         "optimised_keyframes": r.get("optimised_keyframes"), "keyframes": r.get("keyframes"),
                         "gaussians": r.get("gaussians"), "tracking_fps": r.get("tracking_fps"),
                         "fps_end_to_end": r.get("fps_end_to_end"),
                         "fps_end_to_end_tracking_only": alone["fps_end_to_end"] if alone else None,
                         # the run's wall time beyond its frames' tracking time: reading, the mapper's share of
                         # the loop, and finish() (the backlog, the hole fill)
                         "wall_beyond_tracking_s": r["wall_s"] - r["frames"] / r["tracking_fps"],
                         "end_to_end_ratio": ratio, "git_commit": (r.get("provenance") or {}).get("git_commit")})
    lines = ["| setting | scene | seed | PSNR static held-out | mapping ms/kf | optimised / keyframes | tracking FPS "
             "(mapped run) | wall beyond tracking (s) | end-to-end FPS | end-to-end FPS, tracking only | ratio |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for row in rows:
        alone, ratio = row["fps_end_to_end_tracking_only"], row["end_to_end_ratio"]
        lines.append(f"| {row['setting']} | {row['scene']} | {row['seed']} | {row['psnr_static_heldout']:.2f} dB | "
                     f"{row['mapping_ms_per_kf']:.0f} | {row['optimised_keyframes']} / {row['keyframes']} | "
                     f"{row['tracking_fps']:.2f} | {row['wall_beyond_tracking_s']:.1f} | {row['fps_end_to_end']:.2f} | "
                     f"{'-' if alone is None else f'{alone:.2f}'} | {'-' if ratio is None else f'{ratio:.2f}'} |")
    lines += ["", "| setting | mean PSNR static held-out | mean end-to-end ratio | runs |", "| --- | --- | --- | --- |"]
    for label, _ in settings:
        mine = [row for row in rows if row["setting"] == label]
        ratios = [row["end_to_end_ratio"] for row in mine if row["end_to_end_ratio"] is not None]
        lines.append(f"| {label} | {np.mean([row['psnr_static_heldout'] for row in mine]):.2f} dB | "
                     f"{np.mean(ratios) if ratios else float('nan'):.2f} | {len(mine)} |")
    return rows, "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from dy3dgs.report.records import provenance, write_json_atomic, write_text_atomic

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("settings", nargs="+", help='"LABEL=RECORDS_FOLDER" per mapping setting')
    parser.add_argument("--off", required=True, help="records folder of the tracking-only runs")
    parser.add_argument("--out", default=str(REPO / "results" / "mapping"))
    parser.add_argument("--name", default="keep_up")
    args = parser.parse_args(argv)
    settings = []
    for spec in args.settings:
        label, sep, folder = spec.rpartition("=")
        if not sep or not label:
            parser.error(f"setting {spec!r} must be LABEL=RECORDS_FOLDER")
        settings.append((label, folder))
    rows, text = table(settings, args.off)
    out = Path(args.out)
    command = "python results/mapping/make_keep_up.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    write_text_atomic(out / f"{args.name}.md", "<!-- written by results/mapping/make_keep_up.py -->\n"
                      f"# Mapping beside tracking: mapped full runs against tracking-only runs\n\n"
                      f"    {command}\n\n{text}\n\nLoad average (1 min) when written: "
                      f"{os.getloadavg()[0]:.1f}. FPS are single runs, one at a time, on a shared 2-core machine.\n")
    write_json_atomic(out / f"{args.name}.json", {"command": command, "rows": rows, **provenance()})
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
