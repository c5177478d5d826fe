"""A run on plain footage (no depth, no ground truth) reports what needs none: frames tracked, lost,
re-initialisations and the plane drift of its trajectory; a run with ground truth leaves the plane drift out."""

from __future__ import annotations

from pathlib import Path

import pytest

from repo_testing import compose_config

FRAMES = 16
FR3 = "{fx: 535.4, fy: 539.2, cx: 320.1, cy: 247.6}"


@pytest.fixture(scope="module")
def clip(tmp_path_factory) -> Path:
    """A short synthetic sequence in the TUM layout; its rgb.txt and rgb/ are what an image folder needs."""
    from dy3dgs.data.synthetic import write_sequence

    return write_sequence(tmp_path_factory.mktemp("footage"), preset="walking", layout="tum", frames=FRAMES,
                          seed=2, name="rgbd_dataset_freiburg3_footage")


def _run(tmp: Path, *overrides: str) -> dict:
    from dy3dgs.pipeline import run

    cfg = compose_config([*overrides, "mapping.enabled=false", "save_figures=false"], tmp)
    return run(cfg, tmp / "run")


def test_footage_run_reports_tracking_and_plane_drift(tmp_path, clip):
    from dy3dgs.eval.drift import trajectory_plane_drift
    from dy3dgs.eval.trajectory_io import read_tum_trajectory

    metrics = _run(tmp_path, "seq=images", f"seq.path={clip}", f"seq.intrinsics={FR3}")
    assert metrics["status"] == "ok" and metrics["frames"] == FRAMES
    assert metrics["ate_rmse_m"] is None and "no ground truth" in metrics["ground_truth_note"]
    assert metrics["frames_tracked"] == FRAMES - metrics["lost_frames"]
    assert isinstance(metrics["reinitialisations"], int) and metrics["reinitialisations"] >= 0
    written = read_tum_trajectory(tmp_path / "run" / "trajectory.txt")
    assert metrics["plane_drift"] == pytest.approx(trajectory_plane_drift(written.poses), rel=1e-4)


def test_run_with_ground_truth_has_no_plane_drift(tmp_path, clip):
    metrics = _run(tmp_path, "seq=tum", f"seq.path={clip}")
    assert metrics["ate_rmse_m"] is not None and "plane_drift" not in metrics
    assert metrics["frames_tracked"] == FRAMES - metrics["lost_frames"]
