"""TUM and Bonn readers on folders in their layout, and on the real TUM files in ../shared when present."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from reader_fixtures import HEIGHT, WIDTH, write_tum_folder

from dy3dgs import registry
from dy3dgs.data.bonn import (BONN_CAMERA, MARKER_TRANSFORM_SCALE, T_M_PUBLISHED, BonnSequence,
                              rigid_marker_transform)
from dy3dgs.data.tum import TUM_CAMERAS, TumSequence
from dy3dgs.errors import ConfigError


def test_reads_frames_depth_and_timestamps(tmp_path):
    folder = tmp_path / "rgbd_dataset_freiburg3_walking_xyz"
    written = write_tum_folder(folder, n=5)
    seq = TumSequence(str(folder))
    assert len(seq) == 5 and seq.label == folder.name and seq.has_depth
    frame = seq.frame(2)
    assert frame.index == 2 and frame.timestamp == pytest.approx(written["timestamps"][2], abs=1e-6)
    assert frame.rgb.dtype == np.uint8 and frame.rgb.shape == (HEIGHT, WIDTH, 3)
    np.testing.assert_array_equal(frame.rgb, written["rgb"][2])  # fr3: no undistortion, RGB order kept
    assert frame.depth.dtype == np.float32
    np.testing.assert_allclose(frame.depth, written["depth"][2], atol=1 / 5000)  # PNG units / 5000 = metres
    assert frame.depth[0, 0] == 0.0  # holes stay unknown
    # fr3 intrinsics scaled from the 640x480 calibration to the stored 64x48
    K = seq.intrinsics
    assert (K.width, K.height) == (WIDTH, HEIGHT) and not K.has_distortion
    assert K.fx == pytest.approx(535.4 * WIDTH / 640)


def test_build_from_registry_and_selection(tmp_path):
    folder = tmp_path / "rgbd_dataset_freiburg3_sitting_xyz"
    write_tum_folder(folder, n=8)
    seq = registry.build("dataset", {"name": "tum", "path": str(folder), "stride": 2, "first": 1, "last": 7,
                                     "resize": [32, 24], "label": "x"})
    frames = list(seq)
    assert [f.index for f in frames] == [0, 1, 2] and seq.raw_indices() == range(1, 7, 2)
    assert frames[0].rgb.shape == (24, 32, 3) and frames[0].depth.shape == (24, 32)
    assert seq.intrinsics.width == 32 and seq.label == "x"


def test_ground_truth_kept_at_its_own_rate(tmp_path):
    folder = tmp_path / "rgbd_dataset_freiburg3_walking_static"
    written = write_tum_folder(folder, n=4, gt_rate_hz=100.0)
    gt = TumSequence(str(folder)).ground_truth()
    assert len(gt.trajectory) == len(written["gt_timestamps"]) > 4
    np.testing.assert_allclose(gt.trajectory.timestamps, written["gt_timestamps"], atol=1e-6)
    np.testing.assert_allclose(gt.trajectory.poses, written["gt_poses"], atol=1e-8)
    assert gt.mask_for is None


def test_missing_groundtruth_is_not_an_error(tmp_path):
    folder = tmp_path / "rgbd_dataset_freiburg3_walking_rpy"
    write_tum_folder(folder, n=3, gt=False)
    seq = TumSequence(str(folder))
    assert seq.ground_truth().trajectory is None and "no ground truth" in seq.ground_truth().note
    assert len(list(seq)) == 3


def test_association_pairs_within_tolerance_and_drops_the_rest(tmp_path):
    folder = tmp_path / "rgbd_dataset_freiburg3_walking_xyz"
    write_tum_folder(folder, n=4)
    # a colour frame 0.5 s after the last depth map has no partner: dropped, as associate.py does
    (folder / "rgb.txt").write_text((folder / "rgb.txt").read_text() + "1305031104.000000 rgb/late.png\n")
    cv2.imwrite(str(folder / "rgb" / "late.png"), np.zeros((HEIGHT, WIDTH, 3), np.uint8))
    seq = TumSequence(str(folder))
    assert len(seq) == 4 and seq.unmatched_rgb == 1


def test_camera_from_folder_name_and_override(tmp_path):
    for cam in ("freiburg1", "freiburg2", "freiburg3"):
        folder = tmp_path / f"rgbd_dataset_{cam}_xyz"
        write_tum_folder(folder, n=2)
        seq = TumSequence(str(folder), undistort=False)
        assert seq.camera == cam
        assert seq.intrinsics.distortion == TUM_CAMERAS[cam].distortion
    odd = tmp_path / "my_recording"
    write_tum_folder(odd, n=2)
    with pytest.raises(ConfigError, match="seq.camera"):
        TumSequence(str(odd))
    assert TumSequence(str(odd), camera="freiburg2").camera == "freiburg2"
    # an override is in pixels of the stored images, unless it names the resolution it was made for
    seq = TumSequence(str(odd), intrinsics={"fx": 60.0, "fy": 61.0, "cx": 32.0, "cy": 24.0})
    K = seq.intrinsics
    assert (K.fx, K.fy, K.cx, K.cy, K.width, K.height) == (60.0, 61.0, 32.0, 24.0, WIDTH, HEIGHT)
    scaled = TumSequence(str(odd), intrinsics={"fx": 600.0, "fy": 610.0, "cx": 319.5, "cy": 239.5, "width": 640,
                                               "height": 480}).intrinsics
    assert scaled.fx == pytest.approx(60.0) and scaled.cx == pytest.approx(31.5)
    distorted = TumSequence(str(odd), camera="freiburg3", intrinsics={"distortion": [0.1, 0.0, 0.0, 0.0]},
                            undistort=False).intrinsics
    assert distorted.distortion == (0.1, 0.0, 0.0, 0.0) and distorted.fx == pytest.approx(535.4 * WIDTH / 640)
    with pytest.raises(ConfigError, match="unknown keys"):
        TumSequence(str(odd), intrinsics={"f": 1.0})


def test_fr1_frames_are_undistorted_with_the_published_coefficients(tmp_path):
    folder = tmp_path / "rgbd_dataset_freiburg1_xyz"
    written = write_tum_folder(folder, n=2)
    seq = TumSequence(str(folder))
    frame = seq.frame(1)
    cam = TUM_CAMERAS["freiburg1"].resized(WIDTH, HEIGHT)
    maps = cv2.initUndistortRectifyMap(cam.K, np.array(cam.distortion), None, cam.K, (WIDTH, HEIGHT),
                                       cv2.CV_32FC1)
    np.testing.assert_array_equal(frame.rgb, cv2.remap(written["rgb"][1], *maps, interpolation=cv2.INTER_LINEAR))
    # cv2.undistort is the same mapping in fixed point: equal up to interpolation rounding
    reference = cv2.undistort(written["rgb"][1], cam.K, np.array(cam.distortion)).astype(int)
    assert np.abs(frame.rgb.astype(int) - reference).mean() < 1.0
    raw_depth = np.round(written["depth"][1] * 5000).astype(np.uint16).astype(np.float32) / 5000
    expected_depth = cv2.remap(raw_depth, *maps, interpolation=cv2.INTER_NEAREST)
    np.testing.assert_array_equal(frame.depth, expected_depth)
    # nearest neighbour: every undistorted depth is one of the raw depths (or 0), never a blend
    assert set(np.unique(frame.depth)) <= set(np.unique(raw_depth)) | {0.0}
    assert not np.array_equal(frame.rgb, written["rgb"][1])
    assert not seq.intrinsics.has_distortion


def test_ground_truth_masks_follow_selection_and_resize(tmp_path):
    folder = tmp_path / "rgbd_dataset_freiburg3_walking_xyz"
    write_tum_folder(folder, n=6, masks=True)
    seq = TumSequence(str(folder), stride=2, resize=[32, 24])
    mask_for = seq.ground_truth().mask_for
    mask = mask_for(1)  # selected frame 1 = stored frame 2
    assert mask.dtype == bool and mask.shape == (24, 32)
    full = TumSequence(str(folder)).ground_truth().mask_for(2)
    np.testing.assert_array_equal(mask, cv2.resize(full.astype(np.uint8), (32, 24),
                                                   interpolation=cv2.INTER_NEAREST) > 0)
    assert full[10 + 2, 25] and not full[0, 0]


def test_bonn_camera_and_ground_truth_frames(tmp_path):
    folder = tmp_path / "rgbd_bonn_balloon2"
    written = write_tum_folder(folder, n=3)
    seq = registry.build("dataset", {"name": "bonn", "path": str(folder)})
    assert isinstance(seq, BonnSequence) and seq.camera == "bonn"
    assert seq.intrinsics.fx == pytest.approx(BONN_CAMERA.fx * WIDTH / 640) and not seq.intrinsics.has_distortion
    cam = BONN_CAMERA.resized(WIDTH, HEIGHT)
    reference = cv2.undistort(written["rgb"][0], cam.K, np.array(cam.distortion)).astype(int)
    assert np.abs(seq.frame(0).rgb.astype(int) - reference).mean() < 1.0
    assert np.abs(seq.frame(0).rgb.astype(int) - written["rgb"][0]).mean() > 2.0  # it did undistort
    as_is = seq.ground_truth()
    np.testing.assert_allclose(as_is.trajectory.poses, written["gt_poses"], atol=1e-8)
    assert "untransformed" in as_is.note
    cloud = BonnSequence(str(folder), gt_frame="point_cloud").ground_truth()
    R = cloud.trajectory.poses[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    # the fixed transforms change the body frame: relative motion between two poses is conjugated, not kept
    assert not np.allclose(cloud.trajectory.poses, as_is.trajectory.poses)
    with pytest.raises(ConfigError, match="gt_frame"):
        BonnSequence(str(folder), gt_frame="marker")
    with pytest.raises(ConfigError, match="no option 'camera'"):
        registry.build("dataset", {"name": "bonn", "path": str(folder), "camera": "freiburg1"})


def test_bonn_marker_transform_is_projected_to_a_rotation():
    T = rigid_marker_transform()
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    np.testing.assert_array_equal(T[:3, 3], T_M_PUBLISHED[:3, 3])
    # the published block is a rotation times a uniform scale: projecting removes exactly that scale
    np.testing.assert_allclose(T[:3, :3] * MARKER_TRANSFORM_SCALE, T_M_PUBLISHED[:3, :3], atol=2e-4)
    assert MARKER_TRANSFORM_SCALE == pytest.approx(1.0593, abs=1e-4)


# --- the real TUM files in tests/data (else ../shared) ----------------------------------------------------------
def _real(*parts: str) -> Path:
    from repo_testing import real_data

    return real_data(*parts)


@pytest.mark.parametrize("name,rows,dropped", [("freiburg1_xyz-groundtruth.txt", 3000, 0),
                                               ("fr2_desk_groundtruth.txt", 20957, 1)])
def test_real_tum_groundtruth(tmp_path, name, rows, dropped):
    source = _real("tum_trajectories", name)
    camera = "freiburg1" if "freiburg1" in name else "freiburg2"
    folder = tmp_path / f"rgbd_dataset_{camera}_real"
    write_tum_folder(folder, n=2, gt=False)
    (folder / "groundtruth.txt").symlink_to(source)
    gt = TumSequence(str(folder)).ground_truth()
    assert len(gt.trajectory) == rows - dropped
    assert np.all(np.diff(gt.trajectory.timestamps) > 0)
    first = np.loadtxt(source, comments="#")[0]
    np.testing.assert_allclose(gt.trajectory.positions[0], first[1:4])
    if dropped:  # fr2/desk repeats one 4-decimal timestamp: the first row is kept, and the note says so
        assert "dropped" in gt.note


def test_real_tum_png_frame(tmp_path):
    source = _real("tum_frame", "1341846313.553992.png")
    folder = tmp_path / "rgbd_dataset_freiburg3_walking_xyz"
    (folder / "rgb").mkdir(parents=True)
    (folder / "rgb" / source.name).symlink_to(source)
    (folder / "rgb.txt").write_text(f"# color images\n1341846313.553992 rgb/{source.name}\n")
    seq = TumSequence(str(folder))
    frame = seq.frame(0)
    assert frame.rgb.shape == (480, 640, 3) and frame.depth is None and not seq.has_depth
    bgr = cv2.imread(str(source))
    np.testing.assert_array_equal(frame.rgb, bgr[:, :, ::-1])
    assert seq.intrinsics.fx == 535.4 and seq.intrinsics.cy == 247.6


def test_real_handheld_groundtruth_as_bonn(tmp_path):
    """The shared 12 s handheld trajectory (most likely a Bonn recording) read through the Bonn reader."""
    source = _real("handheld_trajectory", "groundtruth.txt")
    folder = tmp_path / "rgbd_bonn_unknown"
    write_tum_folder(folder, n=2, gt=False)
    (folder / "groundtruth.txt").symlink_to(source)
    as_is = BonnSequence(str(folder)).ground_truth().trajectory
    rows = np.loadtxt(source, comments="#")
    assert len(as_is) == len(rows) == 360
    np.testing.assert_allclose(as_is.positions, rows[:, 1:4])
    cloud = BonnSequence(str(folder), gt_frame="point_cloud").ground_truth().trajectory
    # a fixed change of world and body frames keeps the path length up to the marker lever arm's swing
    length = lambda t: np.linalg.norm(np.diff(t.positions, axis=0), axis=1).sum()  # noqa: E731
    assert length(cloud) == pytest.approx(length(as_is), rel=0.1)
