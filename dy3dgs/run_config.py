"""What a composed run config must satisfy before the run starts: known keys only, and one seed for all.

Seeds. A run's seed is `seed + repeat` (`run_seed`, the only place it is derived). Every stochastic component
(the tracker's point subsets, the pose solver's correspondence thinning, the fused mask's K-means, the mapper's
view picks) gets its own config `seed` *added* to the run seed (`seeded`), so two repeats of one cell are two
different runs, while repeat 0 of seed 0 is the run the components' own seeds alone describe.

Keys. Hydra refuses to override a key that does not exist and suggests `+key=value` instead, which then adds a
key nothing reads: `+maks=fused` runs the default mask and records it as if it were a variant. So every key of
the composed config must be one the conf/ files declare (`check_known_keys`); the few places meant for
additions (`ADDABLE`) are open.
"""

from __future__ import annotations

import difflib
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

import yaml
from omegaconf import DictConfig, OmegaConf

from dy3dgs.errors import ConfigError

CONF = Path(__file__).resolve().parent.parent / "conf"

# Config values that are open dictionaries, where `+PATH.key=value` is how options are given (each is checked
# by what reads it: the generator's SceneConfig, the reader's intrinsics, the fused mask's cues).
ADDABLE = ("seq.knobs", "seq.intrinsics", "mask.flow", "mask.depth")
# Top-level keys outside conf/config.yaml that Hydra itself may add.
HYDRA_KEYS = ("hydra",)


def run_seed(cfg: DictConfig | Mapping[str, Any]) -> int:
    """The run's seed: `seed + repeat` (repeats of a sweep cell are repeat=0..N-1)."""
    return int(cfg["seed"]) + int(cfg["repeat"])


def seeded(group_cfg: DictConfig | Mapping[str, Any], seed: int) -> dict[str, Any]:
    """A component's config as a plain dict, its own `seed` (if it has one) offset by the run seed `seed`."""
    plain = OmegaConf.to_container(group_cfg, resolve=True) if isinstance(group_cfg, DictConfig) else dict(group_cfg)
    if plain.get("seed") is not None:
        plain["seed"] = int(plain["seed"]) + int(seed)
    return plain


@lru_cache(maxsize=None)
def _declared_top_level(conf: Path) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(config groups of the defaults list, plain keys) of conf/config.yaml."""
    root = yaml.safe_load((conf / "config.yaml").read_text())
    groups = []
    for entry in root.get("defaults", []):
        if isinstance(entry, dict):
            (key,) = entry.keys()
            key = key.removeprefix("override ").strip()
            if "/" not in key:  # hydra/job_logging etc. are Hydra's own groups
                groups.append(key)
    plain = [key for key in root if key not in ("defaults", *HYDRA_KEYS)]
    return tuple(groups), tuple(plain)


def _merge(into: dict, data: dict) -> None:
    for key, value in data.items():
        if isinstance(value, dict) and value and isinstance(into.get(key), dict):
            _merge(into[key], value)
        elif isinstance(value, dict) and value:
            into[key] = {}
            _merge(into[key], value)
        else:
            into.setdefault(key, value if isinstance(value, dict) else None)


@lru_cache(maxsize=None)
def _declared_group(conf: Path, group: str) -> dict:
    """The keys any option of `group` declares (conf/<group>/*.yaml, merged; nested dicts as dicts, everything
    else as None); empty when the group has no folder."""
    declared: dict = {}
    for path in sorted((conf / group).glob("*.yaml")):
        data = yaml.safe_load(path.read_text()) or {}
        if isinstance(data, dict):
            _merge(declared, {k: v for k, v in data.items() if k != "defaults"})
    return declared


def _unknown(path: str, known: list[str], hint_of) -> ConfigError:
    close = difflib.get_close_matches(path.rsplit(".", 1)[-1], known, n=1, cutoff=0.6)
    if close:
        return ConfigError(f"unknown config key {path!r}; did you mean {hint_of(close[0])}? "
                           f"(a `+{path}=...` override adds a key nothing reads)")
    return ConfigError(f"unknown config key {path!r}: no conf/ file declares it; drop the `+{path}=...` override "
                       f"(known here: {', '.join(sorted(known))})")


def _check_nested(value: Any, declared: dict, prefix: str) -> None:
    for sub in value.keys():
        path = f"{prefix}.{sub}"
        if path in ADDABLE:
            continue
        if str(sub) not in declared:
            raise _unknown(path, sorted(declared), lambda k: f"{prefix}.{k}=VALUE")
        below = declared[str(sub)]
        if below and isinstance(value[sub], (DictConfig, dict)):
            _check_nested(value[sub], below, path)


def check_known_keys(cfg: DictConfig | Mapping[str, Any], conf: Path = CONF) -> None:
    """Raise ConfigError naming the first key of `cfg` that no conf/ file declares, with the likely fix.

    Known keys: the groups of conf/config.yaml's defaults list and its plain keys at the top level; inside a
    group, the keys any of conf/<group>/*.yaml declares, level by level. `ADDABLE` dictionaries are open.
    """
    groups, plain = _declared_top_level(Path(conf))
    top_known = [*groups, *plain]
    for key in cfg.keys():
        key = str(key)
        if key in HYDRA_KEYS:
            continue
        if key not in top_known:
            raise _unknown(key, top_known, lambda k: f"{k}=..." if k in groups else f"{k}=VALUE")
        declared = _declared_group(Path(conf), key) if key in groups else {}
        if declared and isinstance(cfg[key], (DictConfig, dict)):
            _check_nested(cfg[key], declared, key)


def check_required_values(cfg: DictConfig) -> None:
    """Raise ConfigError for the first mandatory value (`???` in conf/) left unset, naming the option to set."""
    for group in cfg.keys():
        if OmegaConf.is_missing(cfg, group):
            raise ConfigError(f"{group} is not set: add {group}=VALUE to the command line")
        value = cfg[group]
        if not isinstance(value, DictConfig):
            continue
        for key in value.keys():
            if OmegaConf.is_missing(value, key):
                example = ("DIR (the sequence's folder, e.g. seq.path=/data/rgbd_dataset_freiburg3_walking_xyz)"
                           if (group, key) == ("seq", "path") else "VALUE")
                raise ConfigError(f"{group}={value.get('name', group)} needs {group}.{key}: add "
                                  f"{group}.{key}={example} to the command line")


def check_config(cfg: DictConfig) -> None:
    """Everything checked of a composed config before a run starts: no unknown keys, no unset mandatory value."""
    check_known_keys(cfg)
    check_required_values(cfg)
