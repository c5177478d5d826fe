"""A real camera's faults on a perfect rendering: what the colour image of a RealSense or a Kinect suffers.

In the order light meets them:
1. motion blur: the shutter stays open `exposure_time_s`; the image is the mean of sub-frame images of the
   camera's motion during it (samples under a pixel apart). Sub-frames are the rendered frame warped by the
   motion a static scene would show (its exact depth, the camera's velocity at the frame): cheap, and exact for
   the room; moving actors are blurred by the camera's motion only, not by their own;
2. rolling shutter: rows are read top to bottom over `rolling_shutter_s`; the middle row sees the frame's
   instant (the pose of the ground truth), the top row rolling_shutter_s / 2 earlier;
3. lens softness (a Gaussian point spread of `lens_blur_px`) and vignetting (brightness falls as 1 - v r^2 with
   r = 1 at the image corners);
4. auto exposure and white balance: the slow exposure drift of the ideal camera (`exposure_drift`), plus
   occasional auto-exposure steps (a Poisson process of `exposure_steps_per_s`, each a log-gain jump of standard
   deviation `exposure_step` reached over about 0.2 s, as an exposure loop settles) and a red/blue gain drift of
   `white_balance_drift` that also re-balances at each step;
5. sensor noise in 8-bit levels: variance read_noise^2 + shot_noise * level (photon noise grows with the
   signal), spatially correlated over `noise_grain_px` as demosaicing correlates it;
6. 8-bit quantisation, then JPEG compression at `jpeg_quality` (0 = none).

Ground truth is untouched: depth, masks, poses and flow are those of the frame's instant, as a real camera's
would be; only the colour image carries the faults. Strengths are set against real frames: see
results/synthetic/camera_faults.md and `python -m dy3dgs.data.synthetic.photometry`.
"""

from __future__ import annotations

from typing import Callable

import cv2
import numpy as np

from dy3dgs.data.synthetic.presets import SceneConfig
from dy3dgs.geometry import invert, so3_log

_SETTLE_S = 0.2  # an auto-exposure step is reached over about this long
_VELOCITY_STEP_S = 0.002  # central difference of the camera path for its velocity
_SAMPLE_SPACING_PX = 0.75  # sub-frames of the exposure at most this far apart in the image
_MAX_SAMPLES = 12


def _smoothstep(x: np.ndarray | float) -> np.ndarray | float:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


class CameraFaults:
    """The faults of `config` for a recording of `duration_s` seconds; deterministic from `seed` (every frame
    worker builds the same auto-exposure and white-balance history)."""

    def __init__(self, config: SceneConfig, duration_s: float, seed: int):
        self.config = config
        rng = np.random.default_rng([seed, 4])
        expected = config.exposure_steps_per_s * max(duration_s, 0.0)
        count = int(rng.poisson(expected)) if expected > 0 else 0
        self.step_times = np.sort(rng.uniform(0.0, duration_s, count))
        self.step_sizes = rng.normal(0.0, config.exposure_step, count)
        self.balance_steps = rng.normal(0.0, config.white_balance_drift, (count, 2))
        self.balance_phase = rng.uniform(0.0, 2 * np.pi, (2, 2))

    def channel_gains(self, t: float, exposure_gain: float) -> np.ndarray:
        """(3,) float32 R, G, B gains at time t (s): `exposure_gain` (the slow drift) times the auto-exposure
        steps, times the white balance of red and blue relative to green."""
        settled = _smoothstep((t - self.step_times) / _SETTLE_S)
        log_exposure = float(np.sum(self.step_sizes * settled))
        drift = self.config.white_balance_drift
        phase = self.balance_phase
        log_balance = drift * (0.6 * np.sin(2 * np.pi * 0.05 * t + phase[:, 0])
                               + 0.4 * np.sin(2 * np.pi * 0.13 * t + phase[:, 1]))
        log_balance = log_balance + (self.balance_steps * settled[:, None]).sum(axis=0)
        gain = exposure_gain * np.exp(log_exposure)
        return np.array([gain * np.exp(log_balance[0]), gain, gain * np.exp(log_balance[1])], np.float32)

    def apply(self, colour: np.ndarray, depth: np.ndarray, K: np.ndarray, pose_at: Callable[[float], np.ndarray],
              t: float, exposure_gain: float, rng: np.random.Generator) -> np.ndarray:
        """HxWx3 float32 radiance (about [0, 1]) and HxW float32 exact depth (m) of the frame at time t (s),
        K 3x3, `pose_at(t) -> 4x4 T_wc` -> HxWx3 uint8 RGB as the faulty camera records it. `rng` draws the
        sensor noise (one standard normal per pixel and channel, as the ideal camera's `sensor.expose`)."""
        cfg = self.config
        image = exposed_motion(colour, depth, K, pose_at, t, cfg.exposure_time_s, cfg.rolling_shutter_s)
        if cfg.lens_blur_px > 0:
            image = cv2.GaussianBlur(image, (0, 0), cfg.lens_blur_px, borderType=cv2.BORDER_REFLECT)
        if cfg.vignetting > 0:
            image = image * vignette(image.shape[0], image.shape[1], cfg.vignetting)[..., None]
        levels = image * (np.float32(255.0) * self.channel_gains(t, exposure_gain))
        if cfg.read_noise > 0 or cfg.shot_noise > 0:
            sigma = np.sqrt(np.float32(cfg.read_noise) ** 2 + np.float32(cfg.shot_noise) * np.maximum(levels, 0))
            levels += sigma * correlated_noise(rng, levels.shape, cfg.noise_grain_px)
        rgb = np.clip(np.rint(levels), 0, 255).astype(np.uint8)
        if cfg.jpeg_quality > 0:
            rgb = jpeg_roundtrip(rgb, cfg.jpeg_quality)
        return rgb


def camera_velocity(pose_at: Callable[[float], np.ndarray], t: float) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame velocity of the camera at time t: ((3,) m/s in camera axes, (3,) rad/s), from a central
    difference of `pose_at` (T_wc(t + d) ~ T_wc(t) exp(d [v, w]))."""
    h = _VELOCITY_STEP_S
    M = invert(pose_at(t - h)) @ pose_at(t + h)
    return M[:3, 3] / (2 * h), so3_log(M[:3, :3]) / (2 * h)


def exposed_motion(colour: np.ndarray, depth: np.ndarray, K: np.ndarray, pose_at: Callable[[float], np.ndarray],
                   t: float, exposure_time_s: float, rolling_shutter_s: float) -> np.ndarray:
    """HxWx3 float32: the frame as the open shutter (motion blur) and the row-by-row readout (rolling shutter)
    record it, from the rendered instant t (colour HxWx3, exact z-depth HxW metres)."""
    if exposure_time_s <= 0 and rolling_shutter_s <= 0:
        return colour
    h, w = depth.shape
    v_lin, omega = (a.astype(np.float32) for a in camera_velocity(pose_at, t))
    fx, fy, cx, cy = (np.float32(K[0, 0]), np.float32(K[1, 1]), np.float32(K[0, 2]), np.float32(K[1, 2]))
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    z = np.where(np.isfinite(depth) & (depth > 0), depth, np.float32(1e3)).astype(np.float32)
    X, Y = (u - cx) / fx * z, (v - cy) / fy * z
    # d/dt of the camera-frame point: -(w x X + v)
    dX = -(omega[1] * z - omega[2] * Y + v_lin[0])
    dY = -(omega[2] * X - omega[0] * z + v_lin[1])
    dZ = -(omega[0] * Y - omega[1] * X + v_lin[2])
    row_offset = (np.arange(h, dtype=np.float32) / max(h - 1, 1) - np.float32(0.5)) * np.float32(rolling_shutter_s)

    def warp_map(delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where the image at (per-row) time offset `delta` (H, 1) s samples the rendered instant."""
        Zt = np.maximum(z + delta * dZ, np.float32(1e-3))
        du = fx * (X + delta * dX) / Zt + cx - u
        dv = fy * (Y + delta * dY) / Zt + cy - v
        return u - du, v - dv

    half = np.float32(0.5 * max(exposure_time_s, 0.0))
    samples = 1
    if half > 0:
        u0, v0 = warp_map(np.full((h, 1), -half, np.float32))
        u1, v1 = warp_map(np.full((h, 1), half, np.float32))
        blur_px = float(np.sqrt((u1 - u0) ** 2 + (v1 - v0) ** 2).max())
        samples = int(np.clip(np.ceil(blur_px / _SAMPLE_SPACING_PX), 1, _MAX_SAMPLES))
    offsets = (np.arange(samples, dtype=np.float32) + np.float32(0.5)) / np.float32(samples) - np.float32(0.5)
    total = np.zeros_like(colour)
    for offset in offsets * np.float32(2 * half):
        map_u, map_v = warp_map(row_offset[:, None] + offset)
        total += cv2.remap(colour, map_u, map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    return total / np.float32(samples)


def vignette(height: int, width: int, strength: float) -> np.ndarray:
    """HxW float32 relative brightness 1 - strength * r^2, r = distance from the image centre over the
    half-diagonal (1 at the corners)."""
    v, u = np.mgrid[0:height, 0:width].astype(np.float32)
    r2 = ((u - (width - 1) / 2) ** 2 + (v - (height - 1) / 2) ** 2) / np.float32((width / 2) ** 2 + (height / 2) ** 2)
    return (1.0 - np.float32(strength) * r2).astype(np.float32)


def correlated_noise(rng: np.random.Generator, shape: tuple[int, ...], grain_px: float) -> np.ndarray:
    """Standard normal noise of `shape` (H, W, 3) float32, blurred over `grain_px` (Gaussian sigma) and
    rescaled to unit variance per pixel."""
    noise = rng.standard_normal(shape, dtype=np.float32)
    if grain_px <= 0:
        return noise
    radius = int(np.ceil(3 * grain_px))
    kernel = cv2.getGaussianKernel(2 * radius + 1, grain_px).astype(np.float32)
    blurred = cv2.sepFilter2D(noise, -1, kernel, kernel, borderType=cv2.BORDER_REFLECT)
    return blurred / np.float32(np.sum(kernel ** 2))  # the 2-D kernel's L2 norm is sum(k^2) for separable k


def jpeg_roundtrip(rgb: np.ndarray, quality: int) -> np.ndarray:
    """HxWx3 uint8 RGB compressed to JPEG at `quality` (1-100) and decoded again."""
    ok, data = cv2.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError("OpenCV could not encode a JPEG frame")
    return cv2.imdecode(data, cv2.IMREAD_COLOR)[..., ::-1].copy()
