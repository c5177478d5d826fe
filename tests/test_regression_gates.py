"""Regression gates: tracking must not get worse. Thresholds live in conf/thresholds.yaml.

The synthetic gates run the quick variants end to end (bench's own pipeline, mapping off) on short synthetic
sequences over several generator seeds in `make test` (dy3dgs.eval.gates: a gate holds when the median over the
seeds is under its ceiling); the real-sequence gates run in `make test-slow` when the sequences are under the
data root, against ceilings derived from the paper's published figures.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import yaml

from dy3dgs.eval import gates
from repo_testing import CONF, compose_config

GATES = yaml.safe_load((CONF / "thresholds.yaml").read_text())
SYNTHETIC = gates.load(CONF / "thresholds.yaml")
SEEDS = list(SYNTHETIC["seeds"])


@pytest.fixture(scope="module")
def runner(tmp_path_factory) -> gates.GateRunner:
    """One runner for the module: a run shared by two gates (the balloon ATE gate and its ratio gate) runs once."""
    return gates.GateRunner(compose_config, tmp_path_factory.mktemp("gates"), SYNTHETIC["frames"])


def _run(tmp_path: Path, seq: str, variant: dict, frames: int | None, extra: list[str] = ()) -> dict:
    from dy3dgs.pipeline import run

    overrides = [f"seq={seq}", *(f"{axis}={name}" for axis, name in variant.items()),
                 "mapping.enabled=false", "save_figures=false", *extra]
    if frames is not None:
        overrides.append(f"seq.frames={frames}")
    cfg = compose_config(overrides, tmp_path)
    return run(cfg, tmp_path / "_".join([seq, *variant.values()]), progress=False)


def test_every_gate_runs_over_three_seeds_and_shows_its_measured_figures():
    assert len(SEEDS) >= 3 and len(set(SEEDS)) == len(SEEDS)
    for gate in [*SYNTHETIC["gates"], *SYNTHETIC["ratios"]]:
        measured = gate.get("measured")
        assert measured and len(measured["seeds"]) == len(SEEDS), f"{gates.gate_key(gate)}: no measured figures"


def _params(section: str):
    """The gates of a section: `slow: true` ones marked slow (`make test-slow`); a `known_failure` one is a strict
    xfail with that reason (it errors as soon as the gate holds again, so the note cannot outlive the failure)."""
    def marks(gate: dict) -> list:
        out = [pytest.mark.slow] if gate.get("slow") else []
        if gate.get("known_failure"):
            out.append(pytest.mark.xfail(reason=gate["known_failure"], strict=True))
        return out

    return [pytest.param(g, id=gates.gate_key(g), marks=marks(g)) for g in SYNTHETIC[section]]


@pytest.mark.parametrize("gate", _params("gates"))
def test_synthetic_ate_gate(runner, gate):
    verdict = runner.ate_gate(gate, SEEDS)
    assert verdict.holds, verdict.line()


@pytest.mark.parametrize("gate", _params("ratios"))
def test_synthetic_masking_gate(runner, gate):
    """The dynamic mask must keep paying for itself: median ATE(with mask) / ATE(mask=none) <= ratio_max."""
    verdict = runner.ratio_gate(gate, SEEDS)
    assert verdict.holds, verdict.line()


def test_the_masking_gate_fails_a_variant_without_its_mask(runner):
    """mask=none in place of fused (on the runs the masking gate made already) must fail the masking gate: the
    gate can fail, and a variant that masks nothing does not pass for one that does."""
    gate = SYNTHETIC["ratios"][0]
    verdict = runner.ratio_gate(gate, SEEDS, variant={**gate["variant"], "mask": "none"})
    assert not verdict.holds, verdict.line()


def test_write_measured_replaces_only_the_measured_lines(tmp_path):
    path = tmp_path / "thresholds.yaml"
    text = (CONF / "thresholds.yaml").read_text()
    path.write_text(text)
    count = len(SYNTHETIC["gates"]) + len(SYNTHETIC["ratios"])
    verdicts = [gates.Verdict(f"g{i}", (0.01, 0.02, 0.04), 0.05) for i in range(count)]
    gates.write_measured(verdicts, path, note="test")
    after = gates.load(path)
    assert after["gates"][0]["measured"] == {"seeds": [0.01, 0.02, 0.04], "median": 0.02, "note": "test"}
    assert [g["ate_rmse_max_m"] for g in after["gates"]] == [g["ate_rmse_max_m"] for g in SYNTHETIC["gates"]]
    changed = [a for a, b in zip(text.splitlines(), path.read_text().splitlines()) if a != b]
    assert len(changed) == count and all("measured:" in line for line in changed)


def _real_gates():
    """(sequence, ceiling in metres) from the paper's published figures of the full method."""
    from dy3dgs.report.published import load_published

    real = GATES["real"]
    for table_name in real["tables"]:
        table = load_published(table_name)
        row = next(r for r in table.rows if r.method == real["method"])
        for seq, value in row.values.items():
            if isinstance(value, (int, float)):
                yield pytest.param(seq, real["tolerance_factor"] * value / 100.0, id=seq)


@pytest.mark.slow
@pytest.mark.real_data
@pytest.mark.parametrize("seq, ceiling_m", list(_real_gates()))
def test_real_sequence_gate(tmp_path, seq, ceiling_m):
    data_root = os.environ.get("DY3DGS_DATA", "data")
    folder = yaml.safe_load((CONF / "seq" / f"{seq}.yaml").read_text())["path"].replace("${data_root}", data_root)
    if not Path(folder).is_dir():
        pytest.skip(f"{seq} not found at {folder} (`dy3dgs download {seq}` fetches it)")
    metrics = _run(tmp_path, seq, GATES["real"]["variant"], None, [f"data_root={data_root}"])
    assert metrics["ate_rmse_kf_m"] is not None
    assert metrics["ate_rmse_kf_m"] <= ceiling_m, f"{seq}: {metrics['ate_rmse_kf_m']:.4f} m > {ceiling_m:.4f} m"
