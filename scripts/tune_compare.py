"""Compare tuning sets written by scripts/tune_seeds.sh: ATE RMSE (cm) per run and the mean per scene.

    python scripts/tune_compare.py base other [...] [--dir tuning]   (markdown on stdout)
"""

from __future__ import annotations

import argparse
import re
from collections import defaultdict
from pathlib import Path

ATE = re.compile(r"ATE RMSE ([\d.]+) cm")


def load(folder: Path) -> dict[str, float]:
    """run tag ('walking_10', 'hh_box_11') -> ATE cm (NaN where the run failed or printed none)."""
    runs = {}
    for path in sorted(folder.glob("*.txt")):
        match = ATE.search(path.read_text())
        runs[path.stem] = float(match.group(1)) if match else float("nan")
    return runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="+")
    parser.add_argument("--dir", default=str(Path(__file__).resolve().parents[1] / "tuning"))
    args = parser.parse_args()
    sets = [load(Path(args.dir) / name) for name in args.names]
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
