"""Per-seed comparison of variants on the synthetic sequences: what a change to masks or tracking is judged on.

    python -m dy3dgs.report.seeds RECORDS_DIR [--out FILE.md]

Monocular runs swing by several centimetres from one generator seed to the next, so one cell per variant says
little; `conf/experiment/mask_seeds.yaml` runs each variant over `seq.seed` = 0, 1, 2 and this report lays the
runs out side by side: keyframe ATE (cm, Sim(3)) and dynamic-mask IoU per sequence and seed, then the mean per
sequence and over all runs. Runs whose record has no `sequence_seed` (recorded datasets) are left out.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dy3dgs.report.records import read_records, write_text_atomic


def frame_markdown(frame) -> str:
    """A small DataFrame (any index, possibly two-level columns) as a Markdown table, numbers to 3 decimals."""
    def label(key) -> str:
        return " ".join(str(k) for k in key) if isinstance(key, tuple) else str(key)

    header = [label(frame.index.names if frame.index.nlevels > 1 else frame.index.name or "")]
    header += [label(c) for c in frame.columns]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for key, row in frame.iterrows():
        cells = [label(key)] + [f"{v:.3f}" if isinstance(v, float) else str(v) for v in row.tolist()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def seed_table(records_dir: str | Path):
    """-> (per-run DataFrame with columns sequence, seed, variant, ate_cm, iou; Markdown text), from the complete
    ("ok") records of `records_dir` that carry a sequence seed."""
    import pandas as pd

    frame = read_records(records_dir)
    if frame.empty or "sequence_seed" not in frame:
        return pd.DataFrame(columns=["sequence", "seed", "variant", "ate_cm", "iou"]), "no seeded runs found\n"
    frame = frame[(frame["status"] == "ok") & frame["sequence_seed"].notna()]
    runs = pd.DataFrame({
        "sequence": frame["sequence"],
        "seed": frame["sequence_seed"].astype(int),
        "variant": frame["variant_label"],
        "ate_cm": frame["ate_rmse_kf_m"].astype(float) * 100.0,
        "iou": frame["mask_iou"].astype(float),
    })
    per_seed = runs.pivot_table(index=["sequence", "seed"], columns="variant", values=["ate_cm", "iou"])
    per_sequence = runs.groupby(["sequence", "variant"])[["ate_cm", "iou"]].mean().unstack("variant")
    overall = runs.groupby("variant")[["ate_cm", "iou"]].agg(["mean", "median", "count"])
    text = "\n\n".join([
        f"Runs from `{records_dir}` (keyframe ATE in cm after Sim(3) alignment; mask IoU pixel-summed per run).",
        "### Per sequence and seed\n\n" + frame_markdown(per_seed),
        "### Mean per sequence\n\n" + frame_markdown(per_sequence),
        "### All runs\n\n" + frame_markdown(overall),
    ]) + "\n"
    return runs, text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", help="a records folder (records_dir of the sweep)")
    parser.add_argument("--out", help="also write the Markdown to this file (atomically)")
    args = parser.parse_args(argv)
    if not (Path(args.records) / "runs").is_dir():
        print(f"error: {args.records} has no runs/ folder; pass the records_dir the sweep wrote to "
              "(e.g. DY3DGS_RECORDS=records/mask_seeds make ablation experiment=mask_seeds)", file=sys.stderr)
        return 2
    _, text = seed_table(args.records)
    print(text, end="")
    if args.out:
        write_text_atomic(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
