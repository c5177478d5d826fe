"""Iterative pose update (`pose=iterative`, DytanVO-style): alternate pose estimation and re-segmentation.

The tracker runs `rounds` rounds per frame; in round r it re-segments with the ego flow of the previous round's
pose at a mask threshold `threshold_scale(r)` that decreases geometrically from `start_scale` to `end_scale`
(strict at first, while the pose is rough, then finer), and re-solves the pose on the new static pixels starting
from the previous round's pose. Each round is a real mask + pose solve, so its cost grows with `rounds`.
"""

from __future__ import annotations

from dy3dgs.errors import ConfigError
from dy3dgs.registry import register
from dy3dgs.tracking.single_pass import SinglePassPose


@register("pose", "iterative")
class IterativePose(SinglePassPose):
    """N rounds of (re-segment, re-solve) with a decreasing mask-threshold schedule.

    rounds: number of alternations (>= 1; 1 is the single pass);
    start_scale, end_scale: mask threshold multiplier of the first and last round (start >= end > 0);
    the remaining options are the per-round solver's (see pose=single_pass).
    """

    def __init__(self, rounds: int = 3, start_scale: float = 2.0, end_scale: float = 1.0, grid_step: int = 4,
                 max_points: int = 1200, ransac_px: float = 1.5, ransac_iterations: int = 100,
                 huber_px: float = 1.0, min_inliers: int = 40, min_inlier_ratio: float = 0.25,
                 min_map_points: int = 40, map_ransac_px: float = 2.0, seed: int = 0,
                 motion_prior_px: float | None = None, motion_prior_rotation_px: float | None = None) -> None:
        if rounds < 1:
            raise ConfigError(f"pose.rounds={rounds} must be >= 1")
        if not start_scale >= end_scale > 0:
            raise ConfigError(f"pose.start_scale={start_scale} must be >= pose.end_scale={end_scale} > 0")
        super().__init__(grid_step, max_points, ransac_px, ransac_iterations, huber_px, min_inliers,
                         min_inlier_ratio, min_map_points, map_ransac_px, seed, motion_prior_px,
                         motion_prior_rotation_px)
        self.rounds = rounds
        self.start_scale, self.end_scale = start_scale, end_scale

    def threshold_scale(self, round_index: int) -> float:
        if self.rounds == 1:
            return self.end_scale
        fraction = min(round_index, self.rounds - 1) / (self.rounds - 1)
        return float(self.start_scale * (self.end_scale / self.start_scale) ** fraction)
