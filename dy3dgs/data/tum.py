"""TUM RGB-D sequence reader (Sturm et al., IROS 2012), exact to the publisher's layout.

A folder `rgbd_dataset_freiburgN_NAME/` holds `rgb/` (640x480 8-bit PNG), `depth/` (16-bit PNG, metres x 5000,
0 = no data), `rgb.txt` and `depth.txt` (`timestamp path`), and `groundtruth.txt` (`timestamp tx ty tz qx qy
qz qw`, camera-to-world of the colour camera, ~100 Hz motion capture). Colour and depth are not synchronised;
they are paired as TUM's associate.py does (greedy by smallest difference, each stamp once, |dt| < 0.02 s).
Ground truth stays at its own rate in `GroundTruth.trajectory` (evaluation associates it with the estimate).
fr1/fr2 images are undistorted with the published coefficients (colour bilinear, depth nearest neighbour, so no
depth is invented across edges); fr3 images are already undistorted.

Optional (this project's extension, written by the synthetic generator): `dynamic_mask/` beside `rgb/`, one
8-bit PNG per colour image with the same basename, 255 = dynamic.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from dy3dgs.data import image_io
from dy3dgs.data.catalog import download_hint
from dy3dgs.data.reader_common import ReaderSequence, sequence_folder
from dy3dgs.data.tum_text import DEFAULT_TOLERANCE_S, associate, parse_file_list, parse_pose_lines, read_text
from dy3dgs.errors import ConfigError, DatasetError
from dy3dgs.geometry import pose_from_tq
from dy3dgs.registry import register
from dy3dgs.types import GroundTruth, Intrinsics, Trajectory

log = logging.getLogger(__name__)

#: TUM depth PNG units per metre
DEPTH_SCALE = 5000.0
#: published colour-camera calibration (fx, fy, cx, cy; k1 k2 p1 p2 k3) of the three Kinects, at 640x480
TUM_CAMERAS = {
    "freiburg1": Intrinsics(517.3, 516.5, 318.6, 255.3, 640, 480, (0.2624, -0.9531, -0.0054, 0.0026, 1.1633)),
    "freiburg2": Intrinsics(520.9, 521.0, 325.1, 249.7, 640, 480, (0.2312, -0.7849, -0.0033, -0.0001, 0.9172)),
    "freiburg3": Intrinsics(535.4, 539.2, 320.1, 247.6, 640, 480),
}
@register("dataset", "tum")
class TumSequence(ReaderSequence):
    """TUM RGB-D sequence folder (rgb/, depth/, rgb.txt, depth.txt, groundtruth.txt).

    path: the `rgbd_dataset_freiburgN_NAME` folder; camera: "freiburg1" | "freiburg2" | "freiburg3", or None to
    take it from the folder name; intrinsics: {fx, fy, cx, cy, [distortion]} overriding the camera's (pixels at
    the stored resolution); tolerance_s: rgb/depth association window (s); undistort: undistort fr1/fr2 frames;
    label: run-record label (default: folder name); stride/first/last/resize: frame selection (see Sequence);
    on_bad_frame: "stop" (raise on an unreadable frame) or "skip" (leave it out, counted in `skipped_frames`).

    Attributes after construction: `skipped_frames` (int, frames left out so far), `skipped` (selected index ->
    reason, frames that failed to read), `missing_files` (listed files that do not exist, dropped before
    association with on_bad_frame=skip), `unmatched_rgb` (colour frames with no depth within the tolerance,
    dropped as associate.py drops them).
    """

    dataset = "tum"
    mask_folder_name = "dynamic_mask"

    def __init__(self, path: str, camera: str | None = None, intrinsics: dict | None = None,
                 tolerance_s: float = DEFAULT_TOLERANCE_S, undistort: bool = True, label: str | None = None,
                 stride: int = 1, first: int = 0, last: int | None = None, resize: list | None = None,
                 on_bad_frame: str = "stop") -> None:
        super().__init__(stride=stride, first=first, last=last, resize=resize, on_bad_frame=on_bad_frame)
        if not tolerance_s > 0:
            raise ConfigError(f"seq.tolerance_s={tolerance_s!r} must be a positive number of seconds")
        self.root = sequence_folder(path, self.dataset, ("rgb/", "depth/", "rgb.txt", "depth.txt"))
        self.label = label or self.root.name
        self.tolerance_s = float(tolerance_s)
        self.undistort = bool(undistort)
        self.set_calibration(self._published_camera(camera, intrinsics), intrinsics)
        self.missing_files: list[str] = []
        self._read_lists()
        self._maps: tuple[np.ndarray, np.ndarray] | None = None
        self._intrinsics: Intrinsics | None = None
        self._ground_truth: GroundTruth | None = None

    # --- camera -----------------------------------------------------------------------------------------------
    def _published_camera(self, camera: str | None, intrinsics: dict | None) -> Intrinsics | None:
        """The published calibration of `camera` (or of the camera named in the folder), None when unknown."""
        if camera is None:
            found = re.findall(r"freiburg[123]", self.root.name)
            camera = found[0] if found else None
        elif camera not in TUM_CAMERAS:
            raise ConfigError(f"seq.camera={camera!r} is not a TUM camera; choose one of: {', '.join(TUM_CAMERAS)}")
        if camera is None and not intrinsics:
            raise ConfigError(
                f"cannot tell the TUM camera from the folder name {self.root.name!r} (no 'freiburg1/2/3' in it); "
                f"set seq.camera=freiburg1|freiburg2|freiburg3 or give seq.intrinsics={{fx,fy,cx,cy}}"
            )
        self.camera = camera
        return TUM_CAMERAS[camera] if camera is not None else None

    @property
    def raw_intrinsics(self) -> Intrinsics:
        if self._intrinsics is None:
            camera = self.calibration_at(*image_io.png_size(self.root / self._rgb_paths[0]))
            self._intrinsics = camera.undistorted() if self.undistort else camera
        return self._intrinsics

    # --- index files ------------------------------------------------------------------------------------------
    def _read_lists(self) -> None:
        rgb_txt = self.root / "rgb.txt"
        if not rgb_txt.exists():
            raise DatasetError(f"{rgb_txt} is missing: the sequence is incomplete; "
                               f"{download_hint(self.root, self.dataset)}")
        rgb_t, rgb_p, rgb_lines = parse_file_list(read_text(rgb_txt, "colour index (timestamp path)"), str(rgb_txt))
        rgb_keep = self._existing(rgb_p, rgb_lines, rgb_txt)
        depth_txt = self.root / "depth.txt"
        if depth_txt.exists():
            depth_t, depth_p, depth_lines = parse_file_list(read_text(depth_txt, "depth index (timestamp path)"),
                                                            str(depth_txt))
            depth_keep = self._existing(depth_p, depth_lines, depth_txt)
            rgb_t, rgb_p = rgb_t[rgb_keep], [rgb_p[k] for k in rgb_keep]
            depth_t, depth_p = depth_t[depth_keep], [depth_p[k] for k in depth_keep]
            pairs = associate(rgb_t, depth_t, self.tolerance_s)
            if not pairs:
                raise DatasetError(
                    f"{rgb_txt} and {depth_txt}: no colour/depth timestamps within seq.tolerance_s="
                    f"{self.tolerance_s:g} s (colour {rgb_t[0]:.3f}..{rgb_t[-1]:.3f}, depth "
                    f"{depth_t[0]:.3f}..{depth_t[-1]:.3f}); check the index files or raise seq.tolerance_s"
                )
            self.unmatched_rgb = len(rgb_t) - len(pairs)
            self._timestamps = np.array([rgb_t[i] for i, _ in pairs])
            self._rgb_paths = [rgb_p[i] for i, _ in pairs]
            self._depth_paths: list[str] | None = [depth_p[j] for _, j in pairs]
        else:
            # a monocular copy of a sequence (depth removed) still runs; the frames carry no depth
            log.warning("%s: no depth.txt, frames carry no depth", self.root)
            self.unmatched_rgb = 0
            self._timestamps = rgb_t[rgb_keep]
            self._rgb_paths = [rgb_p[k] for k in rgb_keep]
            self._depth_paths = None
        if not self._rgb_paths:
            raise DatasetError(f"{rgb_txt}: none of the listed colour images exist; re-download the sequence")

    def _existing(self, paths: list[str], lines: list[int], index_file: Path) -> list[int]:
        """Indices of the listed files that exist; missing ones stop the run or, with on_bad_frame=skip, are
        dropped before association (a dropped colour image counts as a skipped frame)."""
        keep, missing = [], []
        for k, rel in enumerate(paths):
            (keep if (self.root / rel).is_file() else missing).append(k)
        if missing:
            first = missing[0]
            message = (f"{self.root / paths[first]} (listed in {index_file}:{lines[first]}) is missing"
                       f"{f', and {len(missing) - 1} more listed files' if len(missing) > 1 else ''}")
            if self.on_bad_frame == "stop":
                raise DatasetError(f"{message}; re-download the sequence or set seq.on_bad_frame=skip")
            log.warning("%s; skipping them (seq.on_bad_frame=skip)", message)
            self.missing_files += [paths[k] for k in missing]
            if index_file.name == "rgb.txt":
                self.missing_frames += len(missing)
        return keep

    # --- frames -----------------------------------------------------------------------------------------------
    def _raw_count(self) -> int:
        return len(self._rgb_paths)

    def _raw_timestamp(self, raw_index: int) -> float:
        return float(self._timestamps[raw_index])

    def image_file(self, index: int) -> Path | None:
        if self.resize or self._undistort_maps() is not None:
            return None
        return self.root / self._rgb_paths[self.raw_index(index)]

    @property
    def has_depth(self) -> bool:
        return self._depth_paths is not None

    def _undistort_maps(self) -> tuple[np.ndarray, np.ndarray] | None:
        if not (self.undistort and self._calibration.has_distortion):
            return None
        if self._maps is None:
            width, height = self.raw_intrinsics.width, self.raw_intrinsics.height
            camera = self.calibration_at(width, height)
            self._maps = cv2.initUndistortRectifyMap(camera.K, np.asarray(camera.distortion), None, camera.K,
                                                     (width, height), cv2.CV_32FC1)
        return self._maps

    def _raw_frame(self, raw_index: int) -> tuple[float, np.ndarray, np.ndarray | None]:
        rgb = image_io.read_rgb_png(self.root / self._rgb_paths[raw_index])
        expected = (self.raw_intrinsics.height, self.raw_intrinsics.width)
        if rgb.shape[:2] != expected:
            raise DatasetError(f"{self.root / self._rgb_paths[raw_index]}: colour image is {rgb.shape[1]}x"
                               f"{rgb.shape[0]}, the sequence's first is {expected[1]}x{expected[0]}; re-download it")
        depth = None
        if self._depth_paths is not None:
            depth = image_io.read_depth_png(self.root / self._depth_paths[raw_index], DEPTH_SCALE, rgb.shape[:2])
        maps = self._undistort_maps()
        if maps is not None:
            # same as cv2.undistort (which builds these maps every call); nearest for depth keeps holes at 0
            rgb = cv2.remap(rgb, *maps, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
            if depth is not None:
                depth = cv2.remap(depth, *maps, interpolation=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT)
        return float(self._timestamps[raw_index]), rgb, depth

    # --- ground truth (evaluation only) ----------------------------------------------------------------------
    def ground_truth(self) -> GroundTruth:
        if self._ground_truth is None:
            trajectory, note = self._read_ground_truth()
            self._ground_truth = GroundTruth(trajectory=trajectory, mask_for=self._mask_reader(), note=note,
                                             extras={"folder": str(self.root)})
        return self._ground_truth

    def _read_ground_truth(self) -> tuple[Trajectory | None, str]:
        path = self.root / "groundtruth.txt"
        if not path.exists():
            return None, f"no ground truth ({path.name} absent)"
        rows = parse_pose_lines(read_text(path, "ground truth (timestamp tx ty tz qx qy qz qw)"), str(path),
                                with_timestamp=True, duplicates="drop")
        note = f"{path.name} as published: camera-to-world of the colour camera, at its own rate"
        if rows.duplicates_dropped:
            note += f"; {rows.duplicates_dropped} rows repeating the previous timestamp dropped (first kept)"
        return Trajectory(rows.timestamps, pose_from_tq(rows.translations, rows.quaternions)), note

    def _mask_reader(self) -> Callable[[int], np.ndarray | None] | None:
        folder = self.root / self.mask_folder_name
        if not folder.is_dir():
            return None
        return self.mask_reader(folder, lambda raw: Path(self._rgb_paths[raw]).name)

