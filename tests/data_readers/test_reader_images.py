"""Plain footage: an image folder (JPEG/PNG, optional rgb.txt) and a video file, with intrinsics from the config;
the M3DGR clip read in place through its conf/seq preset."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from omegaconf import OmegaConf
from reader_fixtures import colour_image
from test_bad_input import one_line

from dy3dgs import registry
from dy3dgs.data.images import ImageFolderSequence, VideoSequence, natural_key
from dy3dgs.errors import ConfigError, DatasetError

REPO = Path(__file__).resolve().parents[2]
M3DGR = REPO.parent / "shared" / "data" / "real" / "m3dgr_dynamic01"
CAMERA = {"fx": 50.0, "fy": 52.0, "cx": 31.5, "cy": 23.5}


def smooth_image(k: int) -> np.ndarray:
    """HxWx3 uint8 RGB: smooth ramps that lossy codecs keep within a few levels; frame k's red level is 20 k."""
    v, u = np.mgrid[0:48, 0:64]
    return np.stack([np.full(u.shape, 20 * k), 60 + 2 * u, 40 + 3 * v], axis=-1).astype(np.uint8)


def _write_frames(folder: Path, names: list[str]) -> list[np.ndarray]:
    folder.mkdir(parents=True, exist_ok=True)
    frames = []
    for k, name in enumerate(names):
        rgb = colour_image(k) if name.endswith(".png") else smooth_image(k)
        params = [cv2.IMWRITE_JPEG_QUALITY, 100] if name.endswith(".jpg") else []
        assert cv2.imwrite(str(folder / name), rgb[..., ::-1], params)
        frames.append(rgb)
    return frames


def test_frames_in_natural_name_order_timed_by_fps(tmp_path):
    names = ["frame10.png", "frame2.png", "frame1.png", "notes.txt"]
    (tmp_path / "clip").mkdir()
    (tmp_path / "clip" / "notes.txt").write_text("not a frame")
    frames = _write_frames(tmp_path / "clip", names[:3])
    seq = ImageFolderSequence(str(tmp_path / "clip"), intrinsics=CAMERA, fps=10.0)
    assert len(seq) == 3 and seq.label == "clip" and not seq.has_depth
    order = [2, 1, 0]  # frame1, frame2, frame10
    for i, k in enumerate(order):
        frame = seq.frame(i)
        assert frame.depth is None and frame.timestamp == pytest.approx(i / 10.0)
        np.testing.assert_array_equal(frame.rgb, frames[k])  # PNG: exact, and RGB (not BGR)
    K = seq.intrinsics
    assert (K.fx, K.fy, K.cx, K.cy, K.width, K.height) == (50.0, 52.0, 31.5, 23.5, 64, 48)
    gt = seq.ground_truth()
    assert gt.trajectory is None and gt.mask_for is None and "no ground truth" in gt.note
    assert sorted(["b10", "b9", "a2"], key=natural_key) == ["a2", "b9", "b10"]
    assert [seq._raw_timestamp(r) for r in range(3)] == pytest.approx([0.0, 0.1, 0.2])
    assert seq.image_file(2) == tmp_path / "clip" / "frame10.png"  # a peer may read the file in place
    resized = ImageFolderSequence(str(tmp_path / "clip"), intrinsics=CAMERA, resize=[32, 24])
    assert resized.image_file(0) is None  # its frames are not the files' pixels


def test_jpeg_in_rgb_subfolder_with_rgb_txt_timestamps_and_selection(tmp_path):
    frames = _write_frames(tmp_path / "rgb", [f"{k:04d}.jpg" for k in range(6)])
    (tmp_path / "rgb.txt").write_text("# colour\n# timestamp filename\n"
                                      + "".join(f"{100 + 0.05 * k:.6f} rgb/{k:04d}.jpg\n" for k in range(6)))
    seq = ImageFolderSequence(str(tmp_path), intrinsics=CAMERA, stride=2, first=1, resize=[32, 24])
    assert len(seq) == 3
    frame = seq.frame(1)  # raw frame 3
    assert frame.timestamp == pytest.approx(100.15) and frame.rgb.shape == (24, 32, 3)
    assert seq.intrinsics.fx == pytest.approx(25.0)
    full = ImageFolderSequence(str(tmp_path), intrinsics=CAMERA).frame(3).rgb
    assert np.abs(full.astype(int) - frames[3].astype(int)).max() <= 6  # JPEG, and RGB (not BGR)


def test_rgb_subfolder_is_found_without_rgb_txt(tmp_path):
    _write_frames(tmp_path / "rgb", ["a.png", "b.png"])
    assert len(ImageFolderSequence(str(tmp_path), intrinsics=CAMERA)) == 2


def test_distortion_is_undone(tmp_path):
    frames = _write_frames(tmp_path / "clip", ["0.png"])
    seq = ImageFolderSequence(str(tmp_path / "clip"), intrinsics=dict(CAMERA, distortion=[0.3, 0, 0, 0, 0]))
    undistorted = seq.frame(0).rgb
    assert seq.intrinsics.has_distortion is False
    K = np.array([[50.0, 0, 31.5], [0, 52.0, 23.5], [0, 0, 1]])
    expected = cv2.undistort(frames[0], K, np.array([0.3, 0, 0, 0, 0]))
    assert np.abs(undistorted.astype(int) - expected.astype(int)).mean() < 2
    assert np.abs(undistorted.astype(int) - frames[0].astype(int)).mean() > 20


def test_bad_footage_gets_one_line(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError) as err:
        ImageFolderSequence(str(tmp_path / "empty"), intrinsics=CAMERA)
    assert "holds no PNG/JPG/JPEG images" in one_line(err)
    with pytest.raises(DatasetError) as err:
        ImageFolderSequence(str(tmp_path / "absent"), intrinsics=CAMERA)
    assert "no such folder" in one_line(err)
    _write_frames(tmp_path / "clip", ["0.png", "1.jpg", "2.jpg"])
    with pytest.raises(ConfigError) as err:
        ImageFolderSequence(str(tmp_path / "clip"))
    assert "seq.intrinsics=" in one_line(err) and "64x48" in str(err.value)
    with pytest.raises(ConfigError) as err:
        ImageFolderSequence(str(tmp_path / "clip"), intrinsics={"fx": 50.0})
    assert "needs ['cx', 'cy', 'fy']" in one_line(err)
    with pytest.raises(ConfigError) as err:
        ImageFolderSequence(str(tmp_path / "clip"), intrinsics=CAMERA, fps=0)
    assert "seq.fps=0" in one_line(err)
    data = (tmp_path / "clip" / "1.jpg").read_bytes()
    (tmp_path / "clip" / "1.jpg").write_bytes(data[: len(data) // 2])
    (tmp_path / "clip" / "2.jpg").write_bytes(b"not an image at all")
    seq = ImageFolderSequence(str(tmp_path / "clip"), intrinsics=CAMERA)
    with pytest.raises(DatasetError) as err:
        seq.frame(1)
    assert "1.jpg: colour image is truncated" in one_line(err)
    with pytest.raises(DatasetError) as err:
        seq.frame(2)
    assert "2.jpg: colour image is not a JPEG" in one_line(err)
    skipping = ImageFolderSequence(str(tmp_path / "clip"), intrinsics=CAMERA, on_bad_frame="skip")
    assert [f.index for f in skipping] == [0] and skipping.skipped_frames == 2


def test_frames_of_another_size_are_refused(tmp_path):
    _write_frames(tmp_path / "clip", ["0.png"])
    assert cv2.imwrite(str(tmp_path / "clip" / "1.png"), np.zeros((10, 12, 3), np.uint8))
    seq = ImageFolderSequence(str(tmp_path / "clip"), intrinsics=CAMERA)
    with pytest.raises(DatasetError) as err:
        seq.frame(1)
    assert "frame is 12x10, the first is 64x48" in one_line(err)


def test_video_frames_in_order_and_after_a_backward_seek(tmp_path):
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 15.0, (64, 48))
    assert writer.isOpened()
    frames = [smooth_image(k) for k in range(5)]
    for rgb in frames:
        writer.write(np.ascontiguousarray(rgb[..., ::-1]))
    writer.release()
    seq = VideoSequence(str(path), intrinsics=CAMERA)
    assert len(seq) == 5 and seq.label == "clip" and seq.fps == pytest.approx(15.0)
    reds = [seq.frame(i).rgb[..., 0].mean() for i in (0, 1, 4, 2)]  # 4 then 2: a backward seek
    assert reds == pytest.approx([20 * k for k in (0, 1, 4, 2)], abs=4)
    assert seq.frame(3).timestamp == pytest.approx(3 / 15.0)
    with pytest.raises(ConfigError) as err:
        VideoSequence(str(path))
    assert "seq.intrinsics=" in one_line(err)
    with pytest.raises(DatasetError) as err:
        VideoSequence(str(tmp_path / "none.mp4"), intrinsics=CAMERA)
    assert "no such video file" in one_line(err)


def _seq_config(name: str, **values) -> dict:
    root = OmegaConf.create({"data_root": "data", "bad_frames": "stop",
                             "seq": OmegaConf.load(REPO / "conf" / "seq" / f"{name}.yaml")})
    root.seq.update(values)
    return OmegaConf.to_container(root, resolve=True)["seq"]


@pytest.mark.parametrize("name", ["images", "video"])
def test_generic_entries_need_a_path_and_intrinsics(tmp_path, name):
    conf = OmegaConf.load(REPO / "conf" / "seq" / f"{name}.yaml")
    assert OmegaConf.is_missing(conf, "path") and conf.intrinsics is None
    assert conf.name == name and name in registry.available("dataset")
    if name == "images":
        _write_frames(tmp_path / "mine", ["0.png"])
        with pytest.raises(ConfigError) as err:  # the reader's own line, with an example, not a type error
            registry.build("dataset", _seq_config("images", path=str(tmp_path / "mine")))
        assert "give the camera's intrinsics, e.g. seq.intrinsics=" in one_line(err)


def test_images_entry_builds_on_a_folder(tmp_path):
    _write_frames(tmp_path / "mine", ["0.png", "1.png"])
    seq = registry.build("dataset", _seq_config("images", path=str(tmp_path / "mine"), intrinsics=CAMERA))
    assert isinstance(seq, ImageFolderSequence) and len(seq) == 2 and seq.frame(1).timestamp == pytest.approx(1 / 30)


@pytest.mark.skipif(not (M3DGR / "rgb.txt").exists(), reason=f"real M3DGR clip not at {M3DGR}")
def test_m3dgr_preset_reads_the_real_clip_in_place(monkeypatch):
    monkeypatch.setenv("DY3DGS_REAL_DATA", str(M3DGR.parent))
    seq = registry.build("dataset", _seq_config("m3dgr_dynamic01"))
    assert len(seq) == 600 and seq.label == "m3dgr_dynamic01" and not seq.has_depth
    K = seq.intrinsics
    assert (K.width, K.height) == (640, 480) and K.fx == pytest.approx(607.79773) and K.cy == pytest.approx(245.53322)
    last = seq.frame(599)
    assert last.timestamp == pytest.approx(599 / 30, abs=1e-5) and last.rgb.shape == (480, 640, 3)
    assert 20 < last.rgb.mean() < 235 and last.rgb.std() > 10  # a real picture, not a blank
    assert seq.ground_truth().trajectory is None
