"""Every reader says whether its frames are a real recording or our generator's, from the marker file the
generator writes (dy3dgs/data/marker.py), never from the folder's name."""

from __future__ import annotations

import json

import pytest
from reader_fixtures import write_tum_folder

from dy3dgs.data.bonn import BonnSequence
from dy3dgs.data.marker import SYNTHETIC_MARKER
from dy3dgs.data.shibuya import ShibuyaSequence
from dy3dgs.data.synthetic import write_sequence
from dy3dgs.data.tum import TumSequence
from dy3dgs.registry import build


@pytest.mark.parametrize("layout, name, reader", [
    ("bonn", "rgbd_bonn_balloon2", BonnSequence),
    ("tum", "rgbd_dataset_freiburg3_walking_xyz", TumSequence),
    ("shibuya", "TartanAir_shibuya/RoadCrossing03", ShibuyaSequence),
])
def test_a_stand_in_under_a_real_name_reads_as_synthetic(tmp_path, layout, name, reader):
    folder = write_sequence(tmp_path, "static", layout, frames=2, seed=4, workers=1, name=name)
    marker = json.loads((folder / SYNTHETIC_MARKER).read_text())
    assert marker["generator"] == "dy3dgs.data.synthetic"
    assert (marker["preset"], marker["layout"], marker["frames"], marker["seed"]) == ("static", layout, 2, 4)
    assert reader(str(folder)).data_kind == "synthetic"


def test_a_recording_under_a_synthetic_looking_name_reads_as_real(tmp_path):
    folder = tmp_path / "rgbd_dataset_freiburg3_synth_walking_0123456789"
    write_tum_folder(folder, n=3)
    assert TumSequence(str(folder)).data_kind == "real"


def test_the_synthetic_dataset_is_synthetic(tmp_path):
    sequence = build("dataset", {"name": "synthetic", "preset": "static", "frames": 2, "cache_dir": str(tmp_path)})
    assert sequence.data_kind == "synthetic"


def test_a_cached_folder_from_before_the_marker_gets_it(tmp_path):
    folder = write_sequence(tmp_path, "static", "tum", frames=2, seed=0, workers=1)
    (folder / SYNTHETIC_MARKER).unlink()
    assert TumSequence(str(folder)).data_kind == "synthetic"  # the older completion marker still says so
    assert write_sequence(tmp_path, "static", "tum", frames=2, seed=0, workers=1) == folder
    assert (folder / SYNTHETIC_MARKER).is_file()
