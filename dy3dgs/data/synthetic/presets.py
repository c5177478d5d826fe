"""Named synthetic sequences and the knobs that vary them.

A preset fixes what moves and how the camera behaves; knobs (keyword arguments of `write_sequence`) override
any field of `SceneConfig`, so `write_sequence(out, "walking", people=1, camera_speed=2.0)` is one call.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

from dy3dgs.errors import ConfigError


@dataclass(frozen=True)
class SceneConfig:
    """Everything that defines a synthetic sequence besides the layout, the frame count and the seed."""

    description: str = ""
    frames: int = 300  # default length at `fps`
    fps: float = 30.0  # colour frame rate, Hz
    people: int = 0  # walkers crossing the view
    people_near_m: float = 1.2  # closest walking line, metres in front of the camera's rest position
    people_far_m: float = 3.0  # farthest walking line
    close_person: bool = False  # one extra walker very close to the camera (covers much of the view)
    balloon: bool = False  # a bouncing balloon close to the camera
    pushed_box: bool = False  # a large box pushed along the floor by a walker
    object_scale: float = 1.0  # size of every moving object (1 = people 1.75 m tall)
    object_speed: float = 1.0  # speed of every moving object (1 = walking at 0.6-1.0 m/s)
    camera_amplitude: float = 1.0  # handheld excursion (0.1 = nearly static camera)
    camera_speed: float = 1.0  # handheld motion speed (time scale)
    trajectory: str | None = None  # replay this TUM-format trajectory file instead of the handheld motion
    trajectory_scale: float = 1.0  # metres of room per metre of the replayed trajectory
    noise: float = 2.0  # ideal camera (camera_faults=False) only: noise std in 8-bit levels at mid grey
    exposure_drift: float = 0.04  # slow relative gain change of the exposure (0.04 = +-4 %)
    # a real camera's faults on the colour image (camera_faults.py; strengths measured against real frames in
    # results/synthetic/camera_faults.md); False = the ideal camera: exposure drift and `noise` only
    camera_faults: bool = True
    read_noise: float = 1.0  # sensor read noise, std in 8-bit levels (noise variance = read^2 + shot * level)
    shot_noise: float = 0.03  # photon noise, variance in levels per level of signal
    noise_grain_px: float = 0.7  # spatial correlation of the noise (Gaussian sigma, px), as demosaicing leaves it
    exposure_time_s: float = 0.012  # shutter open time: motion blur from the camera's motion (0 = none)
    rolling_shutter_s: float = 0.02  # top-to-bottom row readout time (0 = global shutter)
    lens_blur_px: float = 0.5  # lens softness, Gaussian sigma in pixels
    vignetting: float = 0.15  # brightness lost at the image corners (0.15: corners at 85 %)
    exposure_steps_per_s: float = 0.1  # auto-exposure steps per second (a Poisson process)
    exposure_step: float = 0.03  # standard deviation of one step's log gain
    white_balance_drift: float = 0.01  # red/blue gain drift relative to green (log gain std), also at each step
    jpeg_quality: int = 90  # JPEG compression of the colour image, 1-100 (0 = none)
    supersample: bool = True  # anti-alias object edges with 4 extra rays per edge pixel
    depth_range_m: float = 5.0  # depth sensor range; farther surfaces read 0 (TUM and Bonn layouts)
    depth_holes: bool = True  # Kinect-like holes at depth edges (projector shadows) and speckle dropouts


PRESETS: dict[str, SceneConfig] = {
    "walking": SceneConfig(
        description="three people walking across a furnished room, handheld camera (high dynamic)",
        people=3,
    ),
    "balloon": SceneConfig(
        description="a balloon bouncing close to the camera, one person behind it",
        balloon=True, people=1, people_near_m=2.6,
    ),
    "box": SceneConfig(
        description="a large box pushed along the floor by a person",
        pushed_box=True,
    ),
    "static_camera_person": SceneConfig(
        description="nearly static camera, a person close by covering much of the view",
        close_person=True, people=1, people_near_m=2.8, camera_amplitude=0.08,
    ),
    "static": SceneConfig(
        description="the furnished room with nothing moving (the control)",
    ),
}


_FAULT_STRENGTHS = ("read_noise", "shot_noise", "noise_grain_px", "exposure_time_s", "rolling_shutter_s",
                    "lens_blur_px", "vignetting", "exposure_steps_per_s", "exposure_step", "white_balance_drift")


def resolve(preset: str, **knobs) -> SceneConfig:
    """The preset's config with `knobs` applied; unknown presets or knobs fail with one line."""
    if preset not in PRESETS:
        raise ConfigError(f"unknown synthetic preset {preset!r}; presets are: {', '.join(PRESETS)}")
    known = {f.name for f in fields(SceneConfig)} - {"description"}
    unknown = sorted(set(knobs) - known)
    if unknown:
        raise ConfigError(f"unknown synthetic knob(s) {', '.join(unknown)}; knobs are: {', '.join(sorted(known))}")
    config = replace(PRESETS[preset], **knobs)
    if config.frames < 2:
        raise ConfigError(f"synthetic frames={config.frames} must be at least 2")
    if not (isinstance(config.jpeg_quality, int) and 0 <= config.jpeg_quality <= 100):
        raise ConfigError(f"synthetic jpeg_quality={config.jpeg_quality!r} must be an integer 1-100, or 0 for none")
    negative = [name for name in _FAULT_STRENGTHS if not getattr(config, name) >= 0]
    if negative:
        raise ConfigError(f"synthetic knob(s) {', '.join(f'{n}={getattr(config, n)!r}' for n in negative)} must be "
                          f">= 0 (0 turns that fault off)")
    if config.vignetting >= 1:
        raise ConfigError(f"synthetic vignetting={config.vignetting!r} must be below 1 (the share of brightness "
                          f"lost at the corners)")
    return config


def as_dict(config: SceneConfig) -> dict:
    return asdict(config)
