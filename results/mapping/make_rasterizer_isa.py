"""The compiled rasterizer against itself: the portable SSE2 build vs the AVX2 build (dy3dgs/mapping/render/
cpu_renderer.py, isa_flags), or (--against COMMIT) this tree's kernel source vs that commit's, forward + backward
at 320x240 with 2 cameras (a mapping step), and the forward pass alone.

Two scenes (--scene): `random`, benchmarks/bench_rasterizer.py's 20k Gaussians spread uniformly in depth with
0.5-3 px footprints; `map`, the map the mapper alone builds from every 10th of the first 120 frames of generated
synth_walking seed 10 (default mapping settings, ground-truth poses, masks and sensor depth; about 22k Gaussians),
seen from its newest and its first keyframe: a mapping step's real depth complexity.

The two builds register the same torch ops, so each runs in its own process; the processes alternate
(A, B, A, B, ...) so a change of the shared machine's load hits both alike. Also checks that both builds render
the same image (max abs difference). torch threads = 1, as the mapper runs. The timed step is
benchmarks/bench_rasterizer.py's (`fwd_bwd_step`), on two cameras.

Run from the repository root:  python results/mapping/make_rasterizer_isa.py [--pairs 3]
  -> results/mapping/rasterizer_isa.json
or:  python results/mapping/make_rasterizer_isa.py --against f1946bd --out results/mapping/rasterizer_rows.json
or:  python results/mapping/make_rasterizer_isa.py --against 3f225d7 --scene map --pairs 8 --steps 10 \
       --out results/mapping/rasterizer_cells.json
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
# argv: steps, where to save the rendered images, the benchmarks folder, the scene file ('random' for bench_rasterizer's
# random scene), and optionally another kernel source
# (built under its own extension name, so the cache of this tree's build is left alone) with the renderer module
# of the same commit (the ops' signatures change with the kernel).
CHILD = r"""
import sys, time, statistics, torch
from pathlib import Path
torch.set_num_threads(1)
sys.path.insert(0, sys.argv[3])
from bench_rasterizer import GAUSSIANS, HEIGHT, WIDTH, fwd_bwd_step
from dy3dgs.mapping.render.scenes import GaussianScene, random_scene
if len(sys.argv) > 5:
    import importlib.util
    spec = importlib.util.spec_from_file_location("cpu_renderer_reference", sys.argv[6])
    cpu_renderer = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cpu_renderer)
    cpu_renderer.SOURCE = Path(sys.argv[5])
    cpu_renderer.EXTENSION_NAME += "_reference"
else:
    from dy3dgs.mapping.render import cpu_renderer
r = cpu_renderer.CpuRenderer()
assert r.compiled, "the C++ rasterizer did not build"
if sys.argv[4] == "random":
    scene = random_scene(GAUSSIANS, WIDTH, HEIGHT, cameras=2, pixel_size=(0.5, 3.0), seed=0)
else:
    scene = GaussianScene(**torch.load(sys.argv[4]))
step = fwd_bwd_step(r, scene=scene)
step()
times = []
for _ in range(int(sys.argv[1])):
    t = time.perf_counter(); step(); times.append(time.perf_counter() - t)
torch.save(step(), sys.argv[2])
scene = scene.to(torch.float32)
forward = []
with torch.no_grad():
    for _ in range(int(sys.argv[1])):
        t = time.perf_counter(); r.rasterize(*scene.args(), render_mode="RGB+D"); forward.append(time.perf_counter() - t)
print(1e3 * statistics.median(forward), 1e3 * statistics.median(times), cpu_renderer.EXTENSION_NAME)
"""


def mapped_scene(frames: int = 120, seed: int = 10):
    """The `map` scene (see the module docstring) as a GaussianScene: the activated map, two keyframes' cameras."""
    from dy3dgs import registry
    from dy3dgs.data.synthetic import write_sequence
    from dy3dgs.data.tum import TumSequence
    from dy3dgs.eval.map_gates import mapping_defaults, pose_lookup
    from dy3dgs.mapping.mapper import Keyframe, Mapper
    from dy3dgs.mapping.render.scenes import GaussianScene

    cache = Path(os.environ.get("DY3DGS_CACHE", Path.home() / ".cache" / "dy3dgs")) / "rasterizer_scene"
    sequence = TumSequence(write_sequence(cache, "walking", "tum", frames=frames, seed=seed))
    truth = sequence.ground_truth()
    pose_at = pose_lookup(truth.trajectory)
    mapper = Mapper(sequence.intrinsics, registry.build("renderer", "cpu"), registry.build("loss", "paper"),
                    **mapping_defaults(concurrent=False))
    for i in range(0, len(sequence), 10):
        f = sequence.frame(i)
        mapper.add_keyframe(Keyframe(i, f.timestamp, f.rgb, f.depth, truth.mask_for(i), pose_at(f.timestamp)))
    g = {k: v.detach().clone() for k, v in mapper.gaussians.activated().items()}
    views = [mapper._views[-1], mapper._views[0]]
    width, height = mapper.map_intrinsics.width, mapper.map_intrinsics.height
    import torch
    return GaussianScene(g["means"], g["quats"], g["scales"], g["opacities"], g["colors"],
                         torch.stack([v.viewmat for v in views]), torch.stack([v.K for v in views]), width, height)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--against", default=None, metavar="COMMIT",
                        help="compare this tree's kernel with COMMIT's (both with this CPU's ISA flags)")
    parser.add_argument("--scene", choices=("random", "map"), default="random")
    parser.add_argument("--out", default=None, help="default results/mapping/rasterizer_isa.json")
    args = parser.parse_args()
    import torch

    from dy3dgs.report.records import provenance

    source = "dy3dgs/mapping/render/csrc/rasterize.cpp"
    if args.against:
        labels = (f"reference {args.against}", "this tree")
    else:
        labels = ("baseline", "avx2")
    forward, runs = {k: [] for k in labels}, {k: [] for k in labels}
    names = {}
    with tempfile.TemporaryDirectory() as tmp:
        scene = "random"
        if args.scene == "map":
            scene = str(Path(tmp) / "map_scene.pt")
            torch.save(mapped_scene().__dict__, scene)
        extra = {labels[0]: [], labels[1]: []}
        if args.against:
            for path in (source, "dy3dgs/mapping/render/cpu_renderer.py"):
                copy = Path(tmp) / f"reference_{Path(path).name}"
                copy.write_bytes(subprocess.run(["git", "show", f"{args.against}:{path}"], cwd=REPO, check=True,
                                                capture_output=True).stdout)
                extra[labels[0]].append(str(copy))
        for _ in range(args.pairs):
            for label in labels:
                env = dict(os.environ, DY3DGS_RASTER_ISA="baseline" if label == "baseline" else "auto")
                image = Path(tmp) / f"{labels.index(label)}.pt"
                out = subprocess.run([sys.executable, "-c", CHILD, str(args.steps), str(image),
                                      str(REPO / "benchmarks"), scene, *extra[label]], cwd=REPO,
                                     env=env, check=True, capture_output=True, text=True).stdout.split()
                forward[label].append(float(out[-3]))
                runs[label].append(float(out[-2]))
                names[label] = out[-1]
        diff = float((torch.load(Path(tmp) / "0.pt") - torch.load(Path(tmp) / "1.pt")).abs().max())
    medians = {k: statistics.median(v) for k, v in runs.items()}
    forward_medians = {k: statistics.median(v) for k, v in forward.items()}
    a, b = labels
    record = {"what": "rasterizer forward+backward (and forward alone), 320x240, 2 cameras, RGB+D, torch threads 1, "
                      f"scene {args.scene}", "compared": list(labels),
              "ms_per_step_runs": runs, "ms_per_step_median": medians,
              "forward_ms_runs": forward, "forward_ms_median": forward_medians, "extension": names,
              "speedup_fwd_bwd": medians[a] / medians[b], "speedup_forward": forward_medians[a] / forward_medians[b],
              "max_abs_image_difference": diff, "load_average_1min": os.getloadavg()[0],
              "command": "python results/mapping/make_rasterizer_isa.py"
                         + (f" --against {args.against}" if args.against else "")
                         + (f" --scene {args.scene}" if args.scene != "random" else "")
                         + (f" --out {args.out}" if args.out else ""), **provenance()}
    if not args.against:  # the key results/mapping/make_readme.py reads
        record["speedup_avx2_over_baseline"] = record["speedup_fwd_bwd"]
    out = Path(args.out) if args.out else REPO / "results" / "mapping" / "rasterizer_isa.json"
    out.write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps({k: record[k] for k in ("ms_per_step_median", "forward_ms_median", "speedup_fwd_bwd",
                                              "speedup_forward", "max_abs_image_difference", "load_average_1min")}))


if __name__ == "__main__":
    main()
