"""The per-seed report: seeded runs laid out per sequence and seed, with means; recorded datasets left out."""

from __future__ import annotations

import pytest

from dy3dgs.report.records import append_record
from dy3dgs.report.seeds import main, seed_table


def record(run_id, sequence, seed, mask, ate_m, iou, status="ok", row="0"):
    cell = f"{mask:0<11}{row}-{sequence[-8:]:0>8}"  # one configuration per mask (and `row`), as cell_identity
    return {"run_id": run_id, "config_hash": run_id, "cell_hash": cell, "status": status, "sequence": sequence,
            "sequence_seed": seed,
            "variant_label": f"{mask}+single_pass", "variant": {"mask": mask, "pose": "single_pass"},
            "ate_rmse_kf_m": ate_m, "mask_iou": iou, "recorded_at": "2026-12-12T00:00:00+00:00"}


@pytest.fixture
def records_dir(tmp_path):
    rows = [record("a", "synth_box", 0, "flow", 0.04, 0.40), record("b", "synth_box", 1, "flow", 0.06, 0.30),
            record("c", "synth_box", 0, "fused", 0.02, 0.50), record("d", "synth_box", 1, "fused", 0.04, 0.42),
            record("e", "tum_fr3_walking_xyz", None, "fused", 0.01, None),
            record("f", "synth_box", 2, "fused", None, None, status="failed")]
    for row in rows:
        append_record(tmp_path, row)
    return tmp_path


def test_seeded_runs_are_laid_out_per_seed_with_means(records_dir):
    runs, text = seed_table(records_dir)
    assert sorted(runs["seed"].unique()) == [0, 1, 2]  # the recorded dataset is left out; the failed run counts
    fused = "Ours (fused+single_pass)"
    means = runs.groupby("variant")["ate_cm"].mean()
    assert means[fused] == pytest.approx(3.0) and means["Ours (flow+single_pass)"] == pytest.approx(5.0)
    assert runs.groupby("variant")["failed"].sum()[fused] == 1
    assert "| synth_box 1 |" in text and f"iou {fused}" in text and f"failed count {fused}" in text


def test_runs_of_another_configuration_are_not_averaged_in(tmp_path):
    append_record(tmp_path, record("a", "synth_box", 0, "fused", 0.02, 0.5))
    append_record(tmp_path, record("b", "synth_box", 0, "fused", 0.10, 0.5, row="1"))  # e.g. seq.frames=60
    runs, _ = seed_table(tmp_path)
    assert runs["variant"].nunique() == 2


def test_the_command_writes_the_report_and_names_a_wrong_folder(records_dir, tmp_path, capsys):
    out = tmp_path / "seeds.md"
    assert main([str(records_dir), "--out", str(out)]) == 0
    assert "Mean per sequence" in out.read_text()
    assert main([str(tmp_path / "nowhere")]) == 2
    assert "has no runs/ folder" in capsys.readouterr().err
    exported = tmp_path / "seeds.jsonl"
    from dy3dgs.report.records import export_records
    export_records(records_dir, exported)
    assert main([str(exported)]) == 0 and "synth_box" in capsys.readouterr().out


def test_an_older_record_without_the_seed_field_takes_it_from_its_run_folder(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "config.yaml").write_text("seq:\n  name: synthetic\n  seed: 2\n")
    row = record("g", "synth_walking", None, "fused", 0.03, 0.6)
    del row["sequence_seed"]
    row["run_dir"] = str(run_dir)
    append_record(tmp_path / "records", row)
    runs, _ = seed_table(tmp_path / "records")
    assert runs["seed"].tolist() == [2]


def test_the_metric_option_picks_the_ate_column_and_says_which(tmp_path):
    row = record("a", "synth_box", 0, "fused", 0.02, 0.5)
    row["ate_rmse_sim3_m"] = 0.015
    append_record(tmp_path, row)
    append_record(tmp_path, record("b", "synth_box", 1, "fused", 0.03, 0.5))  # an older record: no Sim(3) figure
    runs, text = seed_table(tmp_path, "ate_rmse_sim3_m")
    assert runs.set_index("seed")["ate_cm"][0] == pytest.approx(1.5)
    assert runs.set_index("seed")["ate_cm"].isna()[1]
    assert "after Sim(3) alignment, monocular and RGB-D alike" in text
    _, default_text = seed_table(tmp_path)
    assert "SE(3) with sensor depth" in default_text
