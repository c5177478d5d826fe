"""Compare tuning sets written by scripts/tune_seeds.sh: ATE RMSE (cm) per run and the mean per scene.

    python scripts/tune_compare.py base other [...] [--dir tuning] [--sim3]   (markdown on stdout)

By default the ATE each run printed (Sim(3) for monocular runs, SE(3) for RGB-D ones); --sim3 reads every run's
Sim(3)-aligned ATE from its metrics.json instead (`ate_rmse_sim3_m`), the figure that compares RGB-D with
monocular runs.
"""

from __future__ import annotations

import argparse
import json
import re
from collections import defaultdict
from pathlib import Path

ATE = re.compile(r"ATE RMSE ([\d.]+) cm")


def load(folder: Path, sim3: bool = False) -> dict[str, float]:
    """run tag ('walking_10', 'hh_box_11') -> ATE cm (NaN where the run failed or printed none); sim3: the
    Sim(3)-aligned ATE of the run's metrics.json (runs/<tag>/) instead of the printed one."""
    runs = {}
    for path in sorted(folder.glob("*.txt")):
        if sim3:
            metrics = folder / "runs" / path.stem / "metrics.json"
            value = json.loads(metrics.read_text()).get("ate_rmse_sim3_m") if metrics.exists() else None
            runs[path.stem] = 100 * value if value is not None else float("nan")
            continue
        match = ATE.search(path.read_text())
        runs[path.stem] = float(match.group(1)) if match else float("nan")
    return runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="+")
    parser.add_argument("--dir", default=str(Path(__file__).resolve().parents[1] / "tuning"))
    parser.add_argument("--sim3", action="store_true", help="every run's Sim(3)-aligned ATE (RGB-D against monocular)")
    args = parser.parse_args()
    sets = [load(Path(args.dir) / name, args.sim3) for name in args.names]
    tags = sorted(set().union(*sets))
    print("| run | " + " | ".join(args.names) + " |")
    print("|---" * (len(args.names) + 1) + "|")
    scenes: dict[str, list[list[float]]] = defaultdict(lambda: [[] for _ in sets])
    for tag in tags:
        values = [s.get(tag, float("nan")) for s in sets]
        print(f"| {tag} | " + " | ".join(f"{v:.2f}" for v in values) + " |")
        for i, v in enumerate(values):
            scenes[tag.rsplit("_", 1)[0]][i].append(v)
    print()
    print("| scene (mean cm) | " + " | ".join(args.names) + " |")
    print("|---" * (len(args.names) + 1) + "|")
    for scene, columns in sorted(scenes.items()):
        print(f"| {scene} | " + " | ".join(f"{sum(c) / len(c):.2f}" for c in columns) + " |")


if __name__ == "__main__":
    main()
