"""The compiled rasterizer against itself: the portable SSE2 build vs the AVX2 build (dy3dgs/mapping/render/
cpu_renderer.py, isa_flags), forward + backward at 320x240 with 20k Gaussians and 2 cameras (a mapping step).

The two builds register the same torch ops, so each runs in its own process; the processes alternate
(baseline, avx2, baseline, avx2, ...) so a change of the shared machine's load hits both alike. Also checks that
both builds render the same image (max abs difference). torch threads = 1, as the mapper runs. The timed step is
benchmarks/bench_rasterizer.py's (`fwd_bwd_step`), on two cameras.

Run from the repository root:  python results/mapping/make_rasterizer_isa.py [--pairs 3]
Writes results/mapping/rasterizer_isa.json.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

# One process: one build of the rasterizer (DY3DGS_RASTER_ISA), timed on benchmarks/bench_rasterizer.py's step.
# argv: steps, where to save the rendered images, the benchmarks folder.
CHILD = r"""
import sys, time, statistics, torch
torch.set_num_threads(1)
sys.path.insert(0, sys.argv[3])
from bench_rasterizer import GAUSSIANS, HEIGHT, WIDTH, fwd_bwd_step
from dy3dgs.mapping.render import cpu_renderer
r = cpu_renderer.CpuRenderer()
assert r.compiled, "the C++ rasterizer did not build"
step = fwd_bwd_step(r, WIDTH, HEIGHT, GAUSSIANS, cameras=2)
step()
times = []
for _ in range(int(sys.argv[1])):
    t = time.perf_counter(); step(); times.append(time.perf_counter() - t)
torch.save(step(), sys.argv[2])
print(1e3 * statistics.median(times), cpu_renderer.EXTENSION_NAME)
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--out", default=str(REPO / "results" / "mapping" / "rasterizer_isa.json"))
    args = parser.parse_args()
    import torch

    from dy3dgs.report.records import provenance

    runs = {"baseline": [], "avx2": []}
    names = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.pairs):
            for isa in runs:
                env = dict(os.environ, DY3DGS_RASTER_ISA="baseline" if isa == "baseline" else "auto")
                image = Path(tmp) / f"{isa}.pt"
                out = subprocess.run([sys.executable, "-c", CHILD, str(args.steps), str(image),
                                      str(REPO / "benchmarks")], cwd=REPO,
                                     env=env, check=True, capture_output=True, text=True).stdout.split()
                runs[isa].append(float(out[-2]))
                names[isa] = out[-1]
        diff = float((torch.load(Path(tmp) / "baseline.pt") - torch.load(Path(tmp) / "avx2.pt")).abs().max())
    medians = {k: statistics.median(v) for k, v in runs.items()}
    record = {"what": "rasterizer forward+backward, 320x240, 20k Gaussians, 2 cameras, RGB+D, torch threads 1",
              "ms_per_step_runs": runs, "ms_per_step_median": medians, "extension": names,
              "speedup_avx2_over_baseline": medians["baseline"] / medians["avx2"],
              "max_abs_image_difference": diff, "load_average_1min": os.getloadavg()[0],
              "command": "python results/mapping/make_rasterizer_isa.py", **provenance()}
    Path(args.out).write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps({k: record[k] for k in ("ms_per_step_median", "speedup_avx2_over_baseline",
                                              "max_abs_image_difference", "load_average_1min")}))


if __name__ == "__main__":
    main()
