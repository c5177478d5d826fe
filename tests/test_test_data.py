"""The real reference files the tests read are in the repository (tests/data, with their sources and licences),
so a user's clone runs those checks instead of skipping them; what may not be copied is not there."""

from __future__ import annotations

import re
import shutil

import pytest

from dy3dgs.errors import DatasetError
from repo_testing import TEST_DATA, real_data

EXPECTED = [
    "tum_trajectories/freiburg1_xyz-groundtruth.txt", "tum_trajectories/freiburg1_xyz-rgbdslam.txt",
    "tum_trajectories/freiburg1_xyz-ORB_kf_mono.txt", "tum_trajectories/fr2_desk_groundtruth.txt",
    "tum_trajectories/fr2_desk_ORB.txt", "tum_trajectories/fr2_desk_ORB_kf_mono.txt",
    "tum_frame/1341846313.553992.png", "tum_fr3_walking/rgb.txt", "tum_fr3_walking/depth.txt",
    *(f"tum_fr3_walking/groundtruth/{name}.groundtruth.txt" for name in
      ("fr3_walk_xyz", "fr3_walk_static", "fr3_walk_halfsphere", "fr3_walk_rpy", "fr3_sitting_static")),
]


@pytest.mark.parametrize("relative", EXPECTED)
def test_the_file_is_in_the_repository(relative):
    assert (TEST_DATA / relative).is_file(), relative
    assert real_data(*relative.split("/")).is_relative_to(TEST_DATA)


def test_the_readme_names_source_and_licence_and_nothing_unlicensed_is_copied():
    readme = (TEST_DATA / "README.md").read_text()
    assert "GPL-3.0" in readme and "CC BY 4.0" in readme and "evo" in readme and "TUM RGB-D" in readme
    names = [p.relative_to(TEST_DATA).as_posix().lower() for p in TEST_DATA.rglob("*") if p.is_file()]
    assert not [n for n in names if re.search(r"sintel|spynet|\.t7$|dso|flow_pair", n)], names


def _real_walking_xyz(tmp_path, ground_truth: str):
    """The three real fr3 walking_xyz frames as a TUM folder, with one of the copied ground-truth files."""
    from dy3dgs.data.tum import TumSequence

    source = TEST_DATA / "tum_fr3_walking"
    folder = tmp_path / "rgbd_dataset_freiburg3_walking_xyz"
    folder.mkdir()
    for name in ("rgb", "depth", "rgb.txt", "depth.txt"):
        (folder / name).symlink_to(source / name)
    shutil.copy(source / "groundtruth" / f"{ground_truth}.groundtruth.txt", folder / "groundtruth.txt")
    return TumSequence(str(folder))


def test_real_frames_and_their_ground_truth_pass_the_check_before_the_run(tmp_path):
    from dy3dgs.pipeline import check_ground_truth

    sequence = _real_walking_xyz(tmp_path, "fr3_walk_xyz")
    assert len(sequence) == 2 and sequence.data_kind == "real"  # the third colour frame has no depth within 20 ms
    assert sequence.frame(0).rgb.shape == (480, 640, 3)
    check_ground_truth(sequence)


def test_another_sequences_ground_truth_is_refused_before_the_run(tmp_path):
    from dy3dgs.pipeline import check_ground_truth

    with pytest.raises(DatasetError, match="no frame could be evaluated"):
        check_ground_truth(_real_walking_xyz(tmp_path, "fr3_sitting_static"))
