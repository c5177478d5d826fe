"""Ours and DSO under harsher camera faults than the generator's defaults, and on frames of another shape.

    python results/camera_stress.py [--seeds 10 11] [--jobs 2] [--out results/camera_stress]   (DY3DGS_DSO for DSO)

The sequences a user brings (and the independent ones this project is judged on) come from other cameras: auto
exposure that steps more often, more noise, longer exposures, a faster hand, a slower rolling-shutter readout, a
16:9 sensor. Each fault below is one generator knob (or a resize) on top of the generator's default camera
faults, on the walking and box scenes along their own paths and on the box scene along the real handheld path
(`results/seeds_handheld.md`'s recipe); 300 frames, monocular, mapping off, Sim(3) ATE over the tracked frames.
Ours runs at its defaults, and also without the exposure matching of the track refinement
(`tracking.track_refinement.exposure_tolerance=null`) where the exposure could matter; DSO at preset 0 (one run
per cell: it is not deterministic). Tuning seeds by default: a diagnosis, not a table's figures. Writes
`<out>.md` (the tables) and `<out>.json` (every run).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from bench_runs import ROOT, bench_metrics, sim3_ate_cm

HANDHELD = "../shared/data/real/handheld_trajectory/groundtruth.txt"
SCENES = {"walking": ["seq=synth_walking"], "box": ["seq=synth_box"],
          "handheld box": ["seq=synth_box", f"+seq.knobs.trajectory={HANDHELD}"]}
FAULTS = {
    "generator default": [],
    "auto exposure: 1 step/s of 0.1 log gain": ["+seq.knobs.exposure_step=0.1", "+seq.knobs.exposure_steps_per_s=1.0"],
    "noise: read 3 levels, shot 0.1": ["+seq.knobs.read_noise=3.0", "+seq.knobs.shot_noise=0.1"],
    "motion blur: 30 ms exposure": ["+seq.knobs.exposure_time_s=0.03"],
    "fast hand: camera speed x2": ["+seq.knobs.camera_speed=2.0"],
    "rolling shutter: 33 ms readout": ["+seq.knobs.rolling_shutter_s=0.033"],
    "16:9 frames: 848x480": ["seq.resize=[848,480]"],
}
OURS = {"ours": [], "ours, no exposure matching": ["tracking.track_refinement.exposure_tolerance=null"]}
EXPOSURE_FAULTS = ("generator default", "auto exposure: 1 step/s of 0.1 log gain")


def run_once(method: str, seed: int, extra: list[str], out: Path) -> dict:
    """One bench.py run -> {"ate_cm": Sim(3) ATE in cm or None (failed), "tracked": frames with a pose}."""
    metrics = bench_metrics([f"method={method}", f"seq.seed={seed}", "seq.frames=300", "mapping.enabled=false",
                             "save_figures=false", *extra], out)
    return {"ate_cm": sim3_ate_cm(metrics), "tracked": metrics.get("frames_tracked")}


def plan(seeds: list[int], with_dso: bool) -> list[dict]:
    """Every run of the study: scene, fault, method label, seed and its overrides."""
    runs = []
    for scene, scene_args in SCENES.items():
        for fault, fault_args in FAULTS.items():
            methods = {label: ("dy3dgs", extra) for label, extra in OURS.items()
                       if not extra or fault in EXPOSURE_FAULTS}
            if with_dso:
                methods["DSO"] = ("dso", [])
            for label, (method, extra) in methods.items():
                for seed in seeds:
                    runs.append({"scene": scene, "fault": fault, "method": label, "seed": seed,
                                 "args": [*scene_args, *fault_args, *extra], "engine": method})
    return runs


def _mean(values: list) -> float | None:
    clean = [v for v in values if v is not None]
    return sum(clean) / len(clean) if len(clean) == len(values) and clean else None


def markdown(runs: list[dict], seeds: list[int]) -> str:
    """Per scene: one row per fault, one column per method (mean Sim(3) ATE in cm over the seeds, frames
    tracked summed); a failed run makes its cell 'X'."""
    labels = list(dict.fromkeys(r["method"] for r in runs))
    lines = [f"Sim(3) ATE in cm, mean over generator seeds {', '.join(map(str, seeds))} (tuning seeds), 300 frames "
             "each; in brackets the frames tracked over all seeds; X: a run failed. Written by "
             "`python results/camera_stress.py` (its docstring says what each fault is).", ""]
    for scene in SCENES:
        lines += [f"### {scene}", "", "| fault | " + " | ".join(labels) + " |",
                  "|---|" + "---|" * len(labels)]
        for fault in FAULTS:
            cells = []
            for label in labels:
                group = [r for r in runs if r["scene"] == scene and r["fault"] == fault and r["method"] == label]
                if not group:
                    cells.append("-")
                    continue
                mean = _mean([r["ate_cm"] for r in group])
                tracked = sum(r["tracked"] or 0 for r in group)
                cells.append(("X" if mean is None else f"{mean:.2f}") + f" ({tracked}/{300 * len(group)})")
            lines.append(f"| {fault} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[10, 11])
    parser.add_argument("--jobs", type=int, default=2, help="runs at a time")
    parser.add_argument("--out", default=str(ROOT / "results" / "camera_stress"))
    args = parser.parse_args()
    runs = plan(args.seeds, with_dso=bool(os.environ.get("DY3DGS_DSO")))
    with tempfile.TemporaryDirectory() as tmp:
        def work(item: tuple[int, dict]) -> None:
            index, run = item
            run.update(run_once(run["engine"], run["seed"], run["args"], Path(tmp) / f"run{index}"))
            print(run["scene"], "|", run["fault"], "|", run["method"], run["seed"], run["ate_cm"], flush=True)

        with ThreadPoolExecutor(args.jobs) as pool:
            list(pool.map(work, enumerate(runs)))
    out = Path(args.out)
    from dy3dgs.report.records import write_text_atomic

    write_text_atomic(out.with_suffix(".json"), json.dumps(runs, indent=1) + "\n")
    write_text_atomic(out.with_suffix(".md"), "# Camera faults and frame shapes: ours beside DSO\n\n"
                      + markdown(runs, args.seeds) + "\n")
    print(f"wrote {out}.md and {out}.json")


if __name__ == "__main__":
    main()
