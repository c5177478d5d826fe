"""The depth-source interface: where the tracker gets metric depth for a frame.

A `DepthSource` turns a `Frame` (plus what the tracker knows so far, a `DepthContext`) into an HxW float32 depth
map in metres at the frame's resolution, 0 = unknown, or None when it has nothing yet (e.g. a map-based source
before the map exists). Sources: the sensor's own depth (`sensor`, needs an RGB-D stream), a monocular network
aligned to the map's scale (`depth_anything_v2`, or `learned`: the compact network trained here), the map's rendered depth (`map`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Callable

import numpy as np

from dy3dgs.types import Frame, Intrinsics

# Render of the system's own reconstruction: (T_wc 4x4 float64, intrinsics) -> HxW float32 metres (0 = unknown)
# at the intrinsics' resolution, or None when there is no map yet.
MapDepthFn = Callable[[np.ndarray, Intrinsics], "np.ndarray | None"]


@dataclass
class DepthContext:
    """What the tracker knows when it asks for a frame's depth.

    intrinsics: the camera of the frame handed to the source (its resolution = the output's resolution);
    T_wc_guess: 4x4 float64 camera-to-world pose guess for this frame (e.g. the constant-velocity prediction),
        or None before tracking has started;
    map_depth: renders the system's own reconstruction at a pose (supplied by the tracker), or None when there
        is no map.
    """

    intrinsics: Intrinsics
    T_wc_guess: np.ndarray | None = None
    map_depth: MapDepthFn | None = None

    def reference_depth(self) -> np.ndarray | None:
        """The map's depth at the pose guess (HxW float32 metres, 0 = unknown), or None when either is missing."""
        if self.map_depth is None or self.T_wc_guess is None:
            return None
        return self.map_depth(self.T_wc_guess, self.intrinsics)


class DepthSource(ABC):
    """Metric depth for a frame. `requires_sensor` is True when the source reads `frame.depth` (RGB-D only)."""

    requires_sensor: bool = False

    @abstractmethod
    def __call__(self, frame: Frame, context: DepthContext) -> np.ndarray | None:
        """frame -> HxW float32 metres at the frame's resolution (0 = unknown), or None when it has nothing yet."""
