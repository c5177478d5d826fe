"""Map points whose tracks died (an occluder passed) are found again by projection + LK, keeping their identity."""

import cv2
import numpy as np

from dy3dgs.tracking.config import LocalMapConfig
from dy3dgs.tracking.local_map import LocalMap
from dy3dgs.tracking.track_refinement import TrackRefinementConfig
from dy3dgs.types import Intrinsics

INTR = Intrinsics(fx=260.0, fy=260.0, cx=159.5, cy=119.5, width=320, height=240)


def _textured(seed=0):
    rng = np.random.default_rng(seed)
    noise = rng.uniform(0, 255, (60, 80)).astype(np.float32)
    image = cv2.GaussianBlur(cv2.resize(noise, (320, 240), interpolation=cv2.INTER_CUBIC), (0, 0), 1.5)
    return np.clip(image, 0, 255).astype(np.uint8)


def _map_with_points(gray):
    local_map = LocalMap(LocalMapConfig(), TrackRefinementConfig(full_resolution=False), INTR, True,
                         np.random.default_rng(0))
    tracks = local_map.tracks
    ids = tracks.spawn(240, 320, 32)
    uv = tracks.positions.copy()
    rays = np.column_stack([(uv[:, 0] - INTR.cx) / INTR.fx, (uv[:, 1] - INTR.cy) / INTR.fy, np.ones(len(uv))])
    tracks.xyz[ids] = rays * 3.0
    local_map.add_keyframe(0, np.eye(4), gray)
    tracks.observe(0)
    return local_map, ids, uv


def test_points_whose_tracks_died_are_revived_where_they_project():
    gray = _textured()
    local_map, ids, uv = _map_with_points(gray)
    shift = np.float32([[1, 0, 2.0], [0, 1, 0.0]])
    moved = cv2.warpAffine(gray, shift, (320, 240), borderMode=cv2.BORDER_REFLECT)
    T_wc = np.eye(4)
    T_wc[0, 3] = -2.0 * 3.0 / INTR.fx  # the camera moved so that the points at 3 m shift by 2 px to the right
    local_map.tracks.drop(np.zeros(len(ids), bool))  # every track died (a person walked across the view)
    revived = local_map.reacquire_points(T_wc, moved, None)
    assert revived >= 0.8 * len(ids)
    back = dict(zip(local_map.tracks.ids.tolist(), local_map.tracks.positions))
    errors = [np.linalg.norm(back[i] - (uv[k] + [2.0, 0.0])) for k, i in enumerate(ids.tolist()) if i in back]
    assert np.median(errors) < 0.2


def test_points_on_forbidden_pixels_stay_dead_and_active_tracks_are_not_doubled():
    gray = _textured(1)
    local_map, ids, _ = _map_with_points(gray)
    keep = np.zeros(len(ids), bool)
    keep[0] = True
    local_map.tracks.drop(keep)  # one track alive, the rest died
    forbidden = np.ones((240, 320), bool)
    assert local_map.reacquire_points(np.eye(4), gray, forbidden) == 0
    revived = local_map.reacquire_points(np.eye(4), gray, None)
    assert revived == len(ids) - 1
    assert len(np.unique(local_map.tracks.ids)) == len(local_map.tracks.ids)
