"""The full mapping runs: a declared experiment (conf/experiment/full_runs.yaml) that the sweep runs, and
results/mapping/make_full_runs.py, which writes their tables (and ghosting figures) from the records."""

from __future__ import annotations

import importlib.util
import json

import pytest
from hydra import compose, initialize_config_dir

from dy3dgs.report import records
from dy3dgs.sweep import experiment_params
from repo_testing import CONF, REPO


@pytest.fixture(scope="module")
def full_runs():
    spec = importlib.util.spec_from_file_location("make_full_runs", REPO / "results" / "mapping" / "make_full_runs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _record(tmp_path, run_id, loss, psnr_heldout, psnr_kf, fps, mapped=True, overrides=(), **extra):
    """A run record as the pipeline writes it, with a run folder holding Hydra's overrides.yaml."""
    run_dir = tmp_path / "runs" / run_id
    (run_dir / ".hydra").mkdir(parents=True)
    words = ["+experiment=full_runs", "seq=synth_walking", "seq.seed=10", f"loss={loss}", *overrides]
    (run_dir / ".hydra" / "overrides.yaml").write_text("".join(f"- {w}\n" for w in words))
    row = {"run_id": run_id, "config_hash": run_id, "status": "ok", "sequence": "synth_walking", "seed": 0,
           "sequence_seed": 10, "repeat": 0, "run_dir": str(run_dir), "frames_in_sequence": 300,
           "variant": {"method": "dy3dgs", "loss": loss, "mask": "fused"}, "ate_rmse_m": 0.0157,
           "tracking_fps": 2 * fps, "fps_end_to_end": fps, "wall_s": 40.0, "keyframes": 30}
    if mapped:
        row.update(psnr_static=psnr_kf, ssim_static=0.6, psnr_static_heldout=psnr_heldout, ssim_static_heldout=0.59,
                   heldout_views=30, mapping_ms_per_kf=6049.5, optimised_keyframes=7, gaussians=47208)
    return {**row, **extra}


def test_the_summary_writes_the_table_gains_and_speed_from_records(tmp_path, full_runs):
    folder = tmp_path / "records"
    for row in (_record(tmp_path, "u1", "uniform", 22.0, 22.5, 6.0, overrides=["mapping=low"]),
                _record(tmp_path, "p1", "paper", 23.0, 23.25, 7.0, overrides=["mapping=low"]),
                _record(tmp_path, "t1", "paper", None, None, 10.0, mapped=False,
                        overrides=["mapping=low", "mapping.enabled=false", "save_figures=false"])):
        records.append_record(folder, row)
    out = tmp_path / "out"
    assert full_runs.main([str(folder), "--name", "fr", "--out", str(out), "--no-figures"]) == 0

    summary = json.loads((out / "fr.json").read_text())
    assert [(r["scene"], r["seed"], r["loss"]) for r in summary["rows"]] == [("walking", 10, "paper"),
                                                                           ("walking", 10, "uniform")]
    assert summary["rows"][0]["metrics"]["gaussians"] == 47208 and summary["frames"] == 300
    assert summary["gains"] == {"walking_s10": {"psnr_gain_db_heldout": 1.0, "psnr_gain_db_keyframes": 0.75}}
    speed = summary["speed"]["walking_s10"]
    assert speed["ratio"] == pytest.approx(0.7) and speed["ratio_within_run"] == pytest.approx(0.5)
    assert summary["extra_overrides"] == ["mapping=low"] and summary["figures"] == {}
    assert summary["commands"][-1] == ("python bench.py +experiment=full_runs seq=synth_walking seq.seed=10 "
                                       "loss=paper mapping=low mapping.enabled=false save_figures=false")
    text = (out / "fr.md").read_text()
    assert ("| walking | 10 | paper | 23.00 dB | 0.590 | 23.25 dB | 0.600 | 1.57 | 6050 | 7 / 30 | 47208 | 14.00 "
            "| 7.00 |") in text
    assert "- walking_s10: held-out +1.00 dB, keyframes +0.75 dB" in text
    assert "7.00 FPS with mapping, 10.00 FPS with mapping.enabled=false: ratio 0.70" in text
    assert "experiment=full_runs` with mapping=low" in text


def test_a_failed_run_or_two_runs_in_a_cell_are_one_line_errors(tmp_path, full_runs, capsys):
    folder = tmp_path / "records"
    records.append_record(folder, _record(tmp_path, "p1", "paper", 23.0, 23.0, 7.0))
    records.append_record(folder, _record(tmp_path, "p2", "paper", 21.0, 21.0, 7.0, mapping={"x": 1}))
    assert full_runs.main([str(folder), "--out", str(tmp_path / "out"), "--no-figures"]) == 2
    assert "two runs in the cell walking 10 paper (p1, p2)" in capsys.readouterr().err
    records.append_record(folder, {"run_id": "p2", "status": "failed", "error": "boom", "sequence": "synth_walking",
                                   "sequence_seed": 10, "variant": {"loss": "paper"}})
    assert full_runs.main([str(folder), "--out", str(tmp_path / "out"), "--no-figures"]) == 2
    assert "is failed: boom" in capsys.readouterr().err
    # figures need the maps of the run folders
    folder = tmp_path / "records2"
    records.append_record(folder, _record(tmp_path / "b", "p1", "paper", 23.0, 23.0, 7.0))
    records.append_record(folder, _record(tmp_path / "b", "u1", "uniform", 22.0, 22.0, 7.0))
    assert full_runs.main([str(folder), "--out", str(tmp_path / "out")]) == 2
    assert "has no map.ply" in capsys.readouterr().err
    # ... unless the figures are asked only for other seeds (each figure is ~1.5 MB: commit a few)
    assert full_runs.main([str(folder), "--out", str(tmp_path / "out"), "--figure-seeds", "0"]) == 0
    assert json.loads((tmp_path / "out" / "full_runs_tuning.json").read_text())["figures"] == {}


def test_the_experiment_declares_the_runs_the_former_script_ran():
    """Each cell, and the tracking-only run, is the run the former script's bench.py command was (same identity)."""
    from dy3dgs.pipeline import run_identity

    assert experiment_params("full_runs") == {"seq": ["synth_walking", "synth_balloon", "synth_box"],
                                              "seq.seed": ["10"], "loss": ["paper", "uniform"]}
    former = ["seq=synth_box", "seq.seed=10", "seq.frames=300", "loss=uniform", "save_figures=true"]
    alone = ["mapping.enabled=false", "save_figures=false"]
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cell = compose("config", overrides=["seq=synth_box", "seq.seed=10", "loss=uniform", "+experiment=full_runs"])
        tracking = compose("config", overrides=["seq=synth_box", "seq.seed=10", "loss=uniform", *alone,
                                                "+experiment=full_runs"])
        assert run_identity(cell) == run_identity(compose("config", overrides=former))
        assert run_identity(tracking) == run_identity(compose("config", overrides=[*former, *alone]))
    assert cell.seq.frames == 300 and cell.save_figures and not tracking.mapping.enabled


def test_the_keep_up_table_sets_each_setting_beside_the_tracking_only_runs(tmp_path):
    spec = importlib.util.spec_from_file_location("make_keep_up", REPO / "results" / "mapping" / "make_keep_up.py")
    keep_up = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(keep_up)
    fixed, quick, off = tmp_path / "fixed", tmp_path / "quick", tmp_path / "off"
    records.append_record(fixed, _record(tmp_path, "f1", "paper", 23.5, 23.7, 7.0, frames=300))
    records.append_record(fixed, _record(tmp_path, "f2", "uniform", 21.0, 21.2, 6.0, frames=300))  # another loss
    records.append_record(quick, _record(tmp_path, "q1", "paper", 23.3, 23.5, 8.5, frames=300))
    records.append_record(off, _record(tmp_path, "o1", "paper", None, None, 10.0, mapped=False, frames=300))
    out = tmp_path / "out"
    assert keep_up.main([f"fixed={fixed}", f"keep up={quick}", "--off", str(off), "--out", str(out)]) == 0
    rows = json.loads((out / "keep_up.json").read_text())["rows"]
    assert [(r["setting"], r["psnr_static_heldout"]) for r in rows] == [("fixed", 23.5), ("keep up", 23.3)]
    assert [r["end_to_end_ratio"] for r in rows] == pytest.approx([0.7, 0.85])
    assert rows[0]["wall_beyond_tracking_s"] == pytest.approx(40.0 - 300 / 14.0)  # wall_s 40, tracking 2 x 7 FPS
    text = (out / "keep_up.md").read_text()
    assert "| keep up | walking | 10 | 23.30 dB |" in text and "| 0.85 |" in text
    with pytest.raises(SystemExit, match="no finished runs"):
        keep_up.main([f"empty={tmp_path / 'none'}", "--off", str(off), "--out", str(out)])
