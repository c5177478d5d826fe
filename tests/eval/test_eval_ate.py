"""ATE/RPE: cross-checked against the evo_ape command line on real TUM files, alignment invariances, RPE on a
known perturbation, keyframes-only restriction."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from dy3dgs.eval.ate import EvaluationError, ate, ate_keyframes, restrict_to_timestamps, rpe
from dy3dgs.eval.trajectory_io import read_tum_trajectory
from dy3dgs.geometry import invert, se3_exp
from dy3dgs.types import Trajectory
from repo_testing import TEST_DATA

# evo's own test trajectories (GPL-3.0) on TUM ground truth (CC BY 4.0), copied with their sources
TUM_TRAJ = TEST_DATA / "tum_trajectories"

# (ground truth, estimate, alignment, evo_ape flag, the figure ../shared/README.md lists for evo 1.38.1)
EVO_CASES = [
    ("freiburg1_xyz-groundtruth.txt", "freiburg1_xyz-rgbdslam.txt", "se3", "-a", 0.013470),
    ("freiburg1_xyz-groundtruth.txt", "freiburg1_xyz-ORB_kf_mono.txt", "sim3", "-as", 0.009755),
    ("fr2_desk_groundtruth.txt", "fr2_desk_ORB.txt", "se3", "-a", 0.008119),
    ("fr2_desk_groundtruth.txt", "fr2_desk_ORB_kf_mono.txt", "sim3", "-as", 0.007729),
]


def _evo_ape_cli() -> str:
    beside = Path(sys.executable).parent / "evo_ape"
    found = str(beside) if beside.exists() else shutil.which("evo_ape")
    if not found:
        pytest.skip("evo_ape command line not installed (pip install evo)")
    return found


@pytest.mark.parametrize("gt_name,est_name,align,flag,published", EVO_CASES)
def test_ate_equals_evo_ape_on_real_tum_files(gt_name, est_name, align, flag, published, tmp_path):
    if not TUM_TRAJ.is_dir():
        pytest.skip(f"real TUM trajectories absent ({TUM_TRAJ})")
    gt_file, est_file = TUM_TRAJ / gt_name, TUM_TRAJ / est_name
    zip_path = tmp_path / "ape.zip"
    out = subprocess.run(
        [_evo_ape_cli(), "tum", str(gt_file), str(est_file), flag, "--no_warnings", "--save_results", str(zip_path)],
        capture_output=True, text=True, timeout=120, check=True, cwd=tmp_path,
    ).stdout
    printed = float(re.search(r"^\s*rmse\s+([0-9.]+)\s*$", out, re.MULTILINE).group(1))
    with zipfile.ZipFile(zip_path) as archive:
        evo_stats = json.loads(archive.read("stats.json"))

    ours = ate(read_tum_trajectory(gt_file), read_tum_trajectory(est_file), align=align)

    assert abs(ours.rmse_m - evo_stats["rmse"]) < 1e-6
    assert abs(ours.mean_m - evo_stats["mean"]) < 1e-6
    assert abs(ours.median_m - evo_stats["median"]) < 1e-6
    assert abs(ours.max_m - evo_stats["max"]) < 1e-6
    # The printed figure (6 decimals) and the README's figure agree with ours at that precision.
    assert round(ours.rmse_m, 6) == pytest.approx(printed, abs=1e-12)
    assert round(ours.rmse_m, 6) == pytest.approx(published, abs=1e-12)


@pytest.mark.parametrize("gt_name,est_name,align,flag", [
    ("freiburg1_xyz-groundtruth.txt", "freiburg1_xyz-rgbdslam.txt", "se3", "-a"),
    ("fr2_desk_groundtruth.txt", "fr2_desk_ORB_kf_mono.txt", "sim3", "-as"),
])
def test_rpe_equals_evo_rpe_on_real_tum_files(gt_name, est_name, align, flag, tmp_path):
    if not TUM_TRAJ.is_dir():
        pytest.skip(f"real TUM trajectories absent ({TUM_TRAJ})")
    gt_file, est_file = TUM_TRAJ / gt_name, TUM_TRAJ / est_name
    cli = _evo_ape_cli().replace("evo_ape", "evo_rpe")
    evo = {}
    for key, relation in (("trans", "trans_part"), ("rot", "angle_deg")):
        zip_path = tmp_path / f"{key}.zip"
        subprocess.run([cli, "tum", str(gt_file), str(est_file), flag, "-r", relation, "--delta", "1",
                        "--delta_unit", "f", "--no_warnings", "--save_results", str(zip_path)],
                       capture_output=True, text=True, timeout=120, check=True, cwd=tmp_path)
        with zipfile.ZipFile(zip_path) as archive:
            evo[key] = json.loads(archive.read("stats.json"))["rmse"]
    ours = rpe(read_tum_trajectory(gt_file), read_tum_trajectory(est_file), delta=1, align=align)
    assert ours.trans_rmse_m == pytest.approx(evo["trans"], abs=1e-9)
    assert ours.rot_rmse_deg == pytest.approx(evo["rot"], abs=1e-7)


def _random_trajectory(n: int = 60, seed: int = 0) -> Trajectory:
    rng = np.random.default_rng(seed)
    poses = [np.eye(4)]
    for _ in range(n - 1):
        step = np.concatenate([rng.normal(0, 0.05, 3), rng.normal(0, 0.03, 3)])
        poses.append(poses[-1] @ se3_exp(step))
    return Trajectory(np.arange(n) * 0.1 + 1000.0, np.stack(poses))


def _sim3(scale: float, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    T = se3_exp(np.concatenate([rng.normal(0, 1.0, 3), rng.normal(0, 0.7, 3)]))
    S = T.copy()
    S[:3, :3] *= scale
    return S


def _apply_sim3(S: np.ndarray, traj: Trajectory) -> Trajectory:
    """World change x' = s R x + t of camera-to-world poses (rotation unscaled, position scaled)."""
    scale = np.cbrt(np.linalg.det(S[:3, :3]))
    R, t = S[:3, :3] / scale, S[:3, 3]
    poses = traj.poses.copy()
    poses[:, :3, :3] = R @ traj.poses[:, :3, :3]
    poses[:, :3, 3] = scale * traj.positions @ R.T + t
    return Trajectory(traj.timestamps, poses)


def test_ate_is_zero_for_a_sim3_copy_with_sim3_and_not_with_se3():
    gt = _random_trajectory()
    est = _apply_sim3(_sim3(scale=0.37), gt)
    sim3 = ate(gt, est, align="sim3")
    assert sim3.rmse_m < 1e-9
    assert sim3.matched == len(gt)
    assert sim3.scale == pytest.approx(1 / 0.37, rel=1e-9)
    assert ate(gt, est, align="se3").rmse_m > 1e-2
    assert ate(gt, est, align="none").rmse_m > 1e-1


def test_se3_alignment_removes_a_rigid_change_of_world():
    gt = _random_trajectory(seed=3)
    est = _apply_sim3(_sim3(scale=1.0, seed=4), gt)
    assert ate(gt, est, align="se3").rmse_m < 1e-9
    assert ate(gt, est, align="none").rmse_m > 1e-1


def test_ate_of_known_offsets_without_alignment():
    gt = _random_trajectory(n=10)
    est_poses = gt.poses.copy()
    est_poses[::2, 0, 3] += 0.03  # every other pose 3 cm off, the rest exact
    result = ate(gt, Trajectory(gt.timestamps, est_poses), align="none")
    assert result.rmse_m == pytest.approx(np.sqrt(0.5 * 0.03**2))
    assert result.max_m == pytest.approx(0.03)
    assert result.median_m == pytest.approx(0.015)


def test_association_drops_poses_outside_max_diff():
    gt = _random_trajectory(n=20)
    shifted = Trajectory(gt.timestamps + np.where(np.arange(20) < 10, 0.005, 0.05), gt.poses)
    assert ate(gt, shifted, align="se3", max_diff_s=0.01).matched == 10
    with pytest.raises(EvaluationError):
        ate(gt, Trajectory(gt.timestamps + 5.0, gt.poses), align="se3")


def test_rpe_on_a_known_perturbation():
    gt = _random_trajectory(n=30, seed=5)
    est_poses = gt.poses.copy()
    # Perturb one relative motion: pose k onwards is moved by a fixed local offset -> exactly one RPE pair errs.
    k = 15
    offset = se3_exp(np.array([0.02, 0.0, 0.0, 0.0, 0.0, np.radians(2.0)]))
    for i in range(k, 30):
        est_poses[i] = gt.poses[k - 1] @ offset @ invert(gt.poses[k - 1]) @ gt.poses[i]
    result = rpe(gt, Trajectory(gt.timestamps, est_poses), delta=1, align="none")
    assert result.pairs == 29
    assert result.rot_rmse_deg == pytest.approx(np.sqrt(2.0**2 / 29), rel=1e-6)
    assert result.trans_rmse_m > 0
    exact = rpe(gt, gt, delta=1, align="none")
    assert exact.trans_rmse_m < 1e-12 and exact.rot_rmse_deg < 1e-5


def test_rpe_ignores_monocular_scale_with_sim3():
    gt = _random_trajectory(seed=7)
    est = _apply_sim3(_sim3(scale=2.5, seed=8), gt)
    assert rpe(gt, est, align="sim3").trans_rmse_m < 1e-9
    assert rpe(gt, est, align="se3").trans_rmse_m > 1e-2


def test_keyframes_only_restricts_to_keyframe_timestamps():
    gt = _random_trajectory(n=40)
    est_poses = gt.poses.copy()
    est_poses[1::2, 1, 3] += 0.5  # only non-keyframes are wrong
    est = Trajectory(gt.timestamps, est_poses)
    keyframes = gt.timestamps[::2]
    assert len(restrict_to_timestamps(est, keyframes)) == 20
    assert ate_keyframes(gt, est, keyframes, align="se3").rmse_m < 1e-9
    assert ate(gt, est, align="se3").rmse_m > 0.1


def test_unknown_alignment_is_one_clear_error():
    gt = _random_trajectory(n=5)
    with pytest.raises(EvaluationError, match="sim3, se3, none"):
        ate(gt, gt, align="umeyama")


def test_command_line_prints_the_evo_figure(capsys):
    if not TUM_TRAJ.is_dir():
        pytest.skip(f"real TUM trajectories absent ({TUM_TRAJ})")
    from dy3dgs.eval.__main__ import main

    code = main([str(TUM_TRAJ / "freiburg1_xyz-groundtruth.txt"), str(TUM_TRAJ / "freiburg1_xyz-rgbdslam.txt"),
                 "--align", "se3"])
    out = capsys.readouterr().out
    assert code == 0
    assert "ATE rmse       0.013470 m" in out
    assert main([str(TUM_TRAJ / "freiburg1_xyz-groundtruth.txt"), "/nonexistent.txt"]) == 2


@pytest.mark.parametrize("align", ["sim3", "se3"])
def test_an_estimate_that_never_moved_scores_how_far_the_camera_moved(align):
    """A monocular tracker that never initialised on a nearly still camera reports one pose for every frame: no
    shape to align (Umeyama is degenerate), so it is placed at the ground truth's centroid and its error is the
    camera's spread about it - a number, not a failed evaluation."""
    gt = _random_trajectory(n=20, seed=5)
    still = Trajectory(gt.timestamps, np.repeat(np.eye(4)[None], len(gt), axis=0))
    result = ate(gt, still, align=align)
    spread = np.sqrt(((gt.positions - gt.positions.mean(axis=0)) ** 2).sum(axis=1).mean())
    assert result.rmse_m == pytest.approx(spread, rel=1e-9) and result.rmse_m > 0.1
