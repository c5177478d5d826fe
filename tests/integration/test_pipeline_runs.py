"""End-to-end runs on tiny synthetic sequences: outputs, layouts, ground-truth isolation, determinism."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from repo_testing import REPO, compose_config

REQUIRED_METRICS = (
    "sequence", "variant", "frames", "lost_frames", "ate_rmse_m", "ate_rmse_kf_m", "rpe_trans_m", "rpe_rot_deg",
    "tracking_fps", "fps_end_to_end", "mapping_ms_per_kf", "network_update_ms", "mem_peak_mb",
    "mask_iou", "mask_precision", "mask_recall", "ate_rmse_sim3_m",
)

FAST = ["seq.frames=24", "mapping.concurrent=false", "save_figures=false"]


def run_once(tmp: Path, *overrides: str, name: str = "run"):
    from dy3dgs.pipeline import run

    cfg = compose_config(list(overrides), tmp)
    return run(cfg, tmp / name), tmp / name


@pytest.fixture(scope="module")
def walking_tum(tmp_path_factory) -> Path:
    """A short synthetic walking sequence written in the TUM layout, as a user's folder would be."""
    from dy3dgs.data.synthetic import write_sequence

    root = tmp_path_factory.mktemp("layouts")
    return write_sequence(root, preset="walking", layout="tum", frames=24, seed=3,
                          name="rgbd_dataset_freiburg3_synth_walking")


def test_default_run_writes_every_output(tmp_path):
    metrics, out = run_once(tmp_path, *FAST, "save_figures=true")
    for key in REQUIRED_METRICS:
        assert key in metrics, key
    assert metrics["frames"] == 24
    assert metrics["ate_rmse_m"] is not None and metrics["ate_rmse_m"] < 1.0
    assert metrics["ate_alignment"] == "sim3" and metrics["ate_rmse_sim3_m"] == metrics["ate_rmse_m"]
    assert metrics["mask_iou"] is not None
    for name in ("config.yaml", "trajectory.txt", "metrics.json", "trajectory.png", "map.ply"):
        assert (out / name).is_file(), name
    assert json.loads((out / "metrics.json").read_text())["run_id"] == metrics["run_id"]
    rows = list((tmp_path / "records" / "runs").glob("*.json"))
    assert len(rows) == 1


def test_ground_truth_never_reaches_the_estimate(tmp_path, walking_tum):
    """The same sequence with its ground-truth files removed gives the same trajectory, bit for bit."""
    blind = tmp_path / "rgbd_dataset_freiburg3_blind"
    shutil.copytree(walking_tum, blind)
    (blind / "groundtruth.txt").unlink()
    shutil.rmtree(blind / "dynamic_mask")
    common = ["seq=tum", "mapping.concurrent=false", "save_figures=false"]
    with_gt, out_a = run_once(tmp_path, *common, f"seq.path={walking_tum}", name="with_gt")
    without_gt, out_b = run_once(tmp_path, *common, f"seq.path={blind}", name="without_gt")
    assert with_gt["ate_rmse_m"] is not None and without_gt["ate_rmse_m"] is None
    poses_a = [line.split()[1:] for line in (out_a / "trajectory.txt").read_text().splitlines()
               if not line.startswith("#")]
    poses_b = [line.split()[1:] for line in (out_b / "trajectory.txt").read_text().splitlines()
               if not line.startswith("#")]
    assert poses_a == poses_b


def test_same_seed_same_trajectory_in_synchronous_mode(tmp_path):
    _, out_a = run_once(tmp_path, *FAST, name="a")
    _, out_b = run_once(tmp_path, *FAST, name="b")
    assert (out_a / "trajectory.txt").read_bytes() == (out_b / "trajectory.txt").read_bytes()


@pytest.mark.parametrize("layout, seq, folder", [
    ("bonn", "bonn_balloon2", "rgbd_bonn_balloon2"),
    ("tum", "tum_fr3_walking_xyz", "rgbd_dataset_freiburg3_walking_xyz"),
    ("shibuya", "shibuya_roadcrossing03", "TartanAir_shibuya/RoadCrossing03"),
])
def test_named_sequence_runs_on_a_synthetic_copy_in_its_layout(tmp_path, layout, seq, folder):
    from dy3dgs.data.synthetic import write_sequence

    data_root = tmp_path / "data"
    write_sequence(data_root, preset="walking", layout=layout, frames=45, seed=1, name=folder)
    metrics, out = run_once(tmp_path, f"seq={seq}", f"data_root={data_root}", "mask=fused",
                            "mapping.enabled=false", "save_figures=false")
    assert metrics["frames"] == 45
    assert metrics["ate_rmse_m"] is not None
    assert (out / "trajectory.txt").is_file()


def test_bench_prints_its_summary_line(tmp_path):
    proc = subprocess.run(
        [sys.executable, "bench.py", *FAST, f"records_dir={tmp_path / 'records'}", f"hydra.run.dir={tmp_path}/run"],
        cwd=REPO, capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = proc.stdout.strip().splitlines()[-1]
    assert "synth_walking" in line and "fused+single_pass" in line
    assert "ATE RMSE" in line and "FPS" in line and "MB" in line


def test_missing_dataset_is_one_line_naming_folder_and_download(tmp_path):
    proc = subprocess.run(
        [sys.executable, "bench.py", "seq=bonn_balloon2", f"data_root={tmp_path}/nowhere",
         f"records_dir={tmp_path / 'records'}", f"hydra.run.dir={tmp_path}/run"],
        cwd=REPO, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert "rgbd_bonn_balloon2" in lines[0] and "download" in lines[0]


@pytest.mark.parametrize("override, expected", [
    ("mask.threshold=1.5", "threshold"),
    ("tracking.keyframe_every=-1", "keyframe_every"),
    ("mask.threshold=high", "mask.threshold"),
    ("bad_frames=sometimes", "bad_frames"),
])
def test_config_mistakes_are_one_line_errors(tmp_path, override, expected):
    proc = subprocess.run(
        [sys.executable, "bench.py", override, "seq.frames=5", f"records_dir={tmp_path / 'records'}",
         f"hydra.run.dir={tmp_path}/run"],
        cwd=REPO, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and expected in lines[0], proc.stderr


def test_an_rgbd_run_is_scored_se3_and_also_sim3(tmp_path):
    metrics, _ = run_once(tmp_path, *FAST, "depth=sensor")
    assert metrics["ate_alignment"] == "se3"
    # Sim(3) also fits the scale, so it can only lower the error of the same trajectory
    assert 0 < metrics["ate_rmse_sim3_m"] <= metrics["ate_rmse_m"] + 1e-12


def test_the_first_keyframe_reaches_the_map_with_the_next_frames_mask(tmp_path, monkeypatch):
    """Frame 0 has no flow, so no mask estimate: handed over with its empty mask it would seed the people in view
    into the static map. It must reach the mapper once, after frame 1, carrying frame 1's (non-empty) mask."""
    from dy3dgs.mapping.mapper import Mapper

    received = []
    original = Mapper.add_keyframe

    def recording(self, kf):
        received.append((kf.index, int(kf.dynamic_mask.sum())))
        return original(self, kf)

    monkeypatch.setattr(Mapper, "add_keyframe", recording)
    run_once(tmp_path, *FAST, "mapping.iterations=0", "depth=sensor")  # RGB-D: frame 1 has a mask at once
    indices = [index for index, _ in received]
    assert indices[0] == 0 and indices.count(0) == 1 and indices == sorted(indices)
    assert received[0][1] > 0, "the first keyframe reached the map without a mask"
