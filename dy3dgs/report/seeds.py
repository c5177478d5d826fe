"""Per-seed comparison of variants on the synthetic sequences: what a change to masks or tracking is judged on.

    python -m dy3dgs.report.seeds RECORDS_DIR [--out FILE.md] [--metric ate_rmse_kf_m|ate_rmse_m|ate_rmse_sim3_m]

Monocular runs swing by several centimetres from one generator seed to the next, so one cell per variant says
little; `conf/experiment/mask_seeds.yaml` runs each variant over `seq.seed` = 0, 1, 2 and this report lays the
runs out side by side: an ATE (`--metric`, cm; by default over the keyframes, Sim(3)-aligned monocular and
SE(3)-aligned with sensor depth; `ate_rmse_sim3_m` puts RGB-D and monocular runs on one footing) and dynamic-mask
IoU per sequence and seed, then the mean per
sequence and over all runs. A variant is one configuration (the records' cell hash, as in the tables), so runs with
other settings are never averaged in; failed runs are counted beside the means ("failed" columns), never dropped
unseen. Runs without a generator seed (recorded datasets) are left out.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dy3dgs.report import collate
from dy3dgs.report.records import read_records, write_text_atomic


def frame_markdown(frame) -> str:
    """A small DataFrame (any index, possibly two-level columns) as a Markdown table, numbers to 3 decimals."""
    def label(key) -> str:
        return " ".join(str(k) for k in key) if isinstance(key, tuple) else str(key)

    header = [label(tuple(frame.index.names) if frame.index.nlevels > 1 else frame.index.name or "")]
    header += [label(c) for c in frame.columns]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    counts = ["count" in label(c) for c in frame.columns]
    for key, row in frame.iterrows():
        cells = [label(key)] + ["-" if isinstance(v, float) and v != v else f"{int(v)}" if is_count
                                else f"{v:.3f}" if isinstance(v, float) else str(v)
                                for v, is_count in zip(row.tolist(), counts)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def seed_of(row) -> int | None:
    """The generator seed of a run: its record's `sequence_seed`, else (records written before that field) `seq.seed`
    in the config.yaml of its run folder when that is still there, else None."""
    value = row.get("sequence_seed")
    if value is not None and value == value:  # not NaN
        return int(value)
    config = Path(str(row.get("run_dir", ""))) / "config.yaml"
    if config.is_file():
        import yaml

        seq = (yaml.safe_load(config.read_text(encoding="utf-8")) or {}).get("seq") or {}
        if isinstance(seq.get("seed"), int):
            return seq["seed"]
    return None


METRICS = {
    "ate_rmse_kf_m": "keyframe ATE in cm (Sim(3)-aligned monocular, SE(3) with sensor depth)",
    "ate_rmse_m": "ATE over all frames in cm (Sim(3)-aligned monocular, SE(3) with sensor depth)",
    "ate_rmse_sim3_m": "ATE over all frames in cm after Sim(3) alignment, monocular and RGB-D alike",
}


def seed_table(records_dir: str | Path, metric: str = "ate_rmse_kf_m", all_configurations: bool = False):
    """-> (per-run DataFrame with columns sequence, seed, variant, ate_cm, iou, failed; Markdown text), from the
    complete (ok or failed) records of `records_dir` that carry a sequence seed. A failed run, or an ok run whose
    trajectory could not be evaluated, has no ATE and counts in `failed`. Runs of superseded configurations
    (collate.drop_superseded) are left out, and said to be, unless `all_configurations`."""
    import pandas as pd

    frame = read_records(records_dir)
    if not frame.empty:
        frame["sequence_seed"] = [seed_of(row) for _, row in frame.iterrows()]
        frame = frame[frame["status"].isin([collate.OK, collate.FAILED]) & frame["sequence_seed"].notna()]
    if frame.empty:
        return (pd.DataFrame(columns=["sequence", "seed", "variant", "ate_cm", "iou", "failed"]),
                "no seeded runs found\n")
    prepared = collate.prepare_records(frame)
    superseded = collate.Superseded()
    if not all_configurations:
        prepared, superseded = collate.drop_superseded(prepared)
    work = collate.assign_rows(prepared)
    failed = [(run["status"] == collate.FAILED) or collate.is_unevaluable(run) for _, run in work.iterrows()]
    runs = pd.DataFrame({
        "sequence": work["sequence"],
        "seed": work["sequence_seed"].astype(int),
        "variant": work["_label"],
        "ate_cm": [float("nan") if bad or v is None else float(v) * 100.0
                   for v, bad in zip(work.get(metric, [None] * len(work)), failed)],
        "iou": [float("nan") if bad else float(v) for v, bad in zip(work.get("mask_iou", [None] * len(work)), failed)],
        "failed": [int(bad) for bad in failed],
    })
    per_seed = runs.pivot_table(index=["sequence", "seed"], columns="variant", values=["ate_cm", "iou", "failed"],
                                aggfunc={"ate_cm": "mean", "iou": "mean", "failed": "sum"})
    per_seed = per_seed.rename(columns={"failed": "failed count"}, level=0)
    per_sequence = runs.groupby(["sequence", "variant"]).agg(ate_cm=("ate_cm", "mean"), iou=("iou", "mean"),
                                                             failed=("failed", "sum")).unstack("variant")
    per_sequence = per_sequence.rename(columns={"failed": "failed count"}, level=0)
    overall = runs.groupby("variant")[["ate_cm", "iou"]].agg(["mean", "median", "count"])
    overall[("failed", "count")] = runs.groupby("variant")["failed"].sum()
    text = "\n\n".join([
        f"Runs from `{records_dir}` ({METRICS[metric]}; mask IoU pixel-summed per run; means "
        "over the runs that did not fail, failed runs counted beside them)."
        + (f" {superseded.line()}" if superseded.runs else ""),
        "### Per sequence and seed\n\n" + frame_markdown(per_seed),
        "### Mean per sequence\n\n" + frame_markdown(per_sequence),
        "### All runs\n\n" + frame_markdown(overall),
    ]) + "\n"
    return runs, text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", help="a records folder (records_dir of the sweep) or an exported .jsonl of it")
    parser.add_argument("--out", help="also write the Markdown to this file (atomically)")
    parser.add_argument("--metric", choices=sorted(METRICS), default="ate_rmse_kf_m", help="the ATE column")
    parser.add_argument("--all-configurations", action="store_true",
                        help="keep the runs of superseded configurations (the same variant re-run later from another "
                             "commit on the same sequence and seed) as columns of their own")
    args = parser.parse_args(argv)
    source = Path(args.records)
    if not ((source / "runs").is_dir() or (source.is_file() and source.suffix == ".jsonl")):
        print(f"error: {args.records} has no runs/ folder and is no .jsonl export; pass the records_dir the sweep "
              "wrote to (e.g. DY3DGS_RECORDS=records/mask_seeds make ablation experiment=mask_seeds)", file=sys.stderr)
        return 2
    _, text = seed_table(args.records, args.metric, args.all_configurations)
    print(text, end="")
    if args.out:
        write_text_atomic(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
