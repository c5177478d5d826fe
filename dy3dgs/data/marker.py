"""Which kind of data a sequence folder holds: a real recording, or frames of our synthetic generator.

The generator writes `dy3dgs_synthetic.json` (generator, version, preset, layout, frames, seed) into every
sequence folder it makes, including stand-ins written under a real sequence's name (`dy3dgs synth --name
rgbd_bonn_balloon2`). Readers report `data_kind` from that file alone, never from the folder's name: a folder
without it is a recording ("real").
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

SYNTHETIC_MARKER = "dy3dgs_synthetic.json"
# The completion marker that generator versions before the data-kind marker wrote (still in users' caches).
LEGACY_MARKER = ".synthetic_complete.json"
DATA_KINDS = ("real", "synthetic")


def write_marker(folder: Path, info: dict[str, Any]) -> Path:
    """Write the marker into `folder`: `info` (preset, layout, frames, seed, ...) under generator's name."""
    path = Path(folder) / SYNTHETIC_MARKER
    path.write_text(json.dumps({"generator": "dy3dgs.data.synthetic", **info}, indent=1, sort_keys=True) + "\n")
    return path


def data_kind_of(folder: str | Path | None) -> str:
    """'synthetic' when `folder` holds the generator's marker (or its legacy completion marker), else 'real';
    'unknown' when there is no folder to look in."""
    if folder is None:
        return "unknown"
    folder = Path(folder)
    if (folder / SYNTHETIC_MARKER).is_file() or (folder / LEGACY_MARKER).is_file():
        return "synthetic"
    return "real"
