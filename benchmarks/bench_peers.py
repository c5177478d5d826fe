"""Tracking speed beside DSO: ours (tracking only, mapping off) and DSO preset 0 back to back, as a ratio.

Run: python -m pytest -q benchmarks/bench_peers.py --benchmark-enable -s   (or `make bench`)
Needs the dso_dataset program (`make dso`, or DY3DGS_DSO=/path/to/dso_dataset); skipped with that hint without it.
Frames: the generated box scene, 640x480 TUM layout, seed 0, 300 frames (generated on first use into
$DY3DGS_CACHE or ~/.cache/dy3dgs), as the peer table's timing runs. Two pairs of runs, the order alternating (dy3dgs.peers.side_by_side); printed:
each method's FPS and the ratios ours / DSO. The issue's target is a tracking-FPS ratio of at least 1.0; the
committed figure (300 frames, 3 pairs, from records) is the peer table's in results/README.md. A benchmark, not a
timed test: it asserts only that both methods ran.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from dy3dgs.peers.dso import DsoNotBuilt, find_binary
from dy3dgs.peers.side_by_side import ratios, report, run_pairs, timing_group_id

BENCH_FRAMES = 300  # as the peer table: DSO's FPS counts its start-up, which 120 frames amortise less (0.97 there)
PAIRS = 2


@pytest.fixture(scope="module")
def dso_binary():
    cache = os.environ.get("DY3DGS_CACHE", str(Path.home() / ".cache" / "dy3dgs"))
    try:
        return find_binary(None, cache)
    except DsoNotBuilt as exc:
        pytest.skip(str(exc))


def test_tracking_fps_beside_dso(dso_binary, tmp_path):
    group = timing_group_id("dso")
    overrides = ["seq=synth_box", "seq.seed=0", f"seq.frames={BENCH_FRAMES}", f"records_dir={tmp_path / 'records'}"]
    results = run_pairs(overrides, "dso", PAIRS, tmp_path / "runs", group,
                        peer_overrides=[f"method.binary={dso_binary}"])
    print("\n" + report(results, group, "dso"))
    assert all(p["ours"]["status"] == p["peer"]["status"] == "ok" for p in results)
    assert all(ratio is not None for pair in results for ratio in ratios(pair))
