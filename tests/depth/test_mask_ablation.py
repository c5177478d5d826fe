"""The depth-mask ablation: a declared experiment (conf/experiment/depth_mask_ablation.yaml) that the sweep runs,
and dy3dgs.depth.mask_ablation, which lays its records out as mask_ablation.md / .csv."""

from __future__ import annotations

import csv
import io

import pytest
from hydra import compose, initialize_config_dir

from dy3dgs.depth import mask_ablation
from dy3dgs.report import records
from dy3dgs.sweep import experiment_params
from repo_testing import CONF


def _record(run_id, scene, seed, mask, iou, ate_m, depth="learned", status="ok", **extra):
    """A run record as the pipeline writes it (dy3dgs.pipeline._write_outputs), with the fields the table reads."""
    row = {"run_id": run_id, "config_hash": run_id, "status": status, "sequence": scene, "seed": 0,
           "sequence_seed": seed, "repeat": 0, "variant": {"method": "dy3dgs", "depth": depth, "mask": mask}}
    if status == "ok":
        row.update(frames=150, frames_in_sequence=150, lost_frames=0, mask_iou=iou, ate_rmse_m=ate_m,
                   psnr_static_heldout=22.0, depth_map_median_rel_error=0.02 if depth == "learned" else None)
    return {**row, **extra}


def _write(folder, rows):
    for row in rows:
        records.append_record(folder, row)


def test_the_summary_lays_records_out_per_depth_mask_and_scene(tmp_path):
    folder = tmp_path / "records"
    _write(folder, [
        _record("a1", "synth_balloon", 101, "fused", 0.5, 0.010),
        _record("a2", "synth_walking", 100, "fused", 0.6, 0.020),
        _record("a3", "synth_walking", 101, "fused", 0.4, 0.030, psnr_static_heldout=24.0),
        _record("a4", "synth_walking", 100, "none", 0.0, 0.040),
        _record("a5", "synth_walking", 101, "none", status="failed", iou=None, ate_m=None, error="boom"),
        _record("a6", "synth_walking", 100, "fused", 0.7, 0.010, depth="map"),
        _record("a7", "synth_box", 100, "flow", 0.9, 0.010, status="skipped"),  # not complete: left out
    ])
    out = tmp_path / "out"
    assert mask_ablation.main([str(folder), "--out", str(out)]) == 0

    table = list(csv.DictReader(io.StringIO((out / "mask_ablation.csv").read_text())))
    assert list(table[0]) == ["depth", "mask", "scene", "runs", "failed", "mask_iou_mean", "mask_iou_std",
                              "ate_cm_mean", "ate_cm_std", "lost_frames_mean", "depth_map_median_rel_error",
                              "psnr_static_heldout", "seeds"]
    cells = {(t["depth"], t["mask"], t["scene"]): t for t in table}
    # rows in the experiment's declared order: depth learned before map, masks none..fused, walking before balloon
    assert list(cells) == [("learned", "none", "synth_walking"), ("learned", "none", "all"),
                           ("learned", "fused", "synth_walking"), ("learned", "fused", "synth_balloon"),
                           ("learned", "fused", "all"), ("map", "fused", "synth_walking"), ("map", "fused", "all")]
    walking = cells[("learned", "fused", "synth_walking")]
    assert walking["runs"] == "2" and walking["failed"] == "0"
    assert float(walking["mask_iou_mean"]) == pytest.approx(0.5)
    assert float(walking["mask_iou_std"]) == pytest.approx(0.1)
    assert float(walking["ate_cm_mean"]) == pytest.approx(2.5) and float(walking["psnr_static_heldout"]) == 23.0
    assert float(cells[("learned", "fused", "all")]["ate_cm_mean"]) == pytest.approx(2.0)
    # the failed run counts, without IoU or ATE, all its frames lost
    none = cells[("learned", "none", "synth_walking")]
    assert none["runs"] == "2" and none["failed"] == "1" and float(none["ate_cm_mean"]) == pytest.approx(4.0)
    assert float(none["lost_frames_mean"]) == 75.0
    assert cells[("map", "fused", "all")]["depth_map_median_rel_error"] == ""

    text = (out / "mask_ablation.md").read_text()
    assert "experiment=depth_mask_ablation" in text and "150 frames per run" in text and "100, 101" in text
    assert "| fused | synth_walking | 2 | 0.500 ± 0.100 | 2.50 ± 0.50 | 0.0 | 23.00 | 0.020 |" in text
    assert "### depth=map" in text and "| fused | all | 1 | 0.700 ± 0.000 | 1.00 ± 0.00 | 0.0 | 22.00 | n/a |" in text


def test_two_runs_in_one_cell_or_no_runs_are_one_line_errors(tmp_path, capsys):
    folder = tmp_path / "records"
    _write(folder, [_record("b1", "synth_box", 100, "flow", 0.5, 0.01),
                    _record("b2", "synth_box", 100, "flow", 0.6, 0.01, tracking={"x": 1})])
    assert mask_ablation.main([str(folder), "--out", str(tmp_path / "out")]) == 2
    assert "two runs in the cell depth=learned synth_box seed 100 mask=flow" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
    (tmp_path / "empty" / "runs").mkdir(parents=True)
    assert mask_ablation.main([str(tmp_path / "empty")]) == 2
    assert "no complete runs" in capsys.readouterr().err
    assert mask_ablation.main([str(tmp_path / "nowhere")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_the_experiment_declares_the_cells_the_former_script_ran():
    """Seeds outermost, then scenes, depth sources, masks; each cell is the run `bench.py seq=... seq.seed=...
    seq.frames=150 depth=... mask=... save_figures=false` was, so its records are the same runs (same identity)."""
    from dy3dgs.pipeline import run_identity

    axes = experiment_params("depth_mask_ablation")
    assert axes == {"seq.seed": ["100", "101", "102"], "seq": ["synth_walking", "synth_balloon", "synth_box"],
                    "depth": ["learned", "map"], "mask": ["none", "flow", "depth", "fused"]}
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cell = compose("config", overrides=["seq.seed=102", "seq=synth_balloon", "depth=learned", "mask=depth",
                                            "+experiment=depth_mask_ablation"])
        former = compose("config", overrides=["seq=synth_balloon", "seq.seed=102", "seq.frames=150", "depth=learned",
                                              "mask=depth", "save_figures=false"])
    assert cell.seq.frames == 150 and cell.seq.seed == 102 and not cell.save_figures
    assert run_identity(cell) == run_identity(former)
