"""One synthetic recording: a scene seen through one layout's camera, frame by frame, with its clocks.

Layouts (the camera each dataset used):
- "tum": TUM RGB-D freiburg3 (535.4 539.2 320.1 247.6, 640x480, images already undistorted, as fr3 is);
- "bonn": Bonn RGB-D Dynamic (542.822841 542.576870 315.593520 237.756098, 640x480). Rendered with ZERO
  distortion: the frames are what the undistorted Bonn images look like, so a reader must not undistort them
  with Bonn's published coefficients (it may, the error is small, but the ground truth assumes it does not);
- "shibuya": AirDOS-Shibuya / TartanAir (fx = fy = 772.5483399593904, cx = 320, cy = 180, 640x360), depth exact.

Colour: the ideal camera of `sensor.expose`, or with `camera_faults` (the default) a real camera's faults
(`camera_faults.py`: motion blur, rolling shutter, auto exposure, white balance, vignetting, noise, JPEG).

Time: colour frames at `fps` with sub-millisecond jitter; the depth sensor's stamps are 3-10 ms off the colour
ones (either side), so readers must associate them. The depth and the mask are those of the colour instant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dy3dgs.data.synthetic import sensor
from dy3dgs.data.synthetic.camera_faults import CameraFaults
from dy3dgs.data.synthetic.presets import SceneConfig
from dy3dgs.data.synthetic.render import camera_rays, render
from dy3dgs.data.synthetic.scene import build_scene
from dy3dgs.errors import ConfigError
from dy3dgs.types import Intrinsics

LAYOUT_INTRINSICS = {
    "tum": Intrinsics(535.4, 539.2, 320.1, 247.6, 640, 480),
    "bonn": Intrinsics(542.822841, 542.576870, 315.593520, 237.756098, 640, 480),
    "shibuya": Intrinsics(772.5483399593904, 772.5483399593904, 320.0, 180.0, 640, 360),
}
# first colour stamp of every TUM/Bonn-layout recording (a plausible Unix time, like the real files)
TUM_EPOCH_S = 1341846313.5


@dataclass
class FrameData:
    """One rendered frame: rgb HxWx3 uint8; depth HxW float32 metres as the layout's sensor reports it (0 =
    none); depth_exact HxW float32 metres; mask HxW bool (True = dynamic); T_wc 4x4 at the colour stamp."""

    rgb: np.ndarray
    depth: np.ndarray
    depth_exact: np.ndarray
    mask: np.ndarray
    T_wc: np.ndarray


class Recording:
    """`config` (a resolved SceneConfig) rendered through the camera of `layout`, deterministically from `seed`."""

    def __init__(self, config: SceneConfig, layout: str, frames: int, seed: int):
        if layout not in LAYOUT_INTRINSICS:
            raise ConfigError(f"unknown synthetic layout {layout!r}; layouts are: {', '.join(LAYOUT_INTRINSICS)}")
        self.config, self.layout, self.frames, self.seed = config, layout, frames, seed
        self.intrinsics = LAYOUT_INTRINSICS[layout]
        self.scene = build_scene(config, seed)
        clock = np.random.default_rng([seed, 1])
        period = 1.0 / config.fps
        self.times = np.arange(frames) * period + clock.uniform(-0.0008, 0.0008, frames)
        self.times[0] = 0.0
        offsets = clock.uniform(0.003, 0.010, frames) * clock.choice([-1.0, 1.0], frames)
        self.depth_times = self.times + offsets
        self.exposure_phase = float(clock.uniform(0, 2 * np.pi))
        self.faults = CameraFaults(config, float(self.times[-1]) + period, seed) if config.camera_faults else None
        self._rays = None

    def pose(self, t: float) -> np.ndarray:
        """4x4 camera-to-world at time t (s from the first frame)."""
        return self.scene.camera.pose(t)

    def _camera_rays(self) -> np.ndarray:
        if self._rays is None:
            K = self.intrinsics
            self._rays = camera_rays(K.K, K.width, K.height)
        return self._rays

    def mask(self, index: int) -> np.ndarray:
        """HxW bool ground-truth dynamic mask of frame `index`, without shading it (fast)."""
        K, t = self.intrinsics, float(self.times[index])
        result = render(self.scene.primitives_at(t), self.pose(t), K.K, K.width, K.height, self.scene.textures,
                        rays=self._camera_rays(), shade=False)
        return result.dynamic

    def frame(self, index: int) -> FrameData:
        """Frame `index` as the layout's sensors record it, with its exact depth, mask and pose."""
        K = self.intrinsics
        t = float(self.times[index])
        T_wc = self.pose(t)
        result = render(self.scene.primitives_at(t), T_wc, K.K, K.width, K.height, self.scene.textures,
                        self.config.supersample, self._camera_rays())
        rng = np.random.default_rng([self.seed, 2, index])
        gain = sensor.exposure_gain(t, self.config.exposure_drift, self.exposure_phase)
        if self.faults is None:
            rgb = sensor.expose(result.colour, gain, self.config.noise, rng)
        else:  # draws the same noise numbers from `rng` as expose, so the sensor depth below is the same
            rgb = self.faults.apply(result.colour, result.depth, K.K, self.pose, t, gain, rng)
        if self.layout == "shibuya":
            depth = result.depth.copy()  # a rendered dataset: perfect depth
        else:
            depth = sensor.kinect_depth(result.depth, K.fx, rng, self.config.depth_range_m, self.config.depth_holes)
        return FrameData(rgb, depth, result.depth, result.dynamic, T_wc)
