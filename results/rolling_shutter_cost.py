"""What the rolling-shutter bending solve costs with sensor depth: tracking FPS with it on (the default,
`tracking.rolling_shutter_estimate=sensor`) and off (`never`), run after run in one process, alternating.

    python results/rolling_shutter_cost.py [--pairs 3] [--out results/rolling_shutter_cost.md] [-- overrides]

Default sequence: synth_box seed 0, 300 frames, mapping off, depth=sensor. Writes a markdown table of each run's
tracking FPS (frames over the time spent in `Tracker.track`), the pose stage's mean ms per frame, and the ratio
of the medians; prints it as well.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from hydra import compose, initialize_config_dir

import dy3dgs.pipeline as pipeline

CONF = Path(__file__).resolve().parents[1] / "conf"
DEFAULT = ["seq=synth_box", "seq.seed=0", "seq.frames=300", "depth=sensor"]


def run(overrides: list[str]) -> dict:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=overrides + ["mapping.enabled=false", "save_figures=false"])
    with tempfile.TemporaryDirectory() as tmp:
        cfg.records_dir = str(Path(tmp) / "records")
        return pipeline.run(cfg, Path(tmp) / "run", progress=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("rolling_shutter_cost.md"))
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    base = args.overrides or DEFAULT
    rows, fps = [], {"sensor": [], "never": []}
    for pair in range(args.pairs):
        for mode in ("sensor", "never") if pair % 2 == 0 else ("never", "sensor"):
            metrics = run(base + [f"tracking.rolling_shutter_estimate={mode}"])
            fps[mode].append(metrics["tracking_fps"])
            pose_ms = metrics.get("stage_ms", {}).get("pose")
            rows.append(f"| {pair + 1} | {mode} | {metrics['tracking_fps']:.1f} | "
                        f"{'-' if pose_ms is None else f'{pose_ms:.1f}'} | {100 * metrics['ate_rmse_sim3_m']:.2f} |")
    ratio = statistics.median(fps["sensor"]) / statistics.median(fps["never"])
    text = "\n".join([
        "# The rolling-shutter bending solve's cost with sensor depth",
        "",
        f"Made by `python results/rolling_shutter_cost.py --pairs {args.pairs}"
        + (f" -- {' '.join(args.overrides)}" if args.overrides else "") + f"` ({' '.join(base)}, mapping off).",
        "",
        "| pair | rolling_shutter_estimate | tracking FPS | pose stage, ms per frame | Sim(3) ATE cm |",
        "|---|---|---|---|---|",
        *rows,
        "",
        f"Median tracking FPS on / off: {ratio:.2f}.",
        "",
    ])
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
