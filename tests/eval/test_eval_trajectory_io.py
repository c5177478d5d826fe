"""TUM trajectory files: exact round trip, qw >= 0, comments, clear errors, atomic write."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dy3dgs.errors import DatasetError
from dy3dgs.eval.trajectory_io import read_tum_trajectory, write_tum_trajectory
from dy3dgs.report import records
from dy3dgs.geometry import pose_from_tq, se3_exp
from dy3dgs.types import Trajectory


def _trajectory(n=25, seed=0):
    rng = np.random.default_rng(seed)
    poses = np.stack([se3_exp(rng.normal(0, 1.0, 6)) for _ in range(n)])
    return Trajectory(1305031102.175304 + np.arange(n) / 30.0, poses)


def test_round_trip_keeps_full_precision_and_positive_qw(tmp_path):
    traj = _trajectory()
    path = write_tum_trajectory(tmp_path / "sub" / "trajectory.txt", traj)
    back = read_tum_trajectory(path)
    np.testing.assert_array_equal(back.timestamps, traj.timestamps)
    np.testing.assert_allclose(back.poses, traj.poses, atol=1e-14)
    qw = np.array([float(line.split()[7]) for line in path.read_text().splitlines()])
    assert np.all(qw >= 0)


def test_reads_comments_commas_and_normalises_quaternions(tmp_path):
    path = tmp_path / "t.txt"
    path.write_text("# ground truth\n# timestamp tx ty tz qx qy qz qw\n\n1.0,1,2,3,0,0,0,2\n2.5 0 0 0 0 0 1 1\n")
    traj = read_tum_trajectory(path)
    assert len(traj) == 2
    np.testing.assert_allclose(traj.poses[0], pose_from_tq(np.array([1.0, 2, 3]), np.array([0, 0, 0, 1.0])))
    np.testing.assert_allclose(np.linalg.det(traj.poses[1, :3, :3]), 1.0)


def test_bad_line_names_file_and_line(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("1 2 3\n")
    with pytest.raises(DatasetError, match=r"bad.txt:1: expected 8 fields"):
        read_tum_trajectory(path)
    with pytest.raises(DatasetError, match="does not exist"):
        read_tum_trajectory(tmp_path / "missing.txt")


def test_interrupted_write_leaves_previous_file_and_no_temp(tmp_path, monkeypatch):
    path = write_tum_trajectory(tmp_path / "trajectory.txt", _trajectory(n=3))
    before = path.read_text()

    def crash(src, dst):  # the process dies after the temp file is written, before the rename
        raise KeyboardInterrupt

    monkeypatch.setattr(records.os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        write_tum_trajectory(path, _trajectory(n=10))
    assert path.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trajectory.txt"]


def test_reads_real_tum_ground_truth():
    from repo_testing import real_data

    path = real_data("tum_trajectories", "freiburg1_xyz-groundtruth.txt")
    traj = read_tum_trajectory(path)
    assert len(traj) == sum(1 for line in path.read_text().splitlines() if line and not line.startswith("#"))
    assert traj.timestamps[0] == pytest.approx(1305031098.6659)
    np.testing.assert_allclose(traj.positions[0], [1.3563, 0.6305, 1.6380])


def test_evo_reads_what_we_write(tmp_path):
    from evo.tools import file_interface

    traj = _trajectory(n=12, seed=3)
    path = write_tum_trajectory(tmp_path / "trajectory.txt", traj)
    theirs = file_interface.read_tum_trajectory_file(str(path))
    np.testing.assert_array_equal(theirs.timestamps, traj.timestamps)
    np.testing.assert_allclose(np.stack(theirs.poses_se3), traj.poses, atol=1e-12)
