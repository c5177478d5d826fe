"""How much of the box scene's error is the generator's rolling shutter? Ours and DSO, with and without it.

    python results/rolling_shutter.py [--seeds 10 11] [--out results/rolling_shutter.md]   (DY3DGS_DSO for DSO)

Runs `bench.py` on the box scene, along its own smooth path and along the real handheld path (the
`results/seeds_handheld.md` recipe), 300 frames, monocular, mapping off, with the generator's default camera faults,
and once more with a global shutter (`+seq.knobs.rolling_shutter_s=0`, every other fault kept), for ours and,
where its binary is found, for DSO; ours also with its rolling-shutter correction told the generator's readout
(`tracking.rolling_shutter_s=0.02`). Tuning seeds by default: a diagnosis, not a table's figures. Writes a
markdown table of Sim(3) ATE (cm).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from bench_runs import ROOT, bench_metrics, sim3_ate_cm

HANDHELD = "../shared/data/real/handheld_trajectory/groundtruth.txt"
SHUTTERS = {"rolling (20 ms, default)": [], "rolling, ours corrected": ["tracking.rolling_shutter_s=0.02"],
            "global": ["+seq.knobs.rolling_shutter_s=0"]}
PATHS = {"box (smooth path)": [], "box (real handheld path)": [f"+seq.knobs.trajectory={HANDHELD}"]}


def run_ate_cm(method: str, seed: int, extra: list[str], work: Path) -> tuple[float | None, int | None]:
    """One bench.py run -> (Sim(3) ATE in cm or None when it failed, frames tracked)."""
    out = work / f"run{len(list(work.glob('run*')))}"
    metrics = bench_metrics([f"method={method}", "seq=synth_box", f"seq.seed={seed}", "seq.frames=300",
                             "mapping.enabled=false", "save_figures=false", *extra], out)
    return sim3_ate_cm(metrics), metrics.get("frames_tracked")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[10, 11])
    parser.add_argument("--out", default=str(ROOT / "results" / "rolling_shutter.md"))
    args = parser.parse_args()
    methods = ["dy3dgs"] + (["dso"] if os.environ.get("DY3DGS_DSO") else [])
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for path, path_args in PATHS.items():
            for method in methods:
                for seed in args.seeds:
                    cells = [run_ate_cm(method, seed, path_args + extra, Path(tmp))
                             if method == "dy3dgs" or "tracking." not in " ".join(extra) else None
                             for extra in SHUTTERS.values()]
                    rows.append((path, method, seed, cells))
                    print(path, method, seed, cells, flush=True)

    def cell(value: tuple[float | None, int | None] | None) -> str:
        if value is None:
            return "-"
        ate, frames = value
        return "failed" if ate is None else f"{ate:.2f} ({frames} frames)"

    lines = [
        "# Rolling shutter on the box scene (smooth and handheld paths): ours and DSO, with and without it",
        "",
        f"Made by `python {Path(__file__).relative_to(ROOT)} --seeds {' '.join(map(str, args.seeds))}`"
        " (DY3DGS_DSO set for DSO). Box scene along its own smooth path and the real handheld path, 300 frames, monocular, mapping off;",
        "Sim(3) ATE in cm over the frames each method tracked. 'global' is the same sequence with",
        "`+seq.knobs.rolling_shutter_s=0`, every other camera fault kept; 'ours corrected' runs ours with",
        "`tracking.rolling_shutter_s=0.02` on the rolling-shutter sequence. Generator seeds are tuning seeds:",
        "this is a diagnosis, not a table's figures.",
        "",
        "| path | method | seed | " + " | ".join(SHUTTERS) + " |",
        "|---|---|---|" + "---|" * len(SHUTTERS),
    ]
    lines += [f"| {path} | {method} | {seed} | " + " | ".join(cell(c) for c in cells) + " |"
              for path, method, seed, cells in rows]
    lines += ["", "What these figures say, and what was tried with them: `results/rolling_shutter_notes.md`."]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
