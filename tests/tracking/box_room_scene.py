"""A tiny ray-cast scene for the tracker tests: a textured box room, a moving textured sphere (the "person"),
and a smooth handheld-like camera path. Renders rgb, depth, the true dynamic mask and the true pose, exactly
(no flow or depth noise beyond the rasterisation), in seconds at 320x240."""

from __future__ import annotations

import cv2
import numpy as np

from dy3dgs.geometry import so3_exp
from dy3dgs.types import Frame, Intrinsics

ROOM_LO = np.array([-2.2, -1.5, -1.0])
ROOM_HI = np.array([2.2, 1.5, 4.0])
# static furniture near the camera (centre, radius): the parallax that makes translation observable
PROPS = (((1.0, 0.6, 1.6), 0.35), ((-1.2, -0.7, 2.6), 0.45))


def _texture(seed: int, size: int = 512) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.zeros((size, size, 3), np.float32)
    for octave, weight in ((8, 0.5), (32, 0.3), (128, 0.2)):
        small = rng.random((octave, octave, 3)).astype(np.float32)
        img += weight * cv2.resize(small, (size, size), interpolation=cv2.INTER_CUBIC)
    return np.clip(img * 255, 0, 255).astype(np.uint8)


class BoxRoomScene:
    """Camera inside an axis-aligned room; `spheres` move along straight lines (centre0, velocity m/s, radius)."""

    def __init__(self, width=320, height=240, fps=30.0, spheres=((( -0.6, 0.2, 2.2), (0.5, 0.0, 0.0), 0.55),),
                 motion="handheld", seed=0):
        self.intrinsics = Intrinsics(fx=0.84 * width, fy=0.84 * width, cx=width / 2 - 0.5, cy=height / 2 - 0.5,
                                     width=width, height=height)
        self.fps, self.spheres, self.motion = fps, spheres, motion
        self.wall_tex = _texture(seed)
        self.sphere_tex = _texture(seed + 1, 256)

    def pose(self, t: float) -> np.ndarray:
        T = np.eye(4)
        if self.motion == "static":
            return T
        if self.motion == "turning":  # a camera on a tripod head: rotation only, no parallax to triangulate from
            T[:3, :3] = so3_exp(np.array([0.03 * np.sin(1.3 * t), 0.15 * np.sin(0.9 * t), 0.0]))
            return T
        T[:3, 3] = [0.35 * np.sin(0.9 * t), 0.12 * np.sin(1.7 * t + 0.3), 0.25 * np.sin(0.6 * t)]
        T[:3, :3] = so3_exp(np.array([0.06 * np.sin(1.1 * t), 0.12 * np.sin(0.8 * t + 0.5), 0.03 * np.sin(1.3 * t)]))
        return T

    def render(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """-> (rgb HxWx3 uint8, depth HxW float32 m, dynamic mask HxW bool, T_wc 4x4) at time t (s)."""
        K = self.intrinsics.K
        h, w = self.intrinsics.height, self.intrinsics.width
        T = self.pose(t)
        v, u = np.mgrid[0:h, 0:w].astype(np.float64)
        rays_c = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
        d = rays_c @ T[:3, :3].T
        o = T[:3, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            t_lo = (ROOM_LO - o) / d
            t_hi = (ROOM_HI - o) / d
        t_far = np.where(d > 0, t_hi, t_lo)
        axis = np.nanargmin(np.where(t_far > 0, t_far, np.inf), axis=-1)
        s = np.take_along_axis(t_far, axis[..., None], -1)[..., 0]
        p = o + d * s[..., None]
        a = np.where(axis == 0, p[..., 1], p[..., 0]) + 7.0 * axis
        b = np.where(axis == 2, p[..., 1], p[..., 2]) + 3.0 * axis
        rgb = self._lookup(self.wall_tex, a * 80.0, b * 80.0)
        dynamic = np.zeros((h, w), bool)
        movers = [(c, (0.0, 0.0, 0.0), r, False) for c, r in PROPS] + [(c, v, r, True) for c, v, r in self.spheres]
        for c0, vel, radius, moving in movers:
            c = np.asarray(c0) + np.asarray(vel) * t
            oc = o - c
            bq = (d * oc).sum(-1)
            cq = (oc * oc).sum() - radius**2
            aq = (d * d).sum(-1)
            disc = bq * bq - aq * cq
            hit = disc > 0
            s_hit = np.where(hit, (-bq - np.sqrt(np.maximum(disc, 0))) / aq, np.inf)
            closer = hit & (s_hit > 0) & (s_hit < s)
            if closer.any():
                q = o + d[closer] * s_hit[closer][:, None] - c
                lon = np.arctan2(q[:, 0], q[:, 2]) + (0.8 * t if moving else 0.0)
                lat = np.arcsin(np.clip(q[:, 1] / radius, -1, 1))
                rgb[closer] = self._lookup(self.sphere_tex, lon * 60.0, lat * 60.0)
                s = np.where(closer, s_hit, s)
                dynamic = np.where(closer, moving, dynamic)
        depth = (s * rays_c[..., 2]).astype(np.float32)
        return rgb, depth, dynamic, T

    @staticmethod
    def _lookup(tex: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        n = tex.shape[0]
        mx = np.mod(a, n).astype(np.float32)
        my = np.mod(b, n).astype(np.float32)
        return cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)

    def frames(self, count: int, with_depth: bool = True):
        """-> list of (Frame, true mask, true T_wc)."""
        out = []
        for i in range(count):
            t = i / self.fps
            rgb, depth, dynamic, T = self.render(t)
            out.append((Frame(i, t, rgb, depth if with_depth else None), dynamic, T))
        return out
