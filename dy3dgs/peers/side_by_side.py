"""Time ours and a peer on the same sequence, one after the other in one process: the FPS ratio, side by side.

    python -m dy3dgs.peers.side_by_side seq=synth_walking seq.frames=300 [--peer dso] [--pairs 3] [--out DIR]
        [--peer-override method.preset=2 ...]

Ours runs tracking only (`mapping.enabled=false`: the peer has no Gaussian map either); the peer runs at its
defaults. Each pair runs both methods back to back, the order alternating from pair to pair so that neither
always has the warm file cache; every run writes its usual record, and the records of one invocation share a
`timing_group`, so the tables can pair them. The printed ratios are ours / peer of
- wall FPS: frames / wall time of the run (ours: reading and tracking the frames in this process; the peer: its
  whole process, start-up and image reading included), the like-for-like figure;
- tracking FPS: ours' frames / time inside `track()` against the same peer figure (an upper bound for ours).
Any further `key=value` words are Hydra overrides for both methods (seq, seq.seed, records_dir, ...); ours'
settings (tracking.*) do not reach the peer's run, and `--peer-override` gives the peer's own (method.*).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from dy3dgs.errors import Dy3dgsError

CONF = Path(__file__).resolve().parents[2] / "conf"


def compose(overrides: list[str]):
    """The run config from conf/ with `overrides` (Hydra's compose API, outside a Hydra app)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return hydra_compose("config", overrides=overrides)


def timing_group_id(peer: str) -> str:
    """An id shared by the runs of one invocation: UTC time to the second and the peer, e.g. 20261216T193000-dso."""
    return f"{datetime.now(timezone.utc):%Y%m%dT%H%M%S}-{peer}"


def run_pairs(overrides: list[str], peer: str, pairs: int, out_root: Path, group: str,
              peer_overrides: list[str] | None = None) -> list[dict[str, Any]]:
    """`pairs` x (ours, peer) back to back, order alternating; returns one dict per pair with both metrics
    ({"ours": ..., "peer": ...}). `overrides` apply to both, `peer_overrides` to the peer's run only."""
    from dy3dgs.pipeline import run

    ours_overrides = [*overrides, "method=dy3dgs", "mapping.enabled=false", "save_figures=false",
                      f"timing_group={group}"]
    peer_overrides = [*overrides, f"method={peer}", *(peer_overrides or []), "save_figures=false",
                      f"timing_group={group}"]
    results = []
    for k in range(pairs):
        order = [("ours", ours_overrides), ("peer", peer_overrides)]
        if k % 2:
            order.reverse()
        pair: dict[str, Any] = {}
        for role, extra in order:
            cfg = compose([*extra, f"repeat={k}"])
            pair[role] = run(cfg, out_root / group / f"{role}_r{k}")
        results.append(pair)
    return results


def ratios(pair: dict[str, Any]) -> tuple[float | None, float | None]:
    """(wall FPS ratio, tracking FPS ratio) ours / peer of one pair; None where a figure is missing."""
    peer_fps = pair["peer"].get("fps_end_to_end")
    ours_wall, ours_track = pair["ours"].get("fps_end_to_end"), pair["ours"].get("tracking_fps")
    if not peer_fps:
        return None, None
    return (ours_wall / peer_fps if ours_wall else None), (ours_track / peer_fps if ours_track else None)


def _median(values) -> float | None:
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def report(results: list[dict[str, Any]], group: str, peer: str) -> str:
    """The lines printed after the runs: one per pair, then the medians."""
    lines = [f"timing_group {group}: ours (tracking only) vs {peer}, {results[0]['ours']['sequence']}"]
    for k, pair in enumerate(results):
        wall, track = ratios(pair)
        lines.append(
            f"  pair {k}: ours {pair['ours']['fps_end_to_end']:.1f} wall FPS ({pair['ours']['tracking_fps']:.1f} "
            f"tracking), {peer} {pair['peer']['fps_end_to_end'] or float('nan'):.1f} wall FPS; ratio ours/{peer} "
            f"{wall if wall is not None else float('nan'):.2f} (wall), "
            f"{track if track is not None else float('nan'):.2f} (tracking)")
    walls, tracks = zip(*(ratios(p) for p in results))
    wall, track = _median(walls), _median(tracks)
    lines.append(f"  median ratio ours/{peer}: {wall if wall is not None else float('nan'):.2f} (wall FPS), "
                 f"{track if track is not None else float('nan'):.2f} (tracking FPS) over {len(results)} pairs")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dy3dgs.peers.side_by_side", description=__doc__.split("\n")[0])
    parser.add_argument("--peer", default="dso", help="the peer method (conf/method/NAME.yaml); default dso")
    parser.add_argument("--pairs", type=int, default=3, help="back-to-back pairs of runs (default 3)")
    parser.add_argument("--out", default="outputs/side_by_side", help="run folders go to OUT/<timing_group>/")
    parser.add_argument("--peer-override", action="append", default=[], metavar="KEY=VALUE",
                        help="a Hydra override for the peer's run only, e.g. method.preset=2 (repeatable)")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides for both methods, e.g. seq=synth_box")
    args = parser.parse_args(argv)
    if args.pairs < 1:
        parser.error(f"--pairs={args.pairs} must be at least 1")
    group = timing_group_id(args.peer)
    try:
        results = run_pairs(args.overrides, args.peer, args.pairs, Path(args.out), group, args.peer_override)
    except Dy3dgsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(report(results, group, args.peer), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
