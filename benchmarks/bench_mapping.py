"""Mapping speed: milliseconds per keyframe at the default settings (conf/mapping/default.yaml), renderer=cpu,
side by side with `mapping=low` (the former 160x120 default) in the same session, so the ratio holds under load.

Run: OMP_NUM_THREADS=1 python -m pytest -q benchmarks/bench_mapping.py --benchmark-enable -s
(one thread per process is what makes the shared machine fast; see dy3dgs/mapping/mapper.py). Keyframes are
every 10th frame of the synthetic `walking` sequence (320x240, ground-truth poses and masks, sensor
depth), integrated in sync mode so the time is the mapper's alone. The target is <= 430 ms per keyframe (the paper's) on the
2-core CPU; absolute times on the shared machines are hints (the load average is printed beside them), so the
figure is the median over ROUNDS runs, written with its context to results/mapping/bench_mapping.json.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import torch

from dy3dgs import registry
from dy3dgs.data.synthetic import write_sequence
from dy3dgs.data.tum import TumSequence
from dy3dgs.eval.map_gates import mapping_defaults, pose_lookup
from dy3dgs.mapping.mapper import Keyframe, Mapper
from dy3dgs.report.records import provenance, write_json_atomic

REPO = Path(__file__).resolve().parents[1]
KEYFRAME_EVERY = 10
FRAMES = 60
TARGET_MS = 430.0  # the paper's mapping time per keyframe (issue 13)
ROUNDS = 3


PRESETS = ("default", "low")


@pytest.fixture(scope="module")
def timings():
    found: dict[str, float] = {}
    yield found
    if set(PRESETS) <= found.keys():
        print(f"\nmapping per keyframe: default {found['default']:.0f} ms, low {found['low']:.0f} ms "
              f"(default / low = {found['default'] / found['low']:.2f}); load average {os.getloadavg()[0]:.1f}")


@pytest.fixture(scope="module")
def keyframes():
    cache = Path(os.environ.get("DY3DGS_CACHE", "~/.cache/dy3dgs")).expanduser()
    sequence = TumSequence(str(write_sequence(cache, "walking", "tum", frames=FRAMES, seed=0)), resize=[320, 240])
    gt = sequence.ground_truth()
    pose_at = pose_lookup(gt.trajectory)
    out = []
    for i in range(0, len(sequence), KEYFRAME_EVERY):
        f = sequence.frame(i)
        out.append(Keyframe(i, f.timestamp, f.rgb, f.depth, gt.mask_for(i), pose_at(f.timestamp)))
    return sequence.intrinsics, out


@pytest.mark.benchmark(group="mapping")
@pytest.mark.parametrize("preset", PRESETS)
def test_mapping_ms_per_keyframe(benchmark, keyframes, preset, timings):
    renderer = "cpu"
    intrinsics, kfs = keyframes
    summaries = []

    def integrate_all():
        mapper = Mapper(intrinsics, registry.build("renderer", renderer), registry.build("loss", "paper"),
                        **mapping_defaults(preset, concurrent=False))
        for kf in kfs:
            mapper.add_keyframe(kf)
        summaries.append(mapper.finish())

    benchmark.pedantic(integrate_all, rounds=ROUNDS, iterations=1)
    per_round = [s.mapping_ms_per_kf for s in summaries]
    median_ms = float(np.median(per_round))
    load = os.getloadavg()[0]
    timings[preset] = median_ms
    print(f"\nmapping [{renderer}, mapping={preset}] median {median_ms:.0f} ms per keyframe (rounds: "
          f"{', '.join(f'{ms:.0f}' for ms in per_round)}) over {summaries[-1].keyframes} keyframes, "
          f"{summaries[-1].gaussians} Gaussians; target <= {TARGET_MS:.0f} ms; load average {load:.1f} on "
          f"{os.cpu_count()} cores, torch threads {torch.get_num_threads()}")
    benchmark.extra_info.update(mapping_ms_per_kf=median_ms, gaussians=summaries[-1].gaussians, load_average=load)
    if benchmark.enabled:
        name = "bench_mapping.json" if preset == "default" else f"bench_mapping_{preset}.json"
        write_json_atomic(REPO / "results" / "mapping" / name, {
            "renderer": renderer, "preset": preset, "mapping_ms_per_kf_median": median_ms, "mapping_ms_per_kf_rounds": per_round,
            "target_ms": TARGET_MS, "keyframes": summaries[-1].keyframes, "gaussians": summaries[-1].gaussians,
            "load_average_1min": load, "cpu_count": os.cpu_count(), "torch_threads": torch.get_num_threads(),
            "omp_num_threads": os.environ.get("OMP_NUM_THREADS"), "settings": mapping_defaults(preset),
            "sequence": f"synthetic walking, {FRAMES} frames at 320x240, keyframe every {KEYFRAME_EVERY}, "
                        "ground-truth poses and masks, sensor depth", **provenance()})
    assert all(s.keyframes == len(kfs) for s in summaries)
