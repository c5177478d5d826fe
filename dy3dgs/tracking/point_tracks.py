"""Sparse point tracks chained through the dense flow, and the static 3D points they carry (the tracker's own map).

A track starts on a grid cell at a keyframe, moves each frame by the flow sampled (bilinearly) at its position,
and dies when it leaves the image or enters the dynamic mask. At keyframes its position is recorded as an
observation; a track seen in two keyframes with enough parallax is triangulated into a world point (or, with
depth, back-projected at birth). Those points and observations feed the local bundle adjustment and the `map`
depth (`render_point_depth`).
"""

from __future__ import annotations

import cv2
import numpy as np

from dy3dgs import kernels


class TrackSet:
    """Active tracks (positions at the processing resolution), their keyframe observations and 3D points."""

    def __init__(self, capacity: int = 4096) -> None:
        self.ids = np.zeros(0, dtype=np.int64)
        self.positions = np.zeros((0, 2), dtype=np.float64)
        self.xyz = np.full((capacity, 3), np.nan)
        self.anchor = np.full((capacity, 3), np.nan)  # xyz as a depth sensor measured it (RGB-D), for BA
        # the keyframe a track was first observed in (-1: not yet) and where: the longest baseline to triangulate
        # it from, kept after that keyframe's observations have left the bundle-adjustment window
        self.birth_keyframe = np.full(capacity, -1, dtype=np.int64)
        self.birth_uv = np.full((capacity, 2), np.nan)
        self.observations: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._next_id = 0

    def clear(self) -> None:
        """Forget every track, point and observation (re-initialisation)."""
        self.__init__(len(self.xyz))

    def __len__(self) -> int:
        return len(self.ids)

    def _grow(self, needed: int) -> None:
        if needed > len(self.xyz):
            extra = np.full((max(needed, 2 * len(self.xyz)) - len(self.xyz), 3), np.nan)
            self.xyz = np.concatenate([self.xyz, extra])
            self.anchor = np.concatenate([self.anchor, extra])
            self.birth_keyframe = np.concatenate([self.birth_keyframe, np.full(len(extra), -1, dtype=np.int64)])
            self.birth_uv = np.concatenate([self.birth_uv, extra[:, :2]])

    def spawn(self, height: int, width: int, cell_px: int, gray: np.ndarray | None = None,
              forbidden: np.ndarray | None = None, min_gradient: float = 8.0) -> np.ndarray:
        """Start one track in every `cell_px` grid cell that has none, at the strongest gradient of the cell when
        `gray` is given (textureless cells are skipped: flow there is unreliable). -> ids of the new tracks."""
        cells_y, cells_x = height // cell_px, width // cell_px
        occupied = np.zeros((cells_y, cells_x), dtype=bool)
        if len(self):
            cx = np.clip((self.positions[:, 0] // cell_px).astype(int), 0, cells_x - 1)
            cy = np.clip((self.positions[:, 1] // cell_px).astype(int), 0, cells_y - 1)
            occupied[cy, cx] = True
        if gray is not None:
            g = gray.astype(np.float32)
            grad = np.abs(cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)) + np.abs(cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3))
            grad = grad[: cells_y * cell_px, : cells_x * cell_px].reshape(cells_y, cell_px, cells_x, cell_px)
            grad = grad.transpose(0, 2, 1, 3).reshape(cells_y, cells_x, -1)
            best = grad.argmax(axis=2)
            strength = grad.max(axis=2)
            oy, ox = np.divmod(best, cell_px)
            free = ~occupied & (strength > min_gradient)
        else:
            oy = np.full((cells_y, cells_x), cell_px // 2)
            ox = oy.copy()
            free = ~occupied
        cy, cx = np.nonzero(free)
        pos = np.stack([cx * cell_px + ox[cy, cx], cy * cell_px + oy[cy, cx]], axis=1).astype(np.float64)
        if forbidden is not None and len(pos):
            keep = ~forbidden[pos[:, 1].astype(int), pos[:, 0].astype(int)]
            pos = pos[keep]
        new_ids = np.arange(self._next_id, self._next_id + len(pos))
        self._next_id += len(pos)
        self._grow(self._next_id)
        self.ids = np.concatenate([self.ids, new_ids])
        self.positions = np.concatenate([self.positions, pos])
        return new_ids

    def predict(self, flow: np.ndarray) -> np.ndarray:
        """(n, 2) where the HxWx2 flow takes the active tracks (bilinear), without moving them."""
        if not len(self):
            return self.positions.copy()
        mx = self.positions[:, 0].astype(np.float32).reshape(-1, 1)
        my = self.positions[:, 1].astype(np.float32).reshape(-1, 1)
        step = cv2.remap(flow, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).reshape(-1, 2)
        return self.positions + step

    def on_mask(self, mask: np.ndarray) -> np.ndarray:
        """(n,) bool: active tracks whose current position lies on a True pixel of the HxW mask."""
        h, w = mask.shape
        if not len(self):
            return np.zeros(0, bool)
        return mask[np.clip(np.rint(self.positions[:, 1]).astype(int), 0, h - 1),
                    np.clip(np.rint(self.positions[:, 0]).astype(int), 0, w - 1)]

    def advance(self, flow: np.ndarray, dynamic: np.ndarray | None, new_positions: np.ndarray | None = None) -> None:
        """Move every track by the HxWx2 flow at its position (or to the (n, 2) `new_positions` measured by a
        refinement, NaN = slipped); drop those leaving the image, slipped, or landing on (or starting from) a
        dynamic pixel."""
        if not len(self):
            return
        h, w = flow.shape[:2]
        mx = self.positions[:, 0].astype(np.float32).reshape(-1, 1)
        my = self.positions[:, 1].astype(np.float32).reshape(-1, 1)
        step = cv2.remap(flow, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).reshape(-1, 2)
        start_dynamic = np.zeros(len(self), dtype=bool)
        if dynamic is not None:
            start_dynamic = dynamic[np.clip(np.rint(my.ravel()).astype(int), 0, h - 1),
                                    np.clip(np.rint(mx.ravel()).astype(int), 0, w - 1)]
        new = self.positions + step if new_positions is None else new_positions
        keep = (new[:, 0] >= 0) & (new[:, 0] <= w - 1) & (new[:, 1] >= 0) & (new[:, 1] <= h - 1) & ~start_dynamic
        keep &= np.isfinite(new).all(axis=1)
        self.ids, self.positions = self.ids[keep], new[keep]

    def revive(self, ids: np.ndarray, positions: np.ndarray) -> None:
        """Make tracks `ids` (not active, with a 3D point) active again at the (n, 2) `positions`: a map point found
        again after an occlusion or a slip keeps its identity, its point and its observations."""
        if not len(ids):
            return
        self.ids = np.concatenate([self.ids, ids])
        self.positions = np.concatenate([self.positions, positions])

    def drop(self, keep: np.ndarray) -> None:
        """Keep only the active tracks flagged in the (n,) bool `keep`."""
        self.ids, self.positions = self.ids[keep], self.positions[keep]

    def observe(self, keyframe: int) -> None:
        """Record the active tracks' positions as the observations of keyframe `keyframe` (and as the birth
        observation of tracks seen for the first time)."""
        self.observations[keyframe] = (self.ids.copy(), self.positions.copy())
        newborn = self.birth_keyframe[self.ids] < 0
        self.birth_keyframe[self.ids[newborn]] = keyframe
        self.birth_uv[self.ids[newborn]] = self.positions[newborn]

    def forget_keyframe(self, keyframe: int) -> None:
        self.observations.pop(keyframe, None)

    def has_point(self, ids: np.ndarray) -> np.ndarray:
        return np.isfinite(self.xyz[ids, 0])

    def mapped(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ids, positions, world xyz) of the active tracks that carry a 3D point."""
        has = self.has_point(self.ids)
        return self.ids[has], self.positions[has], self.xyz[self.ids[has]]

    def world_points(self) -> np.ndarray:
        """(m, 3) every triangulated point still referenced by an active track or a kept keyframe, in increasing
        id order."""
        # a flag per id instead of np.unique over the concatenated ids (a hash and a sort, every frame): the
        # flagged rows come out in the same increasing order
        referenced = np.zeros(len(self.xyz), dtype=bool)
        referenced[self.ids] = True
        for ids, _ in self.observations.values():
            referenced[ids] = True
        return self.xyz[referenced & np.isfinite(self.xyz[:, 0])]


def render_point_depth(points_w: np.ndarray, T_wc: np.ndarray, K: np.ndarray, height: int, width: int,
                       splat_px: int) -> np.ndarray:
    """Depth image of (m, 3) world points seen from T_wc: HxW float32 metres, 0 = unknown. Each point covers a
    (2 splat_px + 1)^2 square; the nearest point wins (a z-buffer on inverse depth: `kernels.point_depth_image`)."""
    if len(points_w) == 0:
        return np.zeros((height, width), dtype=np.float32)
    return kernels.point_depth_image(np.ascontiguousarray(points_w, dtype=np.float64),
                                     np.ascontiguousarray(T_wc[:3, :3], dtype=np.float64),
                                     np.ascontiguousarray(T_wc[:3, 3], dtype=np.float64), float(K[0, 0]),
                                     float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), height, width, splat_px)
