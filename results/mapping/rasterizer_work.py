"""Where the rasterizer's time goes on a real map: tile lists, early stops and the lanes each Gaussian costs.

Run:  python results/mapping/rasterizer_work.py RUN_DIR [--views 5] [--out results/mapping/rasterizer_work.json]
RUN_DIR is a bench.py run folder with a map (`map.ply`, `trajectory.txt`, `config.yaml`), e.g. of
`python bench.py seq=synth_walking seq.seed=10 seq.frames=300 mapping.concurrent=false save_figures=false
hydra.run.dir=outputs/raster_work`. The map is rendered by the cpu renderer at the mapping resolution from
evenly spaced frames of its own trajectory. Per view this counts:

- tile-list entries (Gaussian-tile intersections) and their share whose ellipse (alpha >= 1/255) reaches the tile;
- how far down its list a pixel blends (its last blended entry, against the list length) and the final
  transmittance T: a pixel stops early only before a Gaussian that would take T below 1e-4;
- the lanes the blending loops visit per entry that reaches its tile: a whole 16-pixel row per row of its
  ellipse (the forward pass before 5d1e61a), 8-lane blocks over the bounding box (since), 4-lane blocks, and the
  bounding box itself.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np
import torch
from omegaconf import OmegaConf

from dy3dgs import registry
from dy3dgs.eval.trajectory_io import read_tum_trajectory
from dy3dgs.mapping.mapper import _camera
from dy3dgs.mapping.ply import renderable_from_ply
from dy3dgs.mapping.render.base import ALPHA_MAX, ALPHA_MIN, TRANSMITTANCE_MIN
from dy3dgs.mapping.render.cpu_renderer import load_kernel
from dy3dgs.report.records import provenance, write_json_atomic

TILE = 16


def lane_work(means2d, conics, opacities, ids, offsets, tiles_x) -> dict:
    """Lanes visited per tile-list entry under each row scheme (see the module docstring), in double precision."""
    tile = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    x0, y0 = (tile % tiles_x) * TILE, (tile // tiles_x) * TILE
    mu, c, o = means2d[ids], conics[ids], opacities[ids]
    a, b, cc = c[:, 0], c[:, 1], c[:, 2]
    det = a * cc - b * b
    reach = np.log(np.maximum(o / ALPHA_MIN, 1e-12)) + 0.05  # sigma_max + the kernel's chord margin
    ok = (o >= ALPHA_MIN) & (det > 0) & (a > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        ey = np.sqrt(np.where(ok, 2 * reach * a / det, 0))
        ex = np.sqrt(np.where(ok, 2 * reach * cc / det, 0))
    y_lo = np.clip(np.ceil(mu[:, 1] - ey - 0.5), y0, y0 + TILE)
    y_hi = np.clip(np.floor(mu[:, 1] + ey - 0.5) + 1, y0, y0 + TILE)
    x_lo = np.clip(np.ceil(mu[:, 0] - ex - 0.5), x0, x0 + TILE)
    x_hi = np.clip(np.floor(mu[:, 0] + ex - 0.5) + 1, x0, x0 + TILE)
    rows, width = np.maximum(y_hi - y_lo, 0), np.maximum(x_hi - x_lo, 0)
    live = ok & (rows > 0) & (width > 0)
    rows, width, x_lo, x_hi, x0 = rows[live], width[live], x_lo[live], x_hi[live], x0[live]

    def blocks(size):
        return ((x_hi - 1 - x0) // size) - ((x_lo - x0) // size) + 1

    whole = float((rows * TILE).sum())
    return {"entries": int(len(ids)), "entries_reaching_their_tile": int(live.sum()),
            "mean_rows": float(rows.mean()), "mean_box_width_px": float(width.mean()),
            "share_in_one_8_block": float((blocks(8) == 1).mean()),
            "lanes_8_blocks_over_whole_rows": float((rows * blocks(8) * 8).sum()) / whole,
            "lanes_4_blocks_over_whole_rows": float((rows * blocks(4) * 4).sum()) / whole,
            "lanes_box_over_whole_rows": float((rows * width).sum()) / whole}


@dataclass
class BinnedView:
    """One frame's view of a run's map, projected and binned at the mapping resolution (inputs of the compiled
    forward pass; float32 tensors from the cpu renderer)."""

    frame: int
    width: int
    height: int
    means2d: torch.Tensor  # (G, 2)
    conics: torch.Tensor  # (G, 3)
    opacities: torch.Tensor  # (G,)
    features: torch.Tensor  # (G, 4): RGB and depth
    ids: torch.Tensor  # tile-list entries (Gaussian indices)
    offsets: torch.Tensor  # (tiles + 1,) start of each tile's list in `ids`
    tiles_x: int

    def forward(self, ops, t_min: float = TRANSMITTANCE_MIN):
        """The compiled forward pass of this view at transmittance floor `t_min` -> (out (H*W, 4), alphas,
        t_final, last blended entry per pixel)."""
        return ops.rasterize_forward(self.means2d, self.conics, self.opacities, self.features, None, self.ids,
                                     self.offsets, 1, self.height, self.width, TILE, ALPHA_MAX, ALPHA_MIN, t_min,
                                     1)[:4]

    def tile_of_pixel(self) -> np.ndarray:
        """(H, W) index of each pixel's tile."""
        return (np.arange(self.height)[:, None] // TILE) * self.tiles_x + np.arange(self.width)[None, :] // TILE


def binned_views(run_dir: Path, count: int) -> tuple[int, list[int], Iterator[BinnedView]]:
    """The map of bench.py run folder `run_dir` (`map.ply`, `trajectory.txt`, `config.yaml`) -> (its number of
    Gaussians, the mapping resolution [width, height], its views from `count` evenly spaced frames of its
    trajectory, one at a time)."""
    cfg = OmegaConf.load(run_dir / "config.yaml")
    sequence = registry.build("dataset", cfg.seq)
    resolution = cfg.mapping.get("resolution")  # [width, height], or null: the frames' own
    intrinsics = sequence.intrinsics.resized(*resolution) if resolution is not None else sequence.intrinsics
    W, H = intrinsics.width, intrinsics.height
    g = renderable_from_ply(run_dir / "map.ply")
    trajectory = read_tum_trajectory(run_dir / "trajectory.txt")
    renderer = registry.build("renderer", "cpu")

    def views() -> Iterator[BinnedView]:
        for index in np.linspace(0, len(trajectory) - 1, count).round().astype(int):
            viewmat, K = _camera(trajectory.poses[index], intrinsics)
            with torch.no_grad():
                _, _, meta = renderer.rasterize(g["means"], g["quats"], g["scales"], g["opacities"], g["colors"],
                                                viewmat, K, W, H, render_mode="RGB+D")
            yield BinnedView(int(index), W, H, meta["means2d"].reshape(-1, 2).contiguous(),
                             meta["conics"].reshape(-1, 3).contiguous(), g["opacities"].contiguous(),
                             torch.cat([g["colors"], meta["depths"].reshape(-1, 1)], 1).contiguous(),
                             meta["gaussian_ids"], meta["tile_offsets"], meta["tiles_x"])

    return len(g["means"]), [W, H], views()


def compiled_kernel():
    """The compiled rasterizer's ops, or exit with why not (these diagnostics read its outputs)."""
    ops = load_kernel()
    if ops is None:
        raise SystemExit("the compiled rasterizer could not be built here; this diagnostic reads its outputs")
    return ops


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--views", type=int, default=5)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "rasterizer_work.json")
    args = parser.parse_args()
    ops = compiled_kernel()
    gaussians, resolution, binned = binned_views(args.run_dir, args.views)
    views = []
    for v in binned:
        with torch.no_grad():
            _, _, t_final, last = v.forward(ops)
        offsets_np = v.offsets.numpy()
        tile_of_pixel = v.tile_of_pixel()
        depth_blended = last.reshape(v.height, v.width).numpy() - offsets_np[tile_of_pixel]
        list_length = np.diff(offsets_np)[tile_of_pixel]
        view = {"frame": v.frame, "entries_per_tile": float(np.diff(offsets_np).mean()),
                "pixels_blend_share_of_their_list": float(depth_blended.sum() / max(list_length.sum(), 1)),
                "t_final_quantiles_50_90_99": [float(q) for q in np.quantile(t_final.numpy(), [0.5, 0.9, 0.99])],
                **lane_work(v.means2d.numpy().astype(np.float64), v.conics.numpy().astype(np.float64),
                            v.opacities.numpy().astype(np.float64), v.ids.numpy(), offsets_np, v.tiles_x)}
        views.append(view)
        print(json.dumps(view))
    keys = [k for k, v in views[0].items() if isinstance(v, float)]
    record = {"run_dir": str(args.run_dir), "gaussians": gaussians, "resolution": resolution,
              "views": views, "mean_over_views": {k: float(np.mean([v[k] for v in views])) for k in keys},
              "command": f"python results/mapping/rasterizer_work.py {args.run_dir} --views {args.views}",
              **provenance()}
    write_json_atomic(args.out, record)
    print(json.dumps(record["mean_over_views"], indent=1))


if __name__ == "__main__":
    main()
