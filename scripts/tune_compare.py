"""Compare tuning sets written by scripts/tune_seeds.sh: ATE RMSE (cm) per run and the mean per scene.

    python scripts/tune_compare.py base other [...] [--dir tuning] [--sim3 | --mask] [--tracked]   (markdown on stdout)

By default the ATE each run printed (Sim(3) for monocular runs, SE(3) for RGB-D ones); --sim3 reads every run's
Sim(3)-aligned ATE from its metrics.json instead (`ate_rmse_sim3_m`), the figure that compares RGB-D with
monocular runs; --mask the dynamic mask's IoU, precision and recall there (`mask_iou`, ...; per scene, the mean
over its runs). --tracked adds the frames each run tracked to its cell (a peer such as DSO scores only those), and
the scene table a last row, the mean over every scene.
"""

from __future__ import annotations

import argparse
import json
import re
from collections import defaultdict
from pathlib import Path

ATE = re.compile(r"ATE RMSE ([\d.]+) cm")
FRAMES = re.compile(r"frames (\d+) \(lost")


def summary_field(folder: Path, pattern: re.Pattern, convert, missing) -> dict:
    """run tag -> `convert` of the first group `pattern` finds in the run's summary line (its .txt), else `missing`."""
    runs = {}
    for path in sorted(folder.glob("*.txt")):
        match = pattern.search(path.read_text())
        runs[path.stem] = convert(match.group(1)) if match else missing
    return runs


def load_tracked(folder: Path) -> dict[str, int | None]:
    """run tag -> the frames it tracked, as its summary line printed them (None where it printed none)."""
    return summary_field(folder, FRAMES, int, None)


def load(folder: Path, sim3: bool = False) -> dict[str, float]:
    """run tag ('walking_10', 'hh_box_11') -> ATE cm (NaN where the run failed or printed none); sim3: the
    Sim(3)-aligned ATE of the run's metrics.json (runs/<tag>/) instead of the printed one."""
    if not sim3:
        return summary_field(folder, ATE, float, float("nan"))
    runs = {}
    for path in sorted(folder.glob("*.txt")):
        metrics = folder / "runs" / path.stem / "metrics.json"
        value = json.loads(metrics.read_text()).get("ate_rmse_sim3_m") if metrics.exists() else None
        runs[path.stem] = 100 * value if value is not None else float("nan")
    return runs


MASK_SCORES = ("mask_iou", "mask_precision", "mask_recall")


def load_mask_scores(folder: Path) -> dict[str, tuple[float, float, float]]:
    """run tag -> (IoU, precision, recall) of its metrics.json (NaN where the run has none)."""
    runs = {}
    for path in sorted(folder.glob("*.txt")):
        metrics = folder / "runs" / path.stem / "metrics.json"
        values = json.loads(metrics.read_text()) if metrics.exists() else {}
        runs[path.stem] = tuple(float("nan") if values.get(k) is None else float(values[k]) for k in MASK_SCORES)
    return runs


def print_mask_scores(names: list[str], folder: Path) -> None:
    sets = [load_mask_scores(folder / name) for name in names]
    scenes: dict[str, list[list[tuple]]] = defaultdict(lambda: [[] for _ in sets])
    for tag in sorted(set().union(*sets)):
        for i, s in enumerate(sets):
            if tag in s:
                scenes[tag.rsplit("_", 1)[0]][i].append(s[tag])
    print("| scene: mask IoU (precision, recall) | " + " | ".join(names) + " |")
    print("|---" * (len(names) + 1) + "|")
    for scene, columns in sorted(scenes.items()):
        cells = []
        for c in columns:
            mean = [sum(v[j] for v in c) / len(c) if c else float("nan") for j in range(3)]
            cells.append(f"{mean[0]:.3f} ({mean[1]:.2f}, {mean[2]:.2f})")
        print(f"| {scene} | " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="+")
    parser.add_argument("--dir", default=str(Path(__file__).resolve().parents[1] / "tuning"))
    parser.add_argument("--sim3", action="store_true", help="every run's Sim(3)-aligned ATE (RGB-D against monocular)")
    parser.add_argument("--mask", action="store_true", help="the dynamic mask's IoU, precision and recall per scene")
    parser.add_argument("--tracked", action="store_true", help="frames tracked beside each run's ATE; mean over scenes")
    args = parser.parse_args()
    if args.mask:
        print_mask_scores(args.names, Path(args.dir))
        return
    sets = [load(Path(args.dir) / name, args.sim3) for name in args.names]
    tracked = [load_tracked(Path(args.dir) / name) for name in args.names] if args.tracked else None
    tags = sorted(set().union(*sets))
    print("| run | " + " | ".join(args.names) + " |")
    print("|---" * (len(args.names) + 1) + "|")
    scenes: dict[str, list[list[float]]] = defaultdict(lambda: [[] for _ in sets])
    for tag in tags:
        values = [s.get(tag, float("nan")) for s in sets]
        if tracked is None:
            cells = [f"{v:.2f}" for v in values]
        else:
            cells = [f"{v:.2f} ({t.get(tag)})" if t.get(tag) is not None else f"{v:.2f}" for v, t in zip(values, tracked)]
        print(f"| {tag} | " + " | ".join(cells) + " |")
        for i, v in enumerate(values):
            scenes[tag.rsplit("_", 1)[0]][i].append(v)
    print()
    print("| scene (mean cm) | " + " | ".join(args.names) + " |")
    print("|---" * (len(args.names) + 1) + "|")
    for scene, columns in sorted(scenes.items()):
        print(f"| {scene} | " + " | ".join(f"{sum(c) / len(c):.2f}" for c in columns) + " |")
    if args.tracked:
        means = [[sum(scenes[k][i]) / len(scenes[k][i]) for k in scenes] for i in range(len(sets))]
        print("| mean over the scenes | " + " | ".join(f"{sum(m) / len(m):.2f}" for m in means) + " |")


if __name__ == "__main__":
    main()
