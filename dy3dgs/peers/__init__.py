"""Peers: other SLAM/odometry systems run beside ours by the same harness (`method=` axis, conf/method/).

A peer reads the sequence through our readers, runs its own program, and its trajectory is scored by the same
evaluation and written as the same run record as ours (`dy3dgs.pipeline.run` hands a run whose `method.name` is
not `dy3dgs` to `run_peer`). Records carry `variant["method"]` (and flat `variant_method`); records without it are
ours.

    python bench.py method=dso seq=synth_box seq.frames=300      # DSO (make dso builds it)
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from dy3dgs.errors import ConfigError, Dy3dgsError

#: peer name (conf/method/NAME.yaml) -> the module that runs it (it provides `run(cfg, out_dir) -> metrics`)
PEERS = {"dso": "dy3dgs.peers.dso"}

#: config groups that configure our pipeline only: a peer's run identity leaves them out, so changing our
#: defaults does not make every peer cell of a resumable sweep run again
OURS_ONLY_GROUPS = ("flow", "depth", "mask", "pose", "tracking", "loss", "renderer", "mapping")

#: method settings that say where the program is or how long to wait for it, not what it computes
NON_IDENTITY_METHOD_KEYS = ("binary", "timeout_s", "keep_scratch", "scratch_dir")


class PeerError(Dy3dgsError):
    """A peer cannot run (program absent, crashed, timed out) or its output cannot be read."""


def peer_module(name: str):
    """The module running peer `name`; a ConfigError listing the known peers for an unknown one."""
    if name not in PEERS:
        raise ConfigError(f"method={name!r} is not a known method; choose dy3dgs or one of: {', '.join(PEERS)}")
    return importlib.import_module(PEERS[name])


def peer_variant(cfg: DictConfig) -> dict[str, str]:
    """The record's `variant` for a peer run: the method's name, and our component axes set to what the peer
    has in their place ("none": no dynamic mask, no rendering; the pose axis names the peer), so a peer's rows can
    never be counted into one of our variants' cells."""
    name = str(cfg.method.name)
    return {"method": name, "mask": "none", "pose": name, "flow": "none", "depth": "none", "loss": "none",
            "renderer": "none"}


def peer_identity(cfg: DictConfig) -> str:
    """Run identity (config hash) of a peer run: the config less our pipeline's groups and the method's
    location/timeout settings (see OURS_ONLY_GROUPS, NON_IDENTITY_METHOD_KEYS)."""
    from dy3dgs.pipeline import NON_IDENTITY_KEYS
    from dy3dgs.report import records

    resolved = OmegaConf.to_container(cfg, resolve=True)
    for key in (*NON_IDENTITY_KEYS, *OURS_ONLY_GROUPS):
        resolved.pop(key, None)
    resolved["method"] = {k: v for k, v in resolved["method"].items() if k not in NON_IDENTITY_METHOD_KEYS}
    if isinstance(resolved.get("seq"), dict):
        resolved["seq"] = {k: v for k, v in resolved["seq"].items() if k != "cache_dir"}
    return records.config_hash(resolved)


def run_peer(cfg: DictConfig, out_dir: Path) -> dict[str, Any]:
    """Run the peer named by `cfg.method.name` on `cfg.seq`, write its run record into `out_dir` and the records
    folder, and return its metrics (the same keys as ours, see dy3dgs.peers.record). The config is checked as
    ours is (no unknown keys, no unset mandatory value) before anything runs."""
    from dy3dgs.run_config import check_config

    module = peer_module(str(cfg.method.name))
    check_config(cfg)
    return module.run(cfg, Path(out_dir))
