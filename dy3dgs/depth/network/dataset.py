"""Training and validation frames for the depth network, rendered by our own generator (`dy3dgs/data/synthetic`).

Training views (`render_training_views`): for each generator seed a scene is built from a randomly chosen preset
with randomised knobs (how many people, how near, how large; `scene_variant`), so that textures, furniture
placement and movers differ from seed to seed; it is then rendered directly at the network's low resolution
from `views` camera poses: half on the seed's own handheld path (the viewpoint of our sequences), half anywhere
in the room (camera height 0.5-2.0 m, looking at a random point, rolled by up to 10 degrees), each at a random
time so the movers stand elsewhere. Photometric variety stands in for lighting the renderer keeps fixed (its
lamp): exposure gain, tone curve, white balance, a brightness gradient across the view, vignetting, lens blur,
sensor noise and JPEG, drawn per view (`photometric_variant`). Nothing here changes what the generator writes for
its own sequences: the scene and render functions are only called.

Validation views (`render_validation_views`) are the real test distribution: frames of the five presets'
sequences, through the TUM layout's camera with its faults (`Recording.frame`, 640x480), brought to the
network's resolution as the tracker brings a frame to its processing resolution (area averaging); their exact
depth is the target.

A set is cached as one compressed .npz: rgb (N, H, W, 3) uint8, depth (N, H, W) float32 metres (z-depth, > 0),
seed (N,) int, plus the parameters it was made with (so a stale cache is detected, `load_or_render`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from dy3dgs.data.synthetic.camera_faults import correlated_noise, jpeg_roundtrip, vignette
from dy3dgs.data.synthetic.motion import look_at
from dy3dgs.data.synthetic.presets import PRESETS, SceneConfig, resolve
from dy3dgs.data.synthetic.recording import LAYOUT_INTRINSICS, Recording
from dy3dgs.data.synthetic.render import camera_rays, render
from dy3dgs.data.synthetic.scene import ROOM_HI, ROOM_LO, build_scene
from dy3dgs.geometry import so3_exp

# Generator seeds the tracker's tables report (0-2) and tune on (10, 11): never trained on.
RESERVED_SEEDS = frozenset({0, 1, 2, 10, 11})
# Views whose median depth is below this (the camera inside furniture or against a wall) are re-drawn.
MIN_MEDIAN_DEPTH_M = 0.5


def scene_variant(seed: int) -> tuple[str, dict]:
    """(preset name, knobs) of the training scene for generator `seed`: a preset and randomised knobs."""
    rng = np.random.default_rng([seed, 7001])
    preset = str(rng.choice(sorted(PRESETS)))
    knobs = {
        "people": int(rng.integers(0, 5)),
        "people_near_m": float(rng.uniform(0.8, 2.0)),
        "people_far_m": float(rng.uniform(2.4, 4.2)),
        "close_person": bool(rng.random() < 0.25),
        "balloon": bool(rng.random() < 0.25) or preset == "balloon",
        "pushed_box": bool(rng.random() < 0.25) or preset == "box",
        "object_scale": float(rng.uniform(0.85, 1.15)),
    }
    return preset, knobs


def _intrinsics(width: int, height: int):
    return LAYOUT_INTRINSICS["tum"].resized(width, height)


def _random_pose(rng: np.random.Generator) -> np.ndarray:
    """A camera pose anywhere in the open part of the room: 4x4 T_wc (OpenCV axes, world z up)."""
    position = np.array([rng.uniform(-2.2, 2.2), rng.uniform(-2.7, 0.6), rng.uniform(0.5, 2.0)])
    while True:
        target = np.array([rng.uniform(ROOM_LO[0] + 0.3, ROOM_HI[0] - 0.3), rng.uniform(-1.5, ROOM_HI[1]),
                           rng.uniform(0.2, 1.9)])
        forward = target - position
        # look roughly level or down, never straight up/down (look_at needs a horizontal component)
        if np.linalg.norm(forward[:2]) > 1.0:
            break
    T = np.eye(4)
    roll = np.radians(rng.uniform(-10.0, 10.0))
    T[:3, :3] = look_at(position, target) @ so3_exp(np.array([0.0, 0.0, roll]))
    T[:3, 3] = position
    return T


@dataclass(frozen=True)
class Photometry:
    """One view's photometric variant (see `photometric_variant`)."""

    gain: float
    gamma: float
    white_balance: tuple[float, float, float]
    gradient: tuple[float, float]
    vignetting: float
    blur_px: float
    noise_levels: float
    jpeg_quality: int


def photometric_variant(rng: np.random.Generator) -> Photometry:
    """Random exposure, tone curve, white balance, lighting gradient and camera faults of one view."""
    return Photometry(
        gain=float(np.exp(rng.uniform(np.log(0.55), np.log(1.6)))),
        gamma=float(rng.uniform(0.8, 1.25)),
        white_balance=tuple(float(g) for g in np.exp(rng.normal(0.0, 0.06, 3))),
        gradient=(float(rng.uniform(-0.35, 0.35)), float(rng.uniform(-0.35, 0.35))),
        vignetting=float(rng.uniform(0.0, 0.3)),
        blur_px=float(rng.uniform(0.0, 0.8)),
        noise_levels=float(rng.uniform(0.5, 4.0)),
        jpeg_quality=int(rng.choice([0, 70, 85, 95])),
    )


def expose_view(colour: np.ndarray, look: Photometry, rng: np.random.Generator) -> np.ndarray:
    """HxWx3 float32 linear radiance -> HxWx3 uint8 through the view's photometry `look`."""
    h, w = colour.shape[:2]
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    light = 1.0 + look.gradient[0] * (u / w - 0.5) + look.gradient[1] * (v / h - 0.5)
    image = colour * light[..., None] * vignette(h, w, look.vignetting)[..., None]
    if look.blur_px > 0.05:
        image = cv2.GaussianBlur(image, (0, 0), look.blur_px, borderType=cv2.BORDER_REFLECT)
    image = np.clip(image * np.asarray(look.white_balance, np.float32) * np.float32(look.gain), 0, None)
    image = np.power(np.clip(image, 0, 1.2), np.float32(look.gamma))
    levels = image * np.float32(255.0) + np.float32(look.noise_levels) * correlated_noise(rng, image.shape, 0.5)
    rgb = np.clip(np.rint(levels), 0, 255).astype(np.uint8)
    return jpeg_roundtrip(rgb, look.jpeg_quality) if look.jpeg_quality > 0 else rgb


def render_seed_views(seed: int, views: int, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """`views` training views of generator `seed` -> (rgb (views, H, W, 3) uint8, depth (views, H, W) float32 m)."""
    if seed in RESERVED_SEEDS:
        raise ValueError(f"generator seed {seed} is reserved for the tracker's tables; train on other seeds")
    preset, knobs = scene_variant(seed)
    config: SceneConfig = resolve(preset, **knobs)
    scene = build_scene(config, seed)
    rng = np.random.default_rng([seed, 7002])
    K = _intrinsics(width, height)
    rays = camera_rays(K.K, width, height)
    rgbs, depths = [], []
    attempts = 0
    while len(rgbs) < views and attempts < 4 * views:
        attempts += 1
        t = float(rng.uniform(0.0, 20.0))
        T_wc = scene.camera.pose(t) if len(rgbs) % 2 == 0 else _random_pose(rng)
        result = render(scene.primitives_at(t), T_wc, K.K, width, height, scene.textures, True, rays)
        depth = result.depth
        if not np.isfinite(depth).all() or float(np.median(depth)) < MIN_MEDIAN_DEPTH_M:
            continue
        rgbs.append(expose_view(result.colour, photometric_variant(rng), rng))
        depths.append(depth.astype(np.float32))
    return np.stack(rgbs), np.stack(depths)


def render_training_views(seeds: list[int], views: int, width: int, height: int,
                          progress: bool = False) -> dict[str, np.ndarray]:
    """Every seed's views -> {"rgb": (N, H, W, 3) uint8, "depth": (N, H, W) float32, "seed": (N,) int64}."""
    rgb, depth, seed_of = [], [], []
    for i, seed in enumerate(seeds):
        r, d = render_seed_views(seed, views, width, height)
        rgb.append(r)
        depth.append(d)
        seed_of.append(np.full(len(r), seed, np.int64))
        if progress and (i + 1) % 10 == 0:
            print(f"  rendered seeds {i + 1}/{len(seeds)}", flush=True)
    return {"rgb": np.concatenate(rgb), "depth": np.concatenate(depth), "seed": np.concatenate(seed_of)}


def downsize_frame(rgb: np.ndarray, depth: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """A full-resolution frame to the network's resolution: rgb by area averaging (as the tracker downsizes),
    depth by nearest neighbour (no mixed depths across edges; 0 = unknown stays 0)."""
    small = cv2.resize(rgb, (width, height), interpolation=cv2.INTER_AREA)
    return small, cv2.resize(depth, (width, height), interpolation=cv2.INTER_NEAREST)


def render_validation_views(seeds: list[int], frames_per_sequence: int, width: int, height: int,
                            sequence_frames: int = 300) -> dict[str, np.ndarray]:
    """Frames of each preset's sequence for each seed, through the TUM layout's faulty camera, downsized
    -> {"rgb", "depth" (exact z-depth), "seed", "preset" (index into sorted PRESETS)}."""
    rgb, depth, seed_of, preset_of = [], [], [], []
    names = sorted(PRESETS)
    for seed in seeds:
        for p, preset in enumerate(names):
            recording = Recording(resolve(preset, frames=sequence_frames), "tum", sequence_frames, seed)
            picks = np.linspace(0, sequence_frames - 1, frames_per_sequence + 2)[1:-1].round().astype(int)
            for index in picks:
                frame = recording.frame(int(index))
                r, d = downsize_frame(frame.rgb, frame.depth_exact, width, height)
                rgb.append(r)
                depth.append(d.astype(np.float32))
                seed_of.append(seed)
                preset_of.append(p)
    return {"rgb": np.stack(rgb), "depth": np.stack(depth), "seed": np.array(seed_of, np.int64),
            "preset": np.array(preset_of, np.int64)}


def load_or_render(path: Path, params: dict, make) -> dict[str, np.ndarray]:
    """The cached set at `path` when it was made with `params`, else `make()` written there first."""
    path = Path(path)
    key = json.dumps(params, sort_keys=True)
    if path.exists():
        with np.load(path) as cached:
            if str(cached["params"]) == key:
                return {k: cached[k] for k in cached.files if k != "params"}
    data = make()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, params=np.array(key), **data)
    tmp.replace(path)
    return data
