"""DSO's input folder (calib.txt, times.txt, images/) and the reading of its result file, without the program."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from peer_testing import FRAMES, box_sequence

from dy3dgs.errors import ConfigError
from dy3dgs.peers import PeerError
from dy3dgs.peers.dso import calib_text, map_timestamps, times_text, tracked_trajectory, write_input
from dy3dgs.types import Intrinsics


@pytest.fixture(scope="module")
def box_tum():
    """The generated box sequence the peer tests share (TUM layout, fr3 camera, 640x480 PNGs), its folder."""
    return box_sequence().root


def tum_reader(path, **options):
    from dy3dgs.data.tum import TumSequence

    return TumSequence(str(path), **options)


# --- calib.txt / times.txt -----------------------------------------------------------------------------------
def test_calib_is_dsos_pinhole_format_in_absolute_pixels():
    text = calib_text(Intrinsics(535.4, 539.2, 320.1, 247.6, 640, 480))
    lines = text.splitlines()
    assert lines[0].split() == ["Pinhole", "535.4", "539.2", "320.1", "247.6", "0"]
    assert lines[1:] == ["640 480", "none", "640 480"]


def test_calib_refuses_distorted_frames_and_a_relative_looking_principal_point():
    with pytest.raises(ConfigError, match="seq.undistort=true"):
        calib_text(Intrinsics(517.3, 516.5, 318.6, 255.3, 640, 480, (0.26, -0.95, 0.0, 0.0, 1.16)))
    with pytest.raises(ConfigError, match="relative"):
        calib_text(Intrinsics(500.0, 500.0, 0.5, 0.5, 640, 480))


def test_times_keep_full_precision_and_the_index():
    stamps = np.array([1305031102.175304, 1305031102.211214])
    lines = times_text(stamps).splitlines()
    assert [line.split()[0] for line in lines] == ["0", "1"]
    assert [float(line.split()[1]) for line in lines] == list(stamps)


# --- images/ -------------------------------------------------------------------------------------------------
def test_stored_pngs_are_linked_with_times_beside_the_folder(box_tum, tmp_path):
    sequence = tum_reader(box_tum)
    data = write_input(sequence, tmp_path)
    names = sorted(p.name for p in data.images.iterdir())
    assert names == [f"{i:06d}.png" for i in range(len(sequence))]
    assert data.linked == len(sequence)
    first = data.images / "000000.png"
    assert first.is_symlink() and first.resolve() == (box_tum / sequence._rgb_paths[0]).resolve()
    assert (tmp_path / "times.txt").is_file() and data.calib == tmp_path / "calib.txt"
    times = np.array([float(line.split()[1]) for line in (tmp_path / "times.txt").read_text().splitlines()])
    np.testing.assert_array_equal(times, [sequence.frame(i).timestamp for i in range(len(sequence))])
    assert calib_text(sequence.intrinsics) == data.calib.read_text()


def test_resized_frames_are_written_as_the_reader_yields_them(box_tum, tmp_path):
    sequence = tum_reader(box_tum, resize=[320, 240], stride=2)
    data = write_input(sequence, tmp_path)
    assert data.linked == 0
    written = sorted(data.images.iterdir())
    assert len(written) == len(sequence) == FRAMES // 2 and not any(p.is_symlink() for p in written)
    for index in (0, 5):
        stored = cv2.cvtColor(cv2.imread(str(written[index])), cv2.COLOR_BGR2RGB)
        np.testing.assert_array_equal(stored, sequence.frame(index).rgb)
    assert data.calib.read_text().splitlines()[1] == "320 240"


def test_undistorted_frames_are_written_not_linked(box_tum, tmp_path):
    """With lens distortion (fr1's coefficients) the reader undistorts: DSO must get those pixels, and a
    distortion-free calibration."""
    sequence = tum_reader(box_tum, intrinsics={"distortion": [0.2624, -0.9531, -0.0054, 0.0026, 1.1633]})
    data = write_input(sequence, tmp_path)
    assert data.linked == 0
    stored = cv2.cvtColor(cv2.imread(str(data.images / "000003.png")), cv2.COLOR_BGR2RGB)
    np.testing.assert_array_equal(stored, sequence.frame(3).rgb)
    assert data.calib.read_text().split()[5] == "0"


def test_a_stored_file_that_decodes_differently_is_not_linked(box_tum, tmp_path):
    """A reader may claim a file whose pixels are not the frame's (here: 16-bit PNG, converted on reading)."""
    import shutil

    copy = tmp_path / "rgbd_dataset_freiburg3_copy"
    shutil.copytree(box_tum, copy)
    first = copy / tum_reader(copy)._rgb_paths[0]
    cv2.imwrite(str(first), cv2.imread(str(first)).astype(np.uint16) * 257)
    data = write_input(tum_reader(copy), tmp_path / "dso")
    assert not (data.images / "000000.png").is_symlink() and (data.images / "000001.png").is_symlink()
    assert data.linked == len(tum_reader(copy)) - 1


def test_unreadable_frames_stop_or_are_skipped(box_tum, tmp_path):
    import shutil

    from dy3dgs.errors import DatasetError

    copy = tmp_path / "rgbd_dataset_freiburg3_copy"
    shutil.copytree(box_tum, copy)
    (copy / tum_reader(copy)._rgb_paths[4]).write_bytes(b"not a png")
    with pytest.raises(DatasetError, match="not a PNG"):
        write_input(tum_reader(copy), tmp_path / "stop")
    data = write_input(tum_reader(copy, on_bad_frame="skip"), tmp_path / "skip", skip_bad=True)
    assert data.skipped == 1 and len(data.timestamps) == FRAMES - 1
    assert len(list(data.images.iterdir())) == FRAMES - 1


# --- result_all.txt ------------------------------------------------------------------------------------------
FRAME_TIMES = 1305031102.175304 + np.arange(20) / 30.0


def printed_15(values):
    """Timestamps as DSO prints them: std::setprecision(15), i.e. %.15g."""
    return np.array([float(f"{v:.15g}") for v in values])


def test_fifteen_digit_timestamps_map_back_to_their_frames():
    printed = printed_15(FRAME_TIMES[[3, 4, 7, 19]])
    assert not np.array_equal(printed, FRAME_TIMES[[3, 4, 7, 19]])  # the digits really are lost
    np.testing.assert_array_equal(map_timestamps(printed, FRAME_TIMES, 1e-3, "r.txt"), [3, 4, 7, 19])


def test_an_unmatched_timestamp_is_an_error_naming_the_file():
    printed = np.array([FRAME_TIMES[2], FRAME_TIMES[5] + 0.01])
    with pytest.raises(PeerError, match=r"result_all\.txt: line 2 .*timestamp_tolerance_s"):
        map_timestamps(printed, FRAME_TIMES, 1e-3, "/x/result_all.txt")
    with pytest.raises(PeerError, match="line 1"):
        map_timestamps(np.array([FRAME_TIMES[0] - 1.0]), FRAME_TIMES, 1e-3, "f")


def test_two_lines_on_one_frame_are_an_error():
    printed = np.array([FRAME_TIMES[5], FRAME_TIMES[5] + 1e-4])
    with pytest.raises(PeerError, match="several lines map to frame 5"):
        map_timestamps(printed, FRAME_TIMES, 1e-3, "f")


def test_tracked_trajectory_is_at_our_timestamps_in_time_order_without_non_finite_poses(tmp_path):
    result = tmp_path / "result_all.txt"
    rows = [(FRAME_TIMES[9], 0.9), (FRAME_TIMES[6], 0.6), (FRAME_TIMES[7], float("nan")), (FRAME_TIMES[8], 0.8)]
    result.write_text("".join(f"{t:.15g} {x} 0 0 0 0 0 1\n" for t, x in rows))
    traj = tracked_trajectory(result, FRAME_TIMES, 1e-3)
    np.testing.assert_array_equal(traj.timestamps, FRAME_TIMES[[6, 8, 9]])
    np.testing.assert_allclose(traj.positions[:, 0], [0.6, 0.8, 0.9])


def test_a_malformed_result_file_is_a_peer_error_naming_it(tmp_path):
    result = tmp_path / "result_all.txt"
    result.write_text("1305031102.1 0 0 0 0 0 1\n")
    with pytest.raises(PeerError, match="result_all.txt:1"):
        tracked_trajectory(result, FRAME_TIMES, 1e-3)
