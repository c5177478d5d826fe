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
from pathlib import Path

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--views", type=int, default=5)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "rasterizer_work.json")
    args = parser.parse_args()
    cfg = OmegaConf.load(args.run_dir / "config.yaml")
    ops = load_kernel()
    if ops is None:
        raise SystemExit("the compiled rasterizer could not be built here; this diagnostic reads its outputs")
    sequence = registry.build("dataset", cfg.seq)
    resolution = cfg.mapping.get("resolution")  # [width, height], or null: the frames' own
    intrinsics = sequence.intrinsics.resized(*resolution) if resolution is not None else sequence.intrinsics
    W, H = intrinsics.width, intrinsics.height
    g = renderable_from_ply(args.run_dir / "map.ply")
    trajectory = read_tum_trajectory(args.run_dir / "trajectory.txt")
    renderer = registry.build("renderer", "cpu")
    views = []
    for index in np.linspace(0, len(trajectory) - 1, args.views).round().astype(int):
        viewmat, K = _camera(trajectory.poses[index], intrinsics)
        with torch.no_grad():
            _, _, meta = renderer.rasterize(g["means"], g["quats"], g["scales"], g["opacities"], g["colors"],
                                            viewmat, K, W, H, render_mode="RGB+D")
            means2d = meta["means2d"].reshape(-1, 2).contiguous()
            conics = meta["conics"].reshape(-1, 3).contiguous()
            features = torch.cat([g["colors"], meta["depths"].reshape(-1, 1)], 1).contiguous()
            ids, offsets = meta["gaussian_ids"], meta["tile_offsets"]
            _, _, t_final, last = ops.rasterize_forward(means2d, conics, g["opacities"].contiguous(), features, None,
                                                        ids, offsets, 1, H, W, TILE, ALPHA_MAX, ALPHA_MIN,
                                                        TRANSMITTANCE_MIN, 1)
        offsets_np, tiles_x = offsets.numpy(), meta["tiles_x"]
        tile_of_pixel = (np.arange(H)[:, None] // TILE) * tiles_x + np.arange(W)[None, :] // TILE
        depth_blended = last.reshape(H, W).numpy() - offsets_np[tile_of_pixel]
        list_length = np.diff(offsets_np)[tile_of_pixel]
        view = {"frame": int(index), "entries_per_tile": float(np.diff(offsets_np).mean()),
                "pixels_blend_share_of_their_list": float(depth_blended.sum() / max(list_length.sum(), 1)),
                "t_final_quantiles_50_90_99": [float(q) for q in np.quantile(t_final.numpy(), [0.5, 0.9, 0.99])],
                **lane_work(means2d.numpy().astype(np.float64), conics.numpy().astype(np.float64),
                            g["opacities"].numpy().astype(np.float64), ids.numpy(), offsets_np, tiles_x)}
        views.append(view)
        print(json.dumps(view))
    keys = [k for k, v in views[0].items() if isinstance(v, float)]
    record = {"run_dir": str(args.run_dir), "gaussians": int(len(g["means"])), "resolution": [W, H],
              "views": views, "mean_over_views": {k: float(np.mean([v[k] for v in views])) for k in keys},
              "command": f"python results/mapping/rasterizer_work.py {args.run_dir} --views {args.views}",
              **provenance()}
    write_json_atomic(args.out, record)
    print(json.dumps(record["mean_over_views"], indent=1))


if __name__ == "__main__":
    main()
