"""The mapper's regression gates (conf/thresholds.yaml, `mapping`): the map must not get worse.

The mapper alone on short generated sequences with ground-truth poses, masks and sensor depth, over three generator
seeds (dy3dgs.eval.map_gates: a gate holds when the median over the seeds reaches its floor).
"""

from __future__ import annotations

import pytest

from dy3dgs.eval import map_gates
from repo_testing import CONF

SECTION = map_gates.load(CONF / "thresholds.yaml")
SEEDS = list(SECTION["seeds"])


@pytest.fixture(scope="module")
def runner() -> map_gates.MapGateRunner:
    """One runner for the module: the gain gate reuses the PSNR gate's loss=paper runs."""
    return map_gates.MapGateRunner(SECTION)


def test_every_mapping_gate_runs_over_three_seeds_and_shows_its_measured_figures():
    assert len(SEEDS) >= 3 and len(set(SEEDS)) == len(SEEDS)
    for gate in SECTION["gates"]:
        measured = gate.get("measured_db")
        assert measured and len(measured["seeds"]) == len(SEEDS), f"{map_gates.gate_key(gate)}: no measured figures"
        assert ("psnr_min_db" in gate) != ("gain_min_db" in gate), f"{map_gates.gate_key(gate)}: one floor per gate"


@pytest.mark.parametrize("gate", SECTION["gates"], ids=map_gates.gate_key)
def test_mapping_gate(runner, gate):
    verdict = runner.verdict(gate, SEEDS)
    assert verdict.holds, verdict.line()


def test_the_psnr_gate_fails_a_map_that_is_never_optimised():
    """With no optimisation step the seeded map is far from sharp: the PSNR gate must fail it (it can fail)."""
    gate = next(g for g in SECTION["gates"] if "psnr_min_db" in g)
    verdict = map_gates.MapGateRunner(SECTION, iterations=0).verdict(gate, SEEDS[:1])
    assert not verdict.holds, verdict.line()


def test_the_gain_gate_fails_when_both_losses_map_the_people():
    """seed_dynamic + no pruning of dynamic-born Gaussians makes loss=paper keep the people too: no gain left."""
    gate = next(g for g in SECTION["gates"] if "gain_min_db" in g)
    verdict = map_gates.MapGateRunner(SECTION, dynamic_aware=False).verdict(gate, SEEDS[:1])
    assert not verdict.holds, verdict.line()
