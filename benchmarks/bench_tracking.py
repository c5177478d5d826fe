"""Tracking speed (dis + fused + single_pass at 320x240, the paper's front end) and its variants side by side.

Run: python -m pytest -q benchmarks/bench_tracking.py --benchmark-enable -s
Frames: the synthetic walking sequence (generated on first use into $DY3DGS_CACHE or ~/.cache/dy3dgs; 640x480
TUM layout with sensor depth), first 60 frames, tracked once per variant in one process. Printed per variant:
frames per second of wall time and of this process's CPU time (the shared 2-core machines make the wall figure
a hint: other jobs steal time, CPU time does not count it), and the mean ms of each stage. The 30 FPS target is
for the first row.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from dy3dgs.registry import build
from dy3dgs.threads import blas_threads
from dy3dgs.tracking.tracker import Tracker

REPO = Path(__file__).resolve().parents[1]
FRAMES = 60
VARIANTS = {
    "dis + fused + single_pass (default)": dict(mask="fused", pose="single_pass"),
    "dis + flow + single_pass": dict(mask="flow", pose="single_pass"),
    "dis + none + single_pass": dict(mask="none", pose="single_pass"),
    "dis + fused + iterative (3 rounds)": dict(mask="fused", pose="iterative"),
}


def conf(group: str, name: str) -> dict:
    return OmegaConf.to_container(OmegaConf.load(REPO / "conf" / group / f"{name}.yaml"))


@pytest.fixture(scope="module")
def frames():
    cache = os.environ.get("DY3DGS_CACHE", str(Path.home() / ".cache" / "dy3dgs"))
    sequence = build("dataset", {"name": "synthetic", "preset": "walking", "frames": 150, "cache_dir": cache,
                                 "last": FRAMES})
    return sequence.intrinsics, [sequence.frame(i) for i in range(len(sequence))]


def track_all(intrinsics, frames, mask: str, pose: str, depth: str = "sensor") -> dict:
    tracker = Tracker(intrinsics, build("flow", conf("flow", "dis")), build("depth", depth),
                      build("mask", conf("mask", mask)), build("pose", conf("pose", pose)),
                      **conf("tracking", "default"))
    stages: dict[str, list[float]] = {}
    wall0, cpu0 = time.perf_counter(), time.process_time()
    with blas_threads(1):  # as a run has it (pipeline.run)
        for frame in frames:
            result = tracker.track(frame)
            for key, value in result.timings_ms.items():
                stages.setdefault(key, []).append(value)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    return {"fps_wall": len(frames) / wall, "fps_cpu": len(frames) / cpu,
            **{f"{k}_ms": float(np.mean(v[1:])) for k, v in stages.items()}}


def test_tracking_fps_side_by_side(frames):
    intrinsics, seq = frames
    rows = {name: track_all(intrinsics, seq, **variant) for name, variant in VARIANTS.items()}
    keys = ["fps_wall", "fps_cpu", "flow_ms", "mask_ms", "pose_ms", "network_update_ms", "ba_ms", "total_ms"]
    print(f"\ntracking speed, {len(seq)} frames of synth_walking at 320x240 (RGB-D)")
    print(f"{'variant':40s}" + "".join(f"{k:>19s}" for k in keys))
    for name, row in rows.items():
        print(f"{name:40s}" + "".join(f"{row[k]:19.1f}" for k in keys))
    base = rows["dis + fused + single_pass (default)"]
    iterated = rows["dis + fused + iterative (3 rounds)"]
    print(f"iterative / single_pass network_update: {iterated['network_update_ms'] / base['network_update_ms']:.2f}x")
    assert all(row["fps_cpu"] > 0 for row in rows.values())


def test_default_tracking_step(benchmark, frames):
    """pytest-benchmark timing of one default tracking step (a fresh tracker on frames 0-1 each round)."""
    intrinsics, seq = frames

    def two_frames():
        tracker = Tracker(intrinsics, build("flow", conf("flow", "dis")), build("depth", "sensor"),
                          build("mask", conf("mask", "fused")), build("pose", conf("pose", "single_pass")),
                          **conf("tracking", "default"))
        tracker.track(seq[0])
        return tracker.track(seq[1])

    result = benchmark(two_frames)
    assert result.T_wc.shape == (4, 4)
