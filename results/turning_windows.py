"""Where a run breaks along a turning camera path: its error, window by window, beside how fast the truth turns.

    python results/turning_windows.py run -- BENCH_OVERRIDES ...   # run bench.py, logging the map points per frame
    python results/turning_windows.py table [--window 15] [--out FILE.md] LABEL=RUN_DIR [LABEL=RUN_DIR ...]

`run` is `python bench.py BENCH_OVERRIDES` with one addition: after every tracked frame it writes how many live
point tracks the tracker holds, how many of them carry a map point, and the horizontal spread (std, processing px)
of the mapped ones to RUN_DIR/map_points.txt (the run folder is hydra.run.dir; the tracker itself is unchanged and
never sees the ground truth).

`table` reads each run folder (config.yaml, trajectory.txt, and map_points.txt where `run` made it) and the
sequence's groundtruth.txt, and prints per window of frames: the true step (cm) and turn (deg per frame); the
estimated step after the run's Sim(3) alignment (cm); the angle between the estimated and the true translation
directions, each in the camera's own frame (deg, median over the window: gauge-free); the error of each step's
rotation (deg, mean); the aligned position error (cm, mean); and, from map_points.txt, the mapped tracks and their
spread (mean). A turn the tracker reads as a sideways translation shows as a translation direction tens of degrees
off with a step several times the true one, while the mapped points shrink to a narrow strip of the view.
"""

from __future__ import annotations

import argparse
import runpy
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dy3dgs.report.records import write_text_atomic  # noqa: E402
from results.frame_step_errors import _aligned, _angle_deg  # noqa: E402

MAP_POINTS_FILE = "map_points.txt"


def run_instrumented(overrides: list[str]) -> None:
    """bench.py with `overrides`, appending one line per tracked frame to RUN_DIR/map_points.txt:
    frame index, live tracks, mapped tracks, std of the mapped tracks' x (processing px; nan when none)."""
    from hydra.core.hydra_config import HydraConfig

    from dy3dgs.tracking import tracker as tracker_module

    rows: list[tuple] = []
    original = tracker_module.Tracker._tracking_frame

    def logged(self, frame, *args, **kwargs):
        result = original(self, frame, *args, **kwargs)
        tracks = self.tracks
        mapped = tracks.has_point(tracks.ids)
        spread = float(tracks.positions[mapped, 0].std()) if mapped.any() else float("nan")
        rows.append((frame.index, len(tracks.ids), int(mapped.sum()), spread))
        if len(rows) == 1:
            logged.out = Path(HydraConfig.get().runtime.output_dir) / MAP_POINTS_FILE
        return result

    tracker_module.Tracker._tracking_frame = logged
    sys.argv = ["bench.py"] + overrides
    try:
        runpy.run_path(str(Path(__file__).resolve().parents[1] / "bench.py"), run_name="__main__")
    finally:
        out = getattr(logged, "out", None)
        if out is not None:
            text = "# frame live_tracks mapped_tracks mapped_x_std_px\n" + "".join(
                f"{i} {n} {m} {s:.1f}\n" for i, n, m, s in rows)
            write_text_atomic(out, text)


def window_rows(run_dir: Path, window: int) -> list[dict]:
    """The per-window figures of one run folder (see the module docstring)."""
    result = _aligned(run_dir)
    counts = None
    if (run_dir / MAP_POINTS_FILE).exists():
        counts = np.loadtxt(run_dir / MAP_POINTS_FILE, comments="#", ndmin=2)
    return window_figures(result.aligned_est.poses, result.gt_matched.poses, window, counts)


def window_figures(est: np.ndarray, gt: np.ndarray, window: int, counts: np.ndarray | None = None) -> list[dict]:
    """(n, 4, 4) aligned estimated and true camera-to-world poses of the same frames (metres), frames per window,
    and optionally map_points.txt's rows (frame, live, mapped, spread) -> one dict per window of steps."""
    # steps in each camera's own frame: R_i^T (c_{i+1} - c_i), the same for any alignment but its scale
    step_gt = np.einsum("nji,nj->ni", gt[:-1, :3, :3], gt[1:, :3, 3] - gt[:-1, :3, 3])
    step_est = np.einsum("nji,nj->ni", est[:-1, :3, :3], est[1:, :3, 3] - est[:-1, :3, 3])
    rel_gt = np.einsum("nji,njk->nik", gt[:-1, :3, :3], gt[1:, :3, :3])
    rel_est = np.einsum("nji,njk->nik", est[:-1, :3, :3], est[1:, :3, :3])
    cos = (step_gt * step_est).sum(1) / np.maximum(
        np.linalg.norm(step_gt, axis=1) * np.linalg.norm(step_est, axis=1), 1e-12)
    direction_deg = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    rotation_error = _angle_deg(np.einsum("nji,njk->nik", rel_gt, rel_est))
    true_turn = _angle_deg(rel_gt)
    position_error = np.linalg.norm(est[:, :3, 3] - gt[:, :3, 3], axis=1)
    rows = []
    for start in range(0, len(step_gt), window):
        s = slice(start, min(start + window, len(step_gt)))
        row = {"frames": f"{start}-{s.stop}",
               "true_step_cm": 100 * float(np.linalg.norm(step_gt[s], axis=1).mean()),
               "true_turn_deg": float(true_turn[s].mean()),
               "est_step_cm": 100 * float(np.linalg.norm(step_est[s], axis=1).mean()),
               "direction_error_deg": float(np.median(direction_deg[s])),
               "rotation_error_deg": float(rotation_error[s].mean()),
               "position_error_cm": 100 * float(position_error[s].mean())}
        if counts is not None:
            # map_points.txt rows are by frame index; the trajectory's rows are the frames in order from 0
            inside = (counts[:, 0] >= start) & (counts[:, 0] < s.stop)
            row["mapped"] = float(counts[inside, 2].mean()) if inside.any() else float("nan")
            row["mapped_spread_px"] = float(np.nanmean(counts[inside, 3])) if inside.any() else float("nan")
        rows.append(row)
    return rows


def table(runs: list[tuple[str, Path]], window: int) -> str:
    """Markdown: one table per run."""
    parts = []
    for label, run_dir in runs:
        rows = window_rows(run_dir, window)
        extra = "mapped" in rows[0]
        head = ("| frames | true step (cm) | true turn (deg) | est. step (cm) | translation direction error (deg) "
                "| rotation step error (deg) | position error (cm) |" + (" mapped tracks | their x spread (px) |"
                                                                        if extra else ""))
        lines = [f"### {label}", "", head, "|" + " --- |" * (head.count("|") - 1)]
        for r in rows:
            cells = [r["frames"], f"{r['true_step_cm']:.2f}", f"{r['true_turn_deg']:.2f}", f"{r['est_step_cm']:.2f}",
                     f"{r['direction_error_deg']:.0f}", f"{r['rotation_error_deg']:.3f}",
                     f"{r['position_error_cm']:.2f}"]
            if extra:
                cells += [f"{r['mapped']:.0f}", f"{r['mapped_spread_px']:.0f}"]
            lines.append("| " + " | ".join(cells) + " |")
        parts.append("\n".join(lines))
    return "\n\n".join(parts) + "\n"


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["run"]:
        rest = argv[1:]
        run_instrumented(rest[1:] if rest[:1] == ["--"] else rest)
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=["table"])
    parser.add_argument("--window", type=int, default=15, help="frames per window")
    parser.add_argument("--out", type=Path, help="write the markdown here instead of printing it")
    parser.add_argument("runs", nargs="+", help="LABEL=RUN_DIR")
    args = parser.parse_args(argv)
    runs = []
    for item in args.runs:
        label, sep, path = item.rpartition("=")  # a label may hold "=", a path rarely does
        if not sep or not Path(path, "trajectory.txt").exists():
            parser.error(f"{item!r}: give LABEL=RUN_DIR, a folder with trajectory.txt and config.yaml")
        runs.append((label, Path(path)))
    text = table(runs, args.window)
    if args.out:
        write_text_atomic(args.out, text)
    else:
        print(text, end="")


if __name__ == "__main__":
    main()
