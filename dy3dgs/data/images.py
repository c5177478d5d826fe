"""Plain footage: a folder of images or a video file, with the camera's intrinsics given in the config.

What a user with their own recording tries first: `seq=images seq.path=DIR seq.intrinsics={fx:..,fy:..,cx:..,
cy:..}` or `seq=video seq.path=FILE ...`. No depth, no ground truth: the run reports what needs none (frames
tracked, lost, re-initialisations, the plane drift figure of `dy3dgs.eval.drift`).

Image folder: JPEG or PNG files in DIR, or in DIR/rgb/ when DIR holds none itself, in natural name order
(frame2 before frame10). An optional `rgb.txt` in DIR (TUM style: `#` comments, then `timestamp path` with
paths relative to DIR) gives the frames and their timestamps instead; without it frame k is at k / fps seconds.
Frames with lens distortion (`intrinsics.distortion`) are undistorted with OpenCV (bilinear).

Video: any file OpenCV's FFmpeg backend decodes; timestamps are k / fps with fps from the container unless the
config sets it. Frames are decoded in order; a backward seek reopens the file.
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np

from dy3dgs.data import image_io
from dy3dgs.data.reader_common import ReaderSequence
from dy3dgs.data.tum_text import parse_file_list, read_text
from dy3dgs.errors import ConfigError, DatasetError
from dy3dgs.registry import register
from dy3dgs.types import GroundTruth, Intrinsics

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
_JPEG_START = b"\xff\xd8"
_JPEG_END = b"\xff\xd9"


def natural_key(name: str) -> list:
    """Sort key that orders the digit runs of a file name by value: frame2.png < frame10.png."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", name)]


def read_rgb_image(path: Path) -> np.ndarray:
    """Colour JPEG or PNG -> HxWx3 uint8 RGB; a missing, truncated or undecodable file raises DatasetError."""
    if path.suffix.lower() == ".png":
        return image_io.read_rgb_png(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise DatasetError(f"{path}: colour image listed but missing (or set seq.on_bad_frame=skip)") from None
    except OSError as err:
        raise DatasetError(f"{path}: cannot read the colour image ({err.strerror or err})") from None
    if not data.startswith(_JPEG_START):
        raise DatasetError(f"{path}: colour image is not a JPEG file (bad signature); replace or remove it")
    # libjpeg fills a truncated file's missing rows with grey and only warns: refuse it here instead
    if not data.rstrip(b"\x00").endswith(_JPEG_END):
        raise DatasetError(f"{path}: colour image is truncated (no JPEG end marker); replace or remove it")
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None or image.size == 0:
        raise DatasetError(f"{path}: colour image is corrupt (cannot be decoded); replace or remove it")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def _check_fps(fps: float | None, where: str) -> float | None:
    if fps is not None and (isinstance(fps, bool) or not isinstance(fps, (int, float)) or not fps > 0
                            or not np.isfinite(fps)):
        raise ConfigError(f"{where}.fps={fps!r} must be a positive frame rate in Hz")
    return None if fps is None else float(fps)


class _FootageSequence(ReaderSequence):
    """What the image folder and the video share: required intrinsics, undistortion, no depth, no ground truth."""

    def _set_camera(self, intrinsics: dict | None, source: Path, width: int, height: int) -> None:
        if not intrinsics:
            raise ConfigError(
                f"{source}: plain footage carries no calibration; give the camera's intrinsics, e.g. "
                f"seq.intrinsics='{{fx: 600, fy: 600, cx: {width / 2 - 0.5:g}, cy: {height / 2 - 0.5:g}}}' "
                f"(pixels of the stored {width}x{height} frames; optional distortion: [k1, k2, p1, p2, k3])")
        self.set_calibration(None, intrinsics)
        camera = self.calibration_at(width, height)
        self._size = (width, height)
        self._intrinsics = camera.undistorted()
        self._maps = None
        if camera.has_distortion:
            self._maps = cv2.initUndistortRectifyMap(camera.K, np.asarray(camera.distortion), None, camera.K,
                                                     (width, height), cv2.CV_32FC1)

    @property
    def raw_intrinsics(self) -> Intrinsics:
        return self._intrinsics

    @property
    def has_depth(self) -> bool:
        return False

    def _finish(self, rgb: np.ndarray, where: str) -> np.ndarray:
        if (rgb.shape[1], rgb.shape[0]) != self._size:
            raise DatasetError(f"{where}: frame is {rgb.shape[1]}x{rgb.shape[0]}, the first is "
                               f"{self._size[0]}x{self._size[1]}; footage must keep one resolution")
        if self._maps is not None:
            rgb = cv2.remap(rgb, *self._maps, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        return rgb

    def ground_truth(self) -> GroundTruth:
        return GroundTruth(note=f"no ground truth ({self.dataset}: plain footage)",
                           extras={"folder": str(self.root)})


@register("dataset", "images")
class ImageFolderSequence(_FootageSequence):
    """A folder of JPEG/PNG frames (or its rgb/ subfolder), optionally indexed by an rgb.txt; no depth, no
    ground truth.

    path: the folder; intrinsics: {fx, fy, cx, cy, [distortion]} in pixels of the stored images (required);
    fps: frame rate for timestamps when there is no rgb.txt (Hz); label: run-record label (default: folder
    name); stride/first/last/resize: frame selection; on_bad_frame: "stop" | "skip" an unreadable frame.
    """

    dataset = "images"

    def __init__(self, path: str, intrinsics: dict | None = None, fps: float = 30.0, label: str | None = None,
                 stride: int = 1, first: int = 0, last: int | None = None, resize: list | None = None,
                 on_bad_frame: str = "stop") -> None:
        super().__init__(stride=stride, first=first, last=last, resize=resize, on_bad_frame=on_bad_frame)
        self.fps = _check_fps(fps, "seq")
        self.root = Path(str(path)).expanduser()
        if not self.root.is_dir():
            raise DatasetError(f"seq.path={self.root}: no such folder; point it at a folder of JPEG/PNG frames")
        self.label = label or self.root.name
        self._paths, self._timestamps = self._index()
        first_image = read_rgb_image(self._paths[0])
        self._set_camera(intrinsics, self.root, first_image.shape[1], first_image.shape[0])

    def _index(self) -> tuple[list[Path], np.ndarray]:
        rgb_txt = self.root / "rgb.txt"
        if rgb_txt.exists():
            times, rel, _ = parse_file_list(read_text(rgb_txt, "colour index (timestamp path)"), str(rgb_txt))
            return [self.root / p for p in rel], np.asarray(times, dtype=np.float64)
        if self.fps is None:
            raise ConfigError(f"{self.root} has no rgb.txt: set seq.fps (Hz) to time its frames")
        folder = self.root
        images = self._images_in(folder)
        if not images and (self.root / "rgb").is_dir():
            folder = self.root / "rgb"
            images = self._images_in(folder)
        if not images:
            raise DatasetError(f"{self.root} holds no {'/'.join(s[1:].upper() for s in IMAGE_SUFFIXES)} images "
                               f"(nor does an rgb/ inside it); point seq.path at the folder of frames")
        return images, np.arange(len(images)) / self.fps

    @staticmethod
    def _images_in(folder: Path) -> list[Path]:
        return sorted((p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES),
                      key=lambda p: natural_key(p.name))

    def _raw_count(self) -> int:
        return len(self._paths)

    def _raw_timestamp(self, raw_index: int) -> float:
        return float(self._timestamps[raw_index])

    def image_file(self, index: int) -> Path | None:
        """The frame's file when the frame is that file as decoded (no undistortion, no resize), else None."""
        if self.resize or self._maps is not None:
            return None
        return self._paths[self.raw_index(index)]

    def _raw_frame(self, raw_index: int) -> tuple[float, np.ndarray, None]:
        path = self._paths[raw_index]
        return float(self._timestamps[raw_index]), self._finish(read_rgb_image(path), str(path)), None


@register("dataset", "video")
class VideoSequence(_FootageSequence):
    """A video file decoded by OpenCV; no depth, no ground truth.

    path: the file; intrinsics: {fx, fy, cx, cy, [distortion]} in pixels of the video's frames (required);
    fps: frame rate for timestamps (Hz; null = the container's); label: run-record label (default: file stem);
    stride/first/last/resize: frame selection; on_bad_frame: "stop" | "skip" an undecodable frame.
    """

    dataset = "video"

    def __init__(self, path: str, intrinsics: dict | None = None, fps: float | None = None,
                 label: str | None = None, stride: int = 1, first: int = 0, last: int | None = None,
                 resize: list | None = None, on_bad_frame: str = "stop") -> None:
        super().__init__(stride=stride, first=first, last=last, resize=resize, on_bad_frame=on_bad_frame)
        self.root = Path(str(path)).expanduser()
        if not self.root.is_file():
            raise DatasetError(f"seq.path={self.root}: no such video file")
        self._capture = None
        self._next = 0
        capture = self._open()
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        container_fps = float(capture.get(cv2.CAP_PROP_FPS) or 0.0)
        ok, first_frame = capture.read()
        if not ok or count <= 0:
            raise DatasetError(f"{self.root}: the video holds no decodable frames; re-encode it (e.g. H.264 MP4)")
        self._next = 1
        self.fps = _check_fps(fps, "seq") or (container_fps if container_fps > 0 else None)
        if self.fps is None:
            raise ConfigError(f"{self.root}: the container gives no frame rate; set seq.fps (Hz)")
        self._count = count
        self.label = label or self.root.stem
        self._set_camera(intrinsics, self.root, first_frame.shape[1], first_frame.shape[0])

    def _open(self) -> cv2.VideoCapture:
        if self._capture is not None:
            self._capture.release()
        capture = cv2.VideoCapture(str(self.root))
        if not capture.isOpened():
            raise DatasetError(f"{self.root}: OpenCV cannot open this video; re-encode it (e.g. H.264 MP4)")
        self._capture, self._next = capture, 0
        return capture

    def _raw_count(self) -> int:
        return self._count

    def _raw_timestamp(self, raw_index: int) -> float:
        return raw_index / self.fps

    def _raw_frame(self, raw_index: int) -> tuple[float, np.ndarray, None]:
        if raw_index < self._next:
            self._open()
        while self._next < raw_index:  # decode-and-drop: seeking by frame number is unreliable in many codecs
            if not self._capture.grab():
                break
            self._next += 1
        ok, bgr = self._capture.read() if self._next == raw_index else (False, None)
        if not ok:
            self._open()  # the stream's state after a failed read is undefined
            raise DatasetError(f"{self.root}: frame {raw_index} of {self._count} cannot be decoded "
                               f"(a truncated or damaged file?); set seq.last={raw_index} or seq.on_bad_frame=skip")
        self._next = raw_index + 1
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        return self._raw_timestamp(raw_index), self._finish(rgb, f"{self.root} frame {raw_index}"), None
