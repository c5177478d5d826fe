"""The tracker's settings, one typed section per job (conf/tracking/default.yaml keeps them flat on the command
line: `tracking.ba_window=6`; `TrackerConfig.from_options` sorts each key into its section)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

from dy3dgs.errors import ConfigError
from dy3dgs.tracking.track_refinement import TrackRefinementConfig


@dataclass
class FrontEndConfig:
    """The per-frame pose solve (`tracker.py`).

    process_width, process_height: front-end resolution (height None keeps the aspect ratio); cell_px: one point
    track per cell of this size; ego_guess: 'ransac' | 'constant_velocity', the motion the masks judge against;
    ego_ransac_px: its inlier threshold (px) on the dense flow; ego_map_ransac_px, ego_map_ransac_px_measured: the
    same on the map tracks, monocular and with measured depth (sensor or network); ego_tight_refit: 'rgbd' |
    'always' | 'never', re-fit the chosen guess on what it explains to a quarter of that
    (`pose_base.refine_pose_tight`; measured a gain with sensor depth, mixed monocular); pose_mask_dilate_px: the dynamic mask is grown by this many px before
    the pose solve (flow bleeds across moving boundaries); use_map_tracks: solve against the static map points with
    their tracks (frame-to-map; off = frame-to-frame dense flow); max_rotation_deg, max_step_factor: a larger
    rotation, or a translation this many times the recent median, is a tracking failure; splat_px: half-size of a
    map point's square in the map depth; render_fill_below, render_fill_tolerance: the Gaussian map's render fills
    the map depth where the points cover less of the view than this, scaled to the points and only when it agrees
    with them (MAD of the log depth ratio); point_fill_levels: holes up to ~2**levels px from a map point are
    interpolated (0 = off); rolling_shutter_s: the camera's top-to-bottom readout time (s), 0 = global shutter
    (`rolling_shutter.py`); rolling_shutter_estimate: 'auto' (default) | 'sensor' | 'always' | 'pose' | 'never', instead
    solve each frame's bending (the rotation over its readout) with its pose from the map tracks, and unbend
    keyframe observations in bundle adjustment with it (`rolling_shutter.refine_pose_bending`; needs no readout
    time): 'sensor' with a depth sensor's depth only, where it gains on nearly every scene; monocular, a bending the
    keyframes share can bend the map instead, and with the depth network it loses on the smooth paths; 'pose'
    solves every frame's bending for its own pose only and leaves bundle adjustment unbent; 'auto' is 'sensor'
    with a depth sensor, 'pose' on the tracker's own map depth (monocular) and 'never' with a depth network
    (results/rolling_shutter_notes.md); a given `rolling_shutter_s` takes its place; rolling_shutter_prior_rad:
    the least width of that solve's zero-mean prior on the bending (rad; its width is the recent steps' median
    rotation); rolling_shutter_significance: the fit's gain, in residual variances, a bending needs to be kept
    (null: 16 where keyframes hand it to bundle adjustment, 64 in 'pose');
    mask_colour_band_px, mask_colour_iterations: the dynamic mask carried into each frame has the pixels within
    this many processing px of its boundary re-labelled by the frame's colours, this many times
    (`masks/colour_refine.py`; 0 = off)."""

    process_width: int = 320
    process_height: int | None = 240
    cell_px: int = 8
    ego_guess: str = "ransac"
    ego_ransac_px: float = 1.0
    ego_map_ransac_px: float = 2.0
    ego_map_ransac_px_measured: float = 1.0
    ego_tight_refit: str = "rgbd"
    pose_mask_dilate_px: int = 4
    use_map_tracks: bool = True
    max_rotation_deg: float = 20.0
    max_step_factor: float = 6.0
    splat_px: int = 2
    render_fill_below: float = 0.0
    render_fill_tolerance: float = 0.05
    point_fill_levels: int = 4
    rolling_shutter_s: float = 0.0
    rolling_shutter_estimate: str = "auto"
    rolling_shutter_prior_rad: float = 1e-4
    rolling_shutter_significance: float | None = None
    mask_colour_band_px: int = 3
    mask_colour_iterations: int = 2


@dataclass
class LocalMapConfig:
    """Keyframes, the point map and its bundle adjustment (`local_map.py`).

    keyframe_every: frames between keyframes (>= 1); min_map_points: fewer tracked map points trigger an early
    keyframe (and, monocular, below a quarter of it, a re-initialisation); ba_window: keyframes in the local bundle
    adjustment (>= 2); bundle_adjustment: run it at all; ba_iterations, ba_max_points, ba_huber_px: its budget and
    robust-loss corner (px); ba_anchor_px_per_m: RGB-D prior pulling points to their sensor depth (px per metre);
    ba_fixed_monocular: keyframes held fixed at the old end of a monocular window (2 fixes the scale gauge);
    ba_birth_anchors: also hold fixed, with their observations, the older keyframes where the window's points were
    first seen (ties each window to the older map);
    triangulation_min_deg: smallest triangulation angle of a new monocular point; triangulate_every_frame: also
    triangulate unmapped tracks at every frame, not only at keyframes; reacquire_below: monocular, when fewer map
    points than this are tracked, points whose tracks died (an occluder passed) are looked for again (0 = off);
    reacquire_when_thin: look for them also while the map is thin (`thin_map_below`; `LocalMap.refill`);
    thin_map_below, thin_map_min_deg: monocular, while fewer map points than thin_map_below are tracked (0 = never),
    unmapped tracks are triangulated at every frame with thin_map_min_deg as their smallest angle (a fast turn
    sweeps the map out of view faster than keyframe-time triangulation at triangulation_min_deg refills it;
    `LocalMap.thin`); thin_map_mask_margin_px: tracks within this many processing px of the grown dynamic mask keep
    triangulation_min_deg while the map is thin (a mover's parallax passes the smaller angle first; null: no such test)."""

    keyframe_every: int = 10
    min_map_points: int = 80
    ba_window: int = 7
    bundle_adjustment: bool = True
    ba_iterations: int = 10
    ba_max_points: int = 1200
    ba_huber_px: float = 1.5
    ba_anchor_px_per_m: float = 50.0
    ba_fixed_monocular: int = 2
    ba_birth_anchors: bool = True
    triangulation_min_deg: float = 1.0
    triangulate_every_frame: bool = False
    reacquire_below: int = 200
    reacquire_when_thin: bool = True
    thin_map_below: int = 400
    thin_map_min_deg: float = 0.5
    thin_map_mask_margin_px: int | None = 8


@dataclass
class InitialisationConfig:
    """Monocular two-view initialisation and relocalisation (`initialisation.py`).

    init_min_flow_px, init_min_parallax_deg: the two-view initialisation waits for this median track motion (px)
    and triangulation angle (deg); init_motion_px: drop new points off their track by more than this in a frame in
    between (movers along their epipolar line; 0 = off); init_still_after, init_still_px, init_turn_px: after this
    many frames without a two-view start, a camera whose tracks moved less than init_still_px (px, median), or
    that a pure rotation explains to init_turn_px, starts the map from unit-depth points instead (0 = never);
    init_rotation_ratio: no two-view start while a pure rotation explains the tracks to this fraction of their
    median motion (or to init_turn_px); init_max_direction_spread_deg: no two-view start while halves of its
    tracks disagree on the translation direction by more than this (degrees; None = no test);
    init_restart_below: the reference keyframe is replaced by the current frame when fewer of its tracks are
    left (0 = never); reinit_after: consecutive lost frames before the map is rebuilt."""

    init_min_flow_px: float = 6.0
    init_min_parallax_deg: float = 1.0
    init_max_direction_spread_deg: float | None = 45.0
    init_restart_below: int = 150
    init_motion_px: float = 0.0
    init_still_after: int = 60
    init_still_px: float = 1.5
    init_turn_px: float = 0.15
    init_rotation_ratio: float = 0.01
    reinit_after: int = 3


@dataclass
class TrackerConfig:
    """Every tracker setting; seed: the RNG seed of point subsets and RANSAC thinning."""

    front_end: FrontEndConfig = field(default_factory=FrontEndConfig)
    local_map: LocalMapConfig = field(default_factory=LocalMapConfig)
    initialisation: InitialisationConfig = field(default_factory=InitialisationConfig)
    track_refinement: TrackRefinementConfig = field(default_factory=TrackRefinementConfig)
    seed: int = 0

    @classmethod
    def from_options(cls, **options: Any) -> "TrackerConfig":
        """Flat options (the keys of conf/tracking/default.yaml) -> TrackerConfig; an unknown key is a ConfigError
        naming it and the file that lists the known ones."""
        config = cls()
        sections = (config.front_end, config.local_map, config.initialisation)
        owner = {f.name: section for section in sections for f in fields(section)}
        for key, value in options.items():
            if key == "seed":
                config.seed = int(value)
            elif key == "track_refinement":
                config.track_refinement = TrackRefinementConfig(**(value or {}))
            elif key in owner:
                setattr(owner[key], key, value)
            else:
                raise ConfigError(f"tracking.{key} is not a tracker setting; see conf/tracking/default.yaml for "
                                  "the known ones")
        config.validate()
        return config

    def validate(self) -> None:
        fe, lm = self.front_end, self.local_map
        if lm.thin_map_mask_margin_px is not None and lm.thin_map_mask_margin_px < 0:
            raise ConfigError(f"tracking.thin_map_mask_margin_px={lm.thin_map_mask_margin_px} must be >= 0 (pixels)")
        if lm.thin_map_below < 0 or not lm.thin_map_min_deg > 0:
            raise ConfigError(f"tracking.thin_map_below={lm.thin_map_below} must be >= 0 (0 = off) and "
                              f"tracking.thin_map_min_deg={lm.thin_map_min_deg} > 0 (degrees)")
        if lm.ba_window < 2:
            raise ConfigError(f"tracking.ba_window={lm.ba_window} must be >= 2 keyframes (7 by default)")
        if fe.process_width < 16 or (fe.process_height is not None and fe.process_height < 16):
            raise ConfigError(f"tracking.process_width/height={fe.process_width}x{fe.process_height} must be "
                              ">= 16 px")
        if fe.ego_guess not in ("ransac", "constant_velocity"):
            raise ConfigError(f"tracking.ego_guess={fe.ego_guess!r} must be 'ransac' or 'constant_velocity'")
        if fe.ego_tight_refit not in ("rgbd", "always", "never"):
            raise ConfigError(f"tracking.ego_tight_refit={fe.ego_tight_refit!r} must be 'rgbd', 'always' or 'never'")
        if fe.rolling_shutter_estimate not in ("auto", "sensor", "always", "pose", "never"):
            raise ConfigError(f"tracking.rolling_shutter_estimate={fe.rolling_shutter_estimate!r} must be 'auto', "
                              f"'sensor' (with a depth sensor's depth only), 'always', 'pose' (the frames' poses only) "
                              f"or 'never'")
        if fe.rolling_shutter_significance is not None and not fe.rolling_shutter_significance >= 0:
            raise ConfigError(f"tracking.rolling_shutter_significance={fe.rolling_shutter_significance} must be >= 0 "
                              f"(residual variances) or null")
        if fe.rolling_shutter_estimate in ("always", "pose") and fe.rolling_shutter_s > 0:
            raise ConfigError(f"tracking.rolling_shutter_estimate={fe.rolling_shutter_estimate} solves the bending "
                              f"itself: leave tracking.rolling_shutter_s={fe.rolling_shutter_s} at 0, or set the "
                              f"estimate to 'never'")
        if fe.rolling_shutter_prior_rad <= 0:
            raise ConfigError(f"tracking.rolling_shutter_prior_rad={fe.rolling_shutter_prior_rad} must be > 0 (rad)")
