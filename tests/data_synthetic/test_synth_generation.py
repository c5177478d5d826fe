"""Generation: deterministic bytes from a seed, an instant cache hit, atomic folders, clear errors, speed."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from dy3dgs.data.synthetic import PRESETS, write
from dy3dgs.data.synthetic import write_sequence
from dy3dgs.errors import ConfigError


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_same_seed_gives_identical_bytes_and_another_seed_differs(tmp_path):
    a = write_sequence(tmp_path / "a", "balloon", "tum", frames=3, seed=7, workers=1)
    b = write_sequence(tmp_path / "b", "balloon", "tum", frames=3, seed=7, workers=2)  # worker count is irrelevant
    c = write_sequence(tmp_path / "c", "balloon", "tum", frames=3, seed=8, workers=1)
    files_a, files_b, files_c = _files(a), _files(b), _files(c)
    assert len(files_a) == 3 * 3 + 3 + 2  # rgb, depth, mask per frame; 3 text files; completion and data-kind markers
    assert files_a == files_b
    def images(files):
        return {v for k, v in files.items() if k.startswith("rgb/")}

    assert images(files_a).isdisjoint(images(files_c))


def test_second_call_is_a_cache_hit(tmp_path):
    first = write_sequence(tmp_path, "static", "shibuya", frames=2, seed=0, workers=1)
    stamp = (first / "image_0" / "000000.png").stat().st_mtime_ns
    start = time.perf_counter()
    again = write_sequence(tmp_path, "static", "shibuya", frames=2, seed=0, workers=1)
    assert time.perf_counter() - start < 0.1
    assert again == first and (first / "image_0" / "000000.png").stat().st_mtime_ns == stamp
    other = write_sequence(tmp_path, "static", "shibuya", frames=2, seed=0, workers=1, noise=0.0)
    assert other != first  # other knobs, other folder
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([first.name, other.name])  # no temporaries left


def test_concurrent_writers_agree(tmp_path):
    """Two writers racing for the same sequence both return the one complete folder."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2) as pool:
        paths = list(pool.map(lambda _: write_sequence(tmp_path, "static", "tum", frames=2, seed=5, workers=1),
                              range(2)))
    assert paths[0] == paths[1] and (paths[0] / write.MARKER).exists()
    assert [p.name for p in tmp_path.iterdir()] == [paths[0].name]


def test_a_crash_leaves_no_folder_behind(tmp_path, monkeypatch):
    def explode(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(write, "_write_frames", explode)
    with pytest.raises(RuntimeError):
        write_sequence(tmp_path, "static", "tum", frames=2, seed=0, workers=1)
    assert list(tmp_path.iterdir()) == []


def test_a_folder_without_marker_is_regenerated(tmp_path):
    folder = write_sequence(tmp_path, "static", "tum", frames=2, seed=0, workers=1, name="rgbd_bonn_balloon2")
    assert folder.name == "rgbd_bonn_balloon2"
    (folder / write.MARKER).unlink()
    (folder / "rgb.txt").write_text("garbage")
    again = write_sequence(tmp_path, "static", "tum", frames=2, seed=0, workers=1, name="rgbd_bonn_balloon2")
    assert again == folder and (folder / "rgb.txt").read_text().startswith("# color images")


def test_named_stand_ins_for_real_sequences(tmp_path):
    """`name` places a stand-in where a real sequence's config expects it (here Shibuya's ENV folder)."""
    folder = write_sequence(tmp_path, "walking", "shibuya", frames=2, seed=0, workers=1,
                            name="TartanAir_shibuya/RoadCrossing03")
    assert folder == tmp_path / "TartanAir_shibuya" / "RoadCrossing03" and (folder / "gt_pose.txt").exists()
    assert [p.name for p in (tmp_path / "TartanAir_shibuya").iterdir()] == ["RoadCrossing03"]


def test_unknown_names_fail_with_one_line(tmp_path):
    with pytest.raises(ConfigError, match="presets are: walking"):
        write_sequence(tmp_path, "dancing")
    with pytest.raises(ConfigError, match="layouts are: tum, bonn, shibuya"):
        write_sequence(tmp_path, "walking", "kitti")
    with pytest.raises(ConfigError, match="unknown synthetic knob"):
        write_sequence(tmp_path, "walking", people_count=3)
    assert set(PRESETS) == {"walking", "balloon", "box", "static_camera_person", "static"}


def test_short_sequence_generates_quickly(tmp_path):
    """10 frames of the busiest preset, one process: well under a second each on a free core (lenient bound
    for a loaded shared machine; the 300-frame figure is in the report)."""
    start = time.perf_counter()
    write_sequence(tmp_path, "walking", "tum", frames=10, seed=0, workers=1)
    assert time.perf_counter() - start < 30.0
