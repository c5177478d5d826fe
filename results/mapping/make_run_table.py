"""A markdown table of the map figures of single runs (each run folder's metrics.json, as bench.py writes it).

Run:  python results/mapping/make_run_table.py --out results/mapping/NAME.md --title "..." \
          --command "how the runs were made" LABEL=RUN_DIR [LABEL=RUN_DIR ...]
Used for one-off comparisons whose runs are single `bench.py` calls rather than sweep cells (those go through
make_full_runs.py from their records).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

COLUMNS = (("PSNR static held-out", "psnr_static_heldout", "{:.2f} dB"), ("SSIM held-out", "ssim_static_heldout", "{:.3f}"),
           ("PSNR static keyframes", "psnr_static", "{:.2f} dB"), ("optimised / keyframes", None, None),
           ("Gaussians", "gaussians", "{}"), ("mapping ms/kf", "mapping_ms_per_kf", "{:.0f}"),
           ("tracking FPS", "tracking_fps", "{:.1f}"), ("end-to-end FPS", "fps_end_to_end", "{:.1f}"),
           ("ATE (cm)", "ate_rmse_m", None))


def row(label: str, metrics: dict) -> str:
    cells = [label]
    for _, key, fmt in COLUMNS:
        if key is None:
            cells.append(f"{metrics.get('optimised_keyframes')} / {metrics.get('keyframes')}")
        elif key == "ate_rmse_m":
            cells.append(f"{100 * metrics[key]:.2f}" if metrics.get(key) is not None else "-")
        else:
            value = metrics.get(key)
            cells.append(fmt.format(value) if value is not None else "-")
    return "| " + " | ".join(cells) + " |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", metavar="LABEL=RUN_DIR")
    parser.add_argument("--out", required=True)
    parser.add_argument("--title", required=True)
    parser.add_argument("--command", required=True, help="the bench.py command(s) that made the runs")
    parser.add_argument("--how", default="the runs ran one at a time, back to back",
                        help="how the runs shared the machine (the table's last line says it)")
    args = parser.parse_args()
    lines = [f"<!-- written by python results/mapping/make_run_table.py; edit the command, not the table -->",
             f"# {args.title}", "", "Runs made with:", "", *[f"    {c}" for c in args.command.split(";")], "",
             "| run | " + " | ".join(name for name, _, _ in COLUMNS) + " |",
             "| --- |" + " --- |" * len(COLUMNS)]
    for spec in args.runs:
        label, _, folder = spec.rpartition("=")  # labels may hold "=" (an override), paths do not
        metrics = json.loads((Path(folder) / "metrics.json").read_text())
        lines.append(row(label, metrics))
    lines += ["", f"Load average (1 min) when the table was written: {os.getloadavg()[0]:.1f}; {args.how}."]
    out = Path(args.out)
    tmp = out.with_suffix(out.suffix + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
