"""The registry lists what exists and fails on unknown names with one line that lists the known ones."""

from __future__ import annotations

import subprocess
import sys

import pytest

from dy3dgs import registry
from dy3dgs.errors import ConfigError

EXPECTED = {
    "dataset": {"tum", "bonn", "shibuya", "synthetic"},
    "flow": {"dis", "farneback", "spynet", "raft"},
    "depth": {"sensor", "map", "depth_anything_v2"},
    "mask": {"none", "flow", "depth", "fused"},
    "pose": {"single_pass", "iterative"},
    "loss": {"paper", "uniform", "static_only", "no_depth"},
    "renderer": {"torch", "cpu", "gsplat"},
}


@pytest.mark.parametrize("kind", registry.KINDS)
def test_every_kind_has_its_components_with_descriptions(kind):
    found = registry.available(kind)
    assert EXPECTED[kind] <= set(found)
    assert all(description for description in found.values())


def test_unknown_name_lists_known_names():
    with pytest.raises(ConfigError) as info:
        registry.build("mask", {"name": "fussed"})
    message = str(info.value)
    assert "\n" not in message
    assert "fussed" in message and "fused" in message and "flow" in message


def test_unknown_option_and_wrong_type_are_one_line_errors():
    with pytest.raises(ConfigError, match="no option 'colour'"):
        registry.build("flow", {"name": "dis", "colour": 1})
    with pytest.raises(ConfigError, match="wrong type"):
        registry.build("mask", {"name": "fused", "threshold": "high"})


def test_cli_list_prints_every_kind():
    proc = subprocess.run([sys.executable, "-m", "dy3dgs.cli", "list"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    # the synthetic dataset is chosen through its configs (seq=synth_walking, ...), not by its component name
    listed = EXPECTED | {"dataset": {"tum", "bonn", "shibuya", "synth_walking", "bonn_balloon2"}}
    for kind, names in listed.items():
        assert f"{kind} (choose with" in proc.stdout
        for name in names:
            assert f"  {name} " in proc.stdout


def test_cli_list_names_only_what_a_config_can_choose():
    """Every NAME it prints under `GROUP=NAME` is a conf/GROUP/NAME.yaml (`seq=synthetic` is not one)."""
    from repo_testing import CONF

    proc = subprocess.run([sys.executable, "-m", "dy3dgs.cli", "list"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    group = None
    for line in proc.stdout.splitlines():
        if line.endswith("=NAME):"):
            group = line.split("choose with ")[1].split("=")[0]
        elif line.startswith("  "):
            name = line.split()[0]
            assert (CONF / group / f"{name}.yaml").is_file(), f"`dy3dgs list` offers {group}={name}"
    assert "  synthetic " not in proc.stdout
