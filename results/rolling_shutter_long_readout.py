"""The tracker's rolling-shutter correction told a readout close to the frame interval: a known fault.

    python results/rolling_shutter_long_readout.py [--seed 10] [--out results/rolling_shutter_long_readout.md]

Box scene, tuning seed 10, 300 frames at 30 Hz, monocular, mapping off. The generator's readout (`+seq.knobs.
rolling_shutter_s`) against the readout the tracker is told (`tracking.rolling_shutter_s`; 0 = no correction,
the default). Told 0.02 s of the generator's 0.02 s, the correction helps; told 0.028-0.033 s (close to the
33 ms frame interval), tracking breaks: frames lost and the map rebuilt. Writes a markdown table.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bench_runs import ROOT, bench_metrics
CASES = [(0.02, 0.0), (0.02, 0.02), (0.02, 0.033), (0.033, 0.0), (0.033, 0.02), (0.033, 0.028), (0.033, 0.033)]


def run(seed: int, generator_s: float, told_s: float, out: Path) -> dict:
    """One bench.py run -> its metrics.json (empty when it wrote none)."""
    return bench_metrics(["seq=synth_box", f"seq.seed={seed}", "seq.frames=300", "mapping.enabled=false",
                          "save_figures=false", f"+seq.knobs.rolling_shutter_s={generator_s}",
                          f"tracking.rolling_shutter_s={told_s}"], out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=10)
    parser.add_argument("--out", default=str(ROOT / "results" / "rolling_shutter_long_readout.md"))
    args = parser.parse_args()
    lines = ["# Rolling-shutter correction told a long readout (a known fault)", "",
             f"Box scene, generator seed {args.seed} (a tuning seed), 300 frames at 30 Hz, monocular, mapping off; "
             "written by `python results/rolling_shutter_long_readout.py`.", "",
             "| generator readout (s) | readout the tracker is told (s) | ATE Sim(3) (cm) | lost frames | "
             "re-initialisations |", "|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory() as tmp:
        for k, (generator_s, told_s) in enumerate(CASES):
            m = run(args.seed, generator_s, told_s, Path(tmp) / f"run{k}")
            ate = m.get("ate_rmse_m")
            lines.append(f"| {generator_s} | {told_s} | {'X' if ate is None else f'{100 * ate:.2f}'} | "
                         f"{m.get('lost_frames', '-')} | {m.get('reinitialisations', '-')} |")
            print(lines[-1], flush=True)
    from dy3dgs.report.records import write_text_atomic

    write_text_atomic(args.out, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
