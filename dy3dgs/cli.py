"""The `dy3dgs` command: list components, download data, write synthetic sequences.

    dy3dgs list                                   every choice of every group (conf/GROUP/NAME.yaml)
    dy3dgs download tum_fr3_walking_xyz ...       fetch, verify and unpack sequences into the data root
    dy3dgs synth balloon --layout bonn --out DIR --name rgbd_bonn_balloon2   a synthetic stand-in
    dy3dgs synth walking --out DIR --set camera_faults=false                   ... through an ideal camera
    dy3dgs train depth --seed 0                   train the compact depth network (dy3dgs/depth/network/)
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from dy3dgs import registry
from dy3dgs.errors import ConfigError, Dy3dgsError


def _fmt(value: Any, spec: str, scale: float = 1.0) -> str:
    return "n/a" if value is None else format(value * scale, spec)


def summary_line(metrics: dict[str, Any]) -> str:
    """The one line `bench.py` prints for a run."""
    return (
        f"{metrics['sequence']} | {metrics['variant_label']} (flow={metrics['variant']['flow']}, "
        f"depth={metrics['variant']['depth']}) | ATE RMSE {_fmt(metrics.get('ate_rmse_m'), '.2f', 100)} cm"
        f" ({metrics.get('ate_alignment') or 'no gt'}) | tracking {_fmt(metrics.get('tracking_fps'), '.1f')} FPS"
        f" | end-to-end {_fmt(metrics.get('fps_end_to_end'), '.1f')} FPS"
        f" | peak memory {_fmt(metrics.get('mem_peak_mb'), '.0f')} MB"
        f" | frames {metrics['frames']} (lost {metrics['lost_frames']}) | {metrics['status']}"
    )


def choices(kind: str, conf: Path | None = None) -> dict[str, str]:
    """What `GROUP=NAME` accepts for a component kind: the conf/GROUP/NAME.yaml files, each with the description
    of the component it builds (or, where the file picks a component under another name, such as
    seq=synth_walking building the synthetic dataset, the file's first comment line)."""
    import yaml

    from dy3dgs.run_config import CONF

    described = registry.available(kind)
    out = {}
    for path in sorted((conf or CONF).joinpath(registry.CONFIG_GROUP[kind]).glob("*.yaml")):
        text = path.read_text()
        data = yaml.safe_load(text) or {}
        if isinstance(data, dict) and data.get("name") == path.stem and path.stem in described:
            out[path.stem] = described[path.stem]
        else:
            comment = next((line.lstrip("# ").strip() for line in text.splitlines() if line.startswith("#")), "")
            out[path.stem] = comment
    return out


def _cmd_list(_: argparse.Namespace) -> int:
    for kind in registry.KINDS:
        group = registry.CONFIG_GROUP[kind]
        print(f"{kind} (choose with {group}=NAME):")
        for name, description in choices(kind).items():
            print(f"  {name:<20} {description}")
    return 0


def _data_root(arg: str | None) -> Path:
    return Path(arg or os.environ.get("DY3DGS_DATA", "data"))


def _cmd_download(args: argparse.Namespace) -> int:
    from dy3dgs.data.download import download

    if not args.sequences:
        from dy3dgs.data.catalog import CATALOG

        print("name one or more sequences: " + ", ".join(sorted(CATALOG)), file=sys.stderr)
        return 2
    for path in download(args.sequences, _data_root(args.data_root)):
        print(path)
    return 0


def _knobs(pairs: list[str]) -> dict[str, Any]:
    """`KEY=VALUE` strings -> generator knobs, values read as YAML (`jpeg_quality=0`, `camera_faults=false`)."""
    import yaml

    knobs = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set {pair!r} must be KEY=VALUE, e.g. --set camera_faults=false")
        knobs[key.strip()] = yaml.safe_load(value)
    return knobs


def _cmd_synth(args: argparse.Namespace) -> int:
    from dy3dgs.data.synthetic import write_sequence

    path = write_sequence(Path(args.out), preset=args.preset, layout=args.layout, frames=args.frames,
                          seed=args.seed, name=args.name, progress=True, **_knobs(args.set or []))
    print(path)
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from dy3dgs.depth.network.train import TrainConfig, train

    cfg = TrainConfig(seed=args.seed, threads=args.threads)
    command = f"dy3dgs train depth --seed {args.seed} --threads {args.threads}"
    if args.epochs is not None:
        cfg.epochs = args.epochs
        command += f" --epochs {args.epochs}"
    if args.out:
        cfg.out_dir = args.out
    train(cfg, command=command)
    print(Path(cfg.out_dir) / "depth_net.pt")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="dy3dgs", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list every component kind and its components").set_defaults(func=_cmd_list)
    dl = sub.add_parser("download", help="download, verify and unpack sequences into the data root")
    dl.add_argument("sequences", nargs="*", help="names as in conf/seq/, e.g. bonn_balloon2")
    dl.add_argument("--data-root", help="default: $DY3DGS_DATA or ./data")
    dl.set_defaults(func=_cmd_download)
    sy = sub.add_parser("synth", help="write a synthetic dynamic sequence in a dataset layout")
    sy.add_argument("preset", nargs="?", default="walking")
    sy.add_argument("--layout", choices=("tum", "bonn", "shibuya"), default="tum")
    sy.add_argument("--out", required=True, help="folder to write the sequence into")
    sy.add_argument("--frames", type=int, default=None)
    sy.add_argument("--seed", type=int, default=0)
    sy.add_argument("--name", help="folder name under --out, e.g. rgbd_bonn_balloon2 to stand in for that sequence")
    sy.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="a generator knob (SceneConfig field), repeatable: --set camera_faults=false "
                         "(the ideal camera) --set jpeg_quality=0 --set people=1")
    sy.set_defaults(func=_cmd_synth)
    tr = sub.add_parser("train", help="train a network of the project (depth: the compact depth network)")
    tr.add_argument("network", choices=("depth",))
    tr.add_argument("--seed", type=int, default=0, help="torch, shuffling and augmentation seed")
    tr.add_argument("--epochs", type=int, default=None, help="default: TrainConfig.epochs")
    tr.add_argument("--threads", type=int, default=1, help="torch threads (1: fastest on a loaded 2-core machine; reproducible per count)")
    tr.add_argument("--out", help="folder for depth_net.pt and history.json (default: the package's weights/)")
    tr.set_defaults(func=_cmd_train)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except Dy3dgsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
