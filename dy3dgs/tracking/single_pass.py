"""Single-pass pose update (`pose=single_pass`, the paper's): one masked, robust solve per frame.

The static flow correspondences F~ = F * M_ds (flow restricted to pixels the mask keeps, with depth S_n) are
back-projected in frame t-1 and matched to their flow targets in frame t; PnP-RANSAC then a Huber-weighted
Gauss-Newton refinement give T_c1_c0. When the tracker hands over enough static map points with their
flow-chained tracks (`PoseInputs.map_points`), those are solved instead: the same flow, but accumulated since
the points' keyframe, so the solve is frame-to-map and its errors do not add up frame after frame.
"""

from __future__ import annotations

import numpy as np

from dy3dgs.errors import ConfigError
from dy3dgs.registry import register
from dy3dgs.tracking.pose_base import (MotionPrior, PoseEstimator, PoseInputs, PoseResult, flow_correspondences,
                                       solve_pnp_robust)


@register("pose", "single_pass")
class SinglePassPose(PoseEstimator):
    """One masked PnP-RANSAC + Huber refinement per frame.

    grid_step: pixel spacing of the sampled correspondences; max_points: at most this many go into the solve;
    ransac_px: RANSAC inlier reprojection threshold in pixels (processing resolution);
    ransac_iterations: RANSAC hypotheses; huber_px: Huber corner of the refinement in pixels;
    min_inliers, min_inlier_ratio: below either the solve is reported as failed (tracking loss candidate);
    min_map_points: map correspondences needed to solve against the map instead of the dense flow;
    map_ransac_px: RANSAC threshold for the map correspondences (chained flow drifts a little);
    motion_prior_px, motion_prior_rotation_px: the motion prior of the map solve (`pose_base.MotionPrior`, centred
    on the constant-velocity prediction), as the image motion (px at the processing resolution) of a change of
    translation at the map points' median depth, or of rotation, that costs as much as one point one pixel off;
    None = no prior on that part.
    """

    rounds = 1

    def __init__(self, grid_step: int = 4, max_points: int = 1200, ransac_px: float = 1.5,
                 ransac_iterations: int = 100, huber_px: float = 1.0, min_inliers: int = 40,
                 min_inlier_ratio: float = 0.25, min_map_points: int = 40, map_ransac_px: float = 2.0,
                 seed: int = 0, motion_prior_px: float | None = None,
                 motion_prior_rotation_px: float | None = None) -> None:
        if grid_step < 1 or max_points < 6:
            raise ConfigError(f"pose.grid_step={grid_step} must be >= 1 and pose.max_points={max_points} >= 6")
        if ransac_px <= 0 or huber_px <= 0:
            raise ConfigError(f"pose.ransac_px={ransac_px} and pose.huber_px={huber_px} must be > 0")
        self.grid_step, self.max_points = grid_step, max_points
        self.ransac_px, self.ransac_iterations, self.huber_px = ransac_px, ransac_iterations, huber_px
        self.min_inliers, self.min_inlier_ratio = min_inliers, min_inlier_ratio
        self.min_map_points, self.map_ransac_px = min_map_points, map_ransac_px
        for name, value in (("motion_prior_px", motion_prior_px), ("motion_prior_rotation_px", motion_prior_rotation_px)):
            if value is not None and not value > 0:
                raise ConfigError(f"pose.{name}={value} must be > 0 (or null for no prior)")
        self.motion_prior_px, self.motion_prior_rotation_px = motion_prior_px, motion_prior_rotation_px
        self._rng = np.random.default_rng(seed)

    def __call__(self, inputs: PoseInputs) -> PoseResult:
        prior = inputs.T_c1_c0_prior
        if inputs.map_points is not None and len(inputs.map_points) >= self.min_map_points:
            result = solve_pnp_robust(inputs.map_points, inputs.map_pixels, inputs.K, prior, self.map_ransac_px,
                                      self.ransac_iterations, self.min_inliers, self.min_inlier_ratio,
                                      self.huber_px, self.motion_prior(inputs))
            if result.ok:
                return result
        if inputs.depth0 is None:
            return PoseResult(prior.copy() if prior is not None else np.eye(4), 0.0, False, 0)
        points, pixels = flow_correspondences(inputs.flow, inputs.depth0, inputs.static, inputs.K,
                                              self.grid_step, self.max_points, self._rng)
        return solve_pnp_robust(points, pixels, inputs.K, prior, self.ransac_px, self.ransac_iterations,
                                self.min_inliers, self.min_inlier_ratio, self.huber_px)

    def motion_prior(self, inputs: PoseInputs) -> MotionPrior | None:
        """The map solve's prior, its sigmas from the options' pixels: a translation change t at depth z moves a
        pixel by about fx |t| / z, a rotation change w by fx |w|; None without options or a velocity to centre on."""
        if inputs.constant_velocity is None or (self.motion_prior_px is None and self.motion_prior_rotation_px is None):
            return None
        fx = float(inputs.K[0, 0])
        depth = np.median(inputs.map_points[:, 2])
        if not depth > 0:
            return None
        inf = float("inf")
        return MotionPrior(inputs.constant_velocity,
                           inf if self.motion_prior_px is None else self.motion_prior_px * float(depth) / fx,
                           inf if self.motion_prior_rotation_px is None else self.motion_prior_rotation_px / fx)
