"""AirDOS-Shibuya sequence reader (Qiu et al., 2022; TartanAir conventions), with the NED -> OpenCV conversion.

Layout (github.com/haleqiu/tartanair-shibuya): `TartanAir_shibuya/ENV/` with `image_0/` (left colour PNG,
640x360), `depth_0/` (float NPY, metres; the sky is ~10000), `gt_pose.txt`, `times.txt` (one timestamp per
line), plus stereo, segmentation and human-pose folders this reader does not need.
- Files: colour images are `image_0/*.png` in name order; each is paired with the depth NPY carrying the same
  frame number (the first run of digits in the name, so `000123.png` <-> `000123.npy` and TartanAir's
  `000123_left.png` <-> `000123_left_depth.npy` both pair); without numbers, the two sorted lists pair in order.
- `gt_pose.txt`: one pose per colour image, in image order: `tx ty tz qx qy qz qw` (TartanAir tools) or
  `timestamp tx ty tz qx qy qz qw` (the AirDOS-Shibuya page); both are accepted. Poses are NED (x forward,
  y right, z down) camera-to-world.
- Timestamps of frames: `times.txt`; where it is absent the frames are assumed 10 Hz from t = 0 (TartanAir-style
  rendering has no clock; the assumption only matters for FPS-free bookkeeping and is written in the ground
  truth note). Ground-truth timestamps: the pose file's own column when it has one, else the frames'.
- Depth beyond `max_depth_m` (the rendered sky) becomes 0 = unknown.
- Ground-truth dynamic masks (this project's extension): `dynamic_mask_0/` with the colour image's basename.

NED -> OpenCV, once, here: the camera axes are x_cv = y_ned (right), y_cv = z_ned (down), z_cv = x_ned
(forward), so with P = [[0,0,1],[1,0,0],[0,1,0]] (columns: the OpenCV axes in NED), the body conversion is
T_w_cv = T_w_ned @ P. The world frame is converted the same way (T = P^T T_w_ned P), so that a camera at the NED
origin looking along north is the identity pose and the world is "OpenCV-like" (y down along gravity).
Alignment (Sim(3)/SE(3)) is indifferent to the world frame; the body conversion is what matters.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np

from dy3dgs.data import image_io
from dy3dgs.data.reader_common import ReaderSequence, sequence_folder
from dy3dgs.data.tum_text import parse_pose_lines, parse_times, read_text
from dy3dgs.errors import ConfigError, DatasetError
from dy3dgs.geometry import pose_from_tq
from dy3dgs.registry import register
from dy3dgs.types import GroundTruth, Intrinsics, Trajectory

log = logging.getLogger(__name__)

SHIBUYA_CAMERA = Intrinsics(772.5483399593904, 772.5483399593904, 320.0, 180.0, 640, 360)
#: frame rate assumed when times.txt is absent (Hz)
ASSUMED_RATE_HZ = 10.0
#: columns: the OpenCV camera axes (right, down, forward) written in NED body axes (forward, right, down)
NED_FROM_CV = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def ned_to_opencv(poses_ned: np.ndarray) -> np.ndarray:
    """(..., 4, 4) NED camera-to-world poses -> OpenCV camera axes in an OpenCV-like world (P^T T P)."""
    P = np.eye(4)
    P[:3, :3] = NED_FROM_CV
    return P.T @ np.asarray(poses_ned, dtype=np.float64) @ P


def _frame_number(name: str) -> int | None:
    match = re.search(r"\d+", name)
    return int(match.group()) if match else None


@register("dataset", "shibuya")
class ShibuyaSequence(ReaderSequence):
    """AirDOS-Shibuya environment folder (image_0/, depth_0/, gt_pose.txt in NED, times.txt).

    path: the `TartanAir_shibuya/ENV` folder; label: run-record label (default `shibuya_<env>`);
    stride/first/last/resize: frame selection; on_bad_frame: "stop" | "skip" (see TumSequence);
    max_depth_m: depths beyond this (the sky) become 0 = unknown, None keeps them;
    intrinsics: {fx, fy, cx, cy} override of the published camera.
    """

    dataset = "shibuya"

    def __init__(self, path: str, label: str | None = None, stride: int = 1, first: int = 0,
                 last: int | None = None, resize: list | None = None, on_bad_frame: str = "stop",
                 max_depth_m: float | None = 1000.0, intrinsics: dict | None = None) -> None:
        super().__init__(stride=stride, first=first, last=last, resize=resize, on_bad_frame=on_bad_frame)
        if max_depth_m is not None and not max_depth_m > 0:
            raise ConfigError(f"seq.max_depth_m={max_depth_m!r} must be a positive number of metres, or null")
        self.max_depth_m = max_depth_m
        self.root = sequence_folder(path, self.dataset, ("image_0/", "depth_0/", "times.txt"))
        self.label = label or f"shibuya_{self.root.name.lower()}"
        self.set_calibration(SHIBUYA_CAMERA, intrinsics)
        self._list_files()
        self._timestamps, self._time_note = self._frame_times()
        self._intrinsics: Intrinsics | None = None
        self._ground_truth: GroundTruth | None = None

    # --- files ------------------------------------------------------------------------------------------------
    def _list_files(self) -> None:
        image_dir, depth_dir = self.root / "image_0", self.root / "depth_0"
        if not image_dir.is_dir():
            raise DatasetError(f"{image_dir} is missing: expected the left colour images (image_0/*.png); "
                               f"re-download the sequence")
        images = sorted(p.name for p in image_dir.iterdir() if p.suffix.lower() == ".png")
        if not images:
            raise DatasetError(f"{image_dir} holds no PNG images; re-download the sequence")
        #: every colour image, in order: gt_pose.txt and times.txt rows follow this list
        self.all_images = images
        if not depth_dir.is_dir():
            log.warning("%s: no depth_0/, frames carry no depth", self.root)
            self._rows = list(range(len(images)))
            self._depth_paths: list[str | None] | None = None
            return
        depths = sorted(p.name for p in depth_dir.iterdir() if p.suffix.lower() == ".npy")
        numbers = [_frame_number(n) for n in images]
        depth_numbers = [_frame_number(n) for n in depths]
        by_number = {n: d for n, d in zip(depth_numbers, depths)}
        if None in numbers or None in depth_numbers or len(by_number) != len(depths):
            if len(images) != len(depths):
                raise DatasetError(f"{self.root}: {len(images)} images in image_0/ but {len(depths)} depth files "
                                   f"in depth_0/, and their names carry no frame numbers to pair them by")
            paired = list(depths)
        else:
            paired = [by_number.get(n) for n in numbers]
        missing = [k for k, d in enumerate(paired) if d is None]
        if missing:
            message = (f"{depth_dir}: no depth NPY for {image_dir / images[missing[0]]}"
                       f"{f' and {len(missing) - 1} more images' if len(missing) > 1 else ''}")
            if self.on_bad_frame == "stop":
                raise DatasetError(f"{message}; re-download the sequence or set seq.on_bad_frame=skip")
            log.warning("%s; skipping them (seq.on_bad_frame=skip)", message)
            self.missing_frames = len(missing)
        self._rows = [k for k, d in enumerate(paired) if d is not None]
        self._depth_paths = [paired[k] for k in self._rows]

    def _frame_times(self) -> tuple[np.ndarray, str]:
        """Timestamps of all colour images (times.txt, else 10 Hz) and how they were obtained."""
        path = self.root / "times.txt"
        count = len(self.all_images)
        if not path.exists():
            log.warning("%s: no times.txt, assuming %g Hz frames", self.root, ASSUMED_RATE_HZ)
            return np.arange(count) / ASSUMED_RATE_HZ, f"frame times assumed {ASSUMED_RATE_HZ:g} Hz (no times.txt)"
        times = parse_times(read_text(path, "frame timestamps (one per line)"), str(path))
        if len(times) != count:
            raise DatasetError(f"{path}: {len(times)} timestamps for {count} images in image_0/; "
                               f"they must match one to one: re-download the sequence")
        return times, "frame times from times.txt"

    # --- frames -----------------------------------------------------------------------------------------------
    @property
    def raw_intrinsics(self) -> Intrinsics:
        if self._intrinsics is None:
            self._intrinsics = self.calibration_at(*image_io.png_size(self.root / "image_0" /
                                                                       self.all_images[self._rows[0]]))
        return self._intrinsics

    @property
    def has_depth(self) -> bool:
        return self._depth_paths is not None

    def _raw_count(self) -> int:
        return len(self._rows)

    def _raw_timestamp(self, raw_index: int) -> float:
        return float(self._timestamps[self._rows[raw_index]])

    def image_file(self, index: int) -> Path | None:
        if self.resize:
            return None
        return self.root / "image_0" / self.all_images[self._rows[self.raw_index(index)]]

    def _raw_frame(self, raw_index: int) -> tuple[float, np.ndarray, np.ndarray | None]:
        row = self._rows[raw_index]
        path = self.root / "image_0" / self.all_images[row]
        rgb = image_io.read_rgb_png(path)
        K = self.raw_intrinsics
        if rgb.shape[:2] != (K.height, K.width):
            raise DatasetError(f"{path}: colour image is {rgb.shape[1]}x{rgb.shape[0]}, the sequence's first is "
                               f"{K.width}x{K.height}; re-download it")
        depth = None
        if self._depth_paths is not None:
            depth = image_io.read_depth_npy(self.root / "depth_0" / self._depth_paths[raw_index], rgb.shape[:2])
            if self.max_depth_m is not None:
                depth[depth > self.max_depth_m] = 0.0
        return float(self._timestamps[row]), rgb, depth

    # --- ground truth (evaluation only) ----------------------------------------------------------------------
    def ground_truth(self) -> GroundTruth:
        if self._ground_truth is None:
            trajectory, note = self._read_ground_truth()
            self._ground_truth = GroundTruth(trajectory=trajectory, mask_for=self._mask_reader(),
                                             note=f"{note}; {self._time_note}", extras={"folder": str(self.root)})
        return self._ground_truth

    def _read_ground_truth(self) -> tuple[Trajectory | None, str]:
        path = self.root / "gt_pose.txt"
        if not path.exists():
            return None, "no ground truth (gt_pose.txt absent)"
        rows = parse_pose_lines(read_text(path, "ground truth ([t] tx ty tz qx qy qz qw, NED)"), str(path),
                                with_timestamp=None)
        if len(rows.translations) != len(self.all_images):
            raise DatasetError(f"{path}: {len(rows.translations)} poses for {len(self.all_images)} images in "
                               f"image_0/; the file must have one pose per image: re-download the sequence")
        stamps = rows.timestamps if rows.timestamps is not None else self._timestamps
        poses = ned_to_opencv(pose_from_tq(rows.translations, rows.quaternions))
        columns = "8-column (with timestamps)" if rows.timestamps is not None else "7-column"
        return Trajectory(stamps, poses), f"gt_pose.txt ({columns}) converted from NED to OpenCV axes"

    def _mask_reader(self):
        folder = self.root / "dynamic_mask_0"
        if not folder.is_dir():
            return None
        return self.mask_reader(folder, lambda raw: self.all_images[self._rows[raw]])
