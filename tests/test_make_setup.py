"""`make setup` asks for torch's CPU build explicitly, falls back to the plain package where PyTorch's CPU index
cannot be reached, and says which build it got (run with a stand-in pip that logs its calls)."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from repo_testing import REPO

FAKE_PIP = """#!/bin/sh
echo "$*" >> "$FAKE_PIP_LOG"
case "$*" in *--index-url*) exit "$INDEX_EXIT";; esac
exit 0
"""


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
@pytest.mark.parametrize("index_reachable", [True, False])
def test_setup_asks_for_the_cpu_build_and_falls_back(tmp_path, index_reachable):
    pip = tmp_path / "pip"
    pip.write_text(FAKE_PIP)
    pip.chmod(0o755)
    log = tmp_path / "pip.log"
    proc = subprocess.run(["make", "-s", "setup", f"PIP={pip}", f"PYTHON={sys.executable}"], cwd=REPO,
                          capture_output=True, text=True, timeout=120,
                          env={"PATH": "/usr/bin:/bin", "FAKE_PIP_LOG": str(log),
                               "INDEX_EXIT": "0" if index_reachable else "1"})
    assert proc.returncode == 0, proc.stderr
    calls = log.read_text().splitlines()
    first = calls[0].split()
    assert first[first.index("--index-url") + 1] == "https://download.pytorch.org/whl/cpu"
    assert "torch==2.13.0" in first and "--retries" in first and "--timeout" in first
    fallback = [c for c in calls[1:] if "torch==2.13.0" in c.split()]
    assert bool(fallback) is (not index_reachable)
    assert "cannot be reached" in proc.stderr if not index_reachable else "cannot be reached" not in proc.stderr
    import torch

    expected = "CPU build" if torch.version.cuda is None else f"CUDA {torch.version.cuda} build"
    assert f"setup: torch {torch.__version__} {expected}" in proc.stdout
