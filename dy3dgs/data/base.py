"""The `Sequence` interface every dataset reader implements, and the frame selection they share.

A reader turns a folder in its publisher's layout into `Frame`s (sensor data only) plus a `GroundTruth` that
only evaluation reads. Selection options (`stride`, `first`, `last`, `resize`) are applied here, once.
"""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Callable, Iterator

import cv2
import numpy as np

from dy3dgs.errors import ConfigError, Dy3dgsError
from dy3dgs.types import Frame, GroundTruth, Intrinsics

log = logging.getLogger(__name__)


def readable_frames(sequence: "Sequence", skip_bad: bool,
                    on_skip: Callable[[int], None] | None = None, prefetch: int = 0) -> Iterator[tuple[int, Frame]]:
    """(index, Frame) of every frame of `sequence` in order. A frame that cannot be read raises its Dy3dgsError, or
    with `skip_bad` is logged, reported to `on_skip(index)` and left out - the one rule ours and the peers share,
    so both methods see the same frames.

    prefetch: frames decoded ahead by a background thread (0 = read each frame when it is asked for). Image
    decoding releases the GIL, so on a second core it overlaps the consumer's work; errors still surface at the
    frame they belong to, in order."""
    reads = _frames_read_ahead(sequence, prefetch) if prefetch > 0 else _frames_read_in_turn(sequence)
    try:
        for index, frame, exc in reads:
            if exc is not None:
                if not skip_bad:
                    raise exc
                log.warning("skipping frame %d: %s", index, exc)
                if on_skip is not None:
                    on_skip(index)
                continue
            yield index, frame
    finally:
        reads.close()  # a consumer that stops early stops the reader thread now, not at garbage collection


_ReadResult = tuple[int, "Frame | None", "Dy3dgsError | None"]


def _frames_read_in_turn(sequence: "Sequence") -> Iterator[_ReadResult]:
    for index in range(len(sequence)):
        try:
            yield index, sequence.frame(index), None
        except Dy3dgsError as exc:
            yield index, None, exc


def _frames_read_ahead(sequence: "Sequence", depth: int) -> Iterator[_ReadResult]:
    """`_frames_read_in_turn` with a reader thread up to `depth` frames ahead (dy3dgs.threads.run_ahead)."""
    from dy3dgs.threads import run_ahead

    return run_ahead(_frames_read_in_turn(sequence), depth, "frame-reader")


class Sequence(ABC):
    """A finite, re-iterable stream of frames from one recording.

    Subclasses provide the raw stream (`_raw_count`, `_raw_frame`, `raw_intrinsics`, `ground_truth`); this base
    applies stride / first / last / resize and keeps `intrinsics` consistent with the frames it yields.
    """

    #: short label used in run records, e.g. "bonn_balloon2"
    label: str = "sequence"

    def __init__(self, stride: int = 1, first: int = 0, last: int | None = None,
                 resize: list | tuple | None = None) -> None:
        if stride < 1:
            raise ConfigError(f"seq.stride={stride} must be a positive integer (1 = every frame)")
        if first < 0:
            raise ConfigError(f"seq.first={first} must be >= 0")
        if last is not None and last <= first:
            raise ConfigError(f"seq.last={last} must be greater than seq.first={first} (or null for the end)")
        if resize is not None and (len(resize) != 2 or min(resize) < 8):
            raise ConfigError(f"seq.resize={list(resize)} must be [width, height] in pixels, or null")
        self.stride, self.first, self.last = stride, first, last
        self.resize = tuple(int(v) for v in resize) if resize is not None else None

    # --- what a reader implements -------------------------------------------------------------------------
    @property
    @abstractmethod
    def raw_intrinsics(self) -> Intrinsics:
        """Intrinsics of the undistorted frames at the stored resolution."""

    @abstractmethod
    def _raw_count(self) -> int:
        """Number of frames in the recording (after association)."""

    @abstractmethod
    def _raw_frame(self, raw_index: int) -> tuple[float, np.ndarray, np.ndarray | None]:
        """(timestamp s, HxWx3 uint8 RGB undistorted, HxW float32 depth m or None) of a stored frame."""

    @abstractmethod
    def ground_truth(self) -> GroundTruth:
        """Ground truth for evaluation only; mask_for takes the *selected* frame index."""

    @property
    def has_depth(self) -> bool:
        return True

    # --- selection, shared ---------------------------------------------------------------------------------
    def raw_indices(self) -> range:
        stop = self._raw_count() if self.last is None else min(self.last, self._raw_count())
        return range(self.first, stop, self.stride)

    @property
    def intrinsics(self) -> Intrinsics:
        K = self.raw_intrinsics
        return K.resized(*self.resize) if self.resize else K

    def __len__(self) -> int:
        return len(self.raw_indices())

    def frame(self, index: int) -> Frame:
        """The `index`-th selected frame."""
        raw = self.raw_indices()[index]
        timestamp, rgb, depth = self._raw_frame(raw)
        if self.resize and (rgb.shape[1], rgb.shape[0]) != self.resize:
            rgb = cv2.resize(rgb, self.resize, interpolation=cv2.INTER_AREA)
            if depth is not None:
                # nearest keeps depth edges and holes (0) honest; averaging would invent depths
                depth = cv2.resize(depth, self.resize, interpolation=cv2.INTER_NEAREST)
        return Frame(index=index, timestamp=timestamp, rgb=rgb, depth=depth)

    def __iter__(self) -> Iterator[Frame]:
        for i in range(len(self)):
            yield self.frame(i)

    def raw_index(self, index: int) -> int:
        """Stored-frame index of a selected frame (for ground-truth masks)."""
        return self.raw_indices()[index]

    def timestamps(self) -> np.ndarray:
        """(N,) float64 seconds: the selected frames' timestamps (without decoding images where the reader keeps
        its times; see `_raw_timestamp`)."""
        return np.array([self._raw_timestamp(raw) for raw in self.raw_indices()], dtype=np.float64)

    def _raw_timestamp(self, raw_index: int) -> float:
        """A stored frame's timestamp (s). This default decodes the frame; readers that index times override it."""
        return float(self._raw_frame(raw_index)[0])

    @property
    def data_kind(self) -> str:
        """'synthetic' (the folder holds our generator's marker file) | 'real' | 'unknown' (no folder); see
        dy3dgs.data.marker. Never inferred from a name."""
        from dy3dgs.data.marker import data_kind_of

        return data_kind_of(getattr(self, "root", None))

    def image_file(self, index: int) -> Path | None:
        """The stored colour file of the `index`-th selected frame when the frame is that file as decoded (no
        undistortion, no resize), else None. Lets a peer program read the files in place (dy3dgs.peers); readers
        that change the pixels, or read no file per frame, keep this default."""
        return None
