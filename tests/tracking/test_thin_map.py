"""A thin map (a fast turn swept its points out of view) accepts new points at a smaller ray angle, and looks
for its old points (an occluder hid them) as well."""

import numpy as np

from dy3dgs.tracking.config import LocalMapConfig
from dy3dgs.tracking.local_map import LocalMap
from dy3dgs.tracking.track_refinement import TrackRefinementConfig
from dy3dgs.tracking.two_view import parallax_deg
from dy3dgs.types import Intrinsics

INTR = Intrinsics(fx=260.0, fy=260.0, cx=159.5, cy=119.5, width=320, height=240)
DEPTH_M = 2.0
BASELINE_M = 0.025  # sideways: rays at 2 m meet at ~0.7 deg, between thin_map_min_deg (0.5) and 1.0


def _map_with_unmapped_tracks(**config) -> tuple[LocalMap, np.ndarray, np.ndarray, np.ndarray]:
    """Tracks born at keyframe 0 (identity pose) on points 2 m away, now seen from a camera moved BASELINE_M to the
    right, each track at its point's true projection -> (map, track ids, the moved camera's T_wc, (n, 3) points)."""
    local_map = LocalMap(LocalMapConfig(**config), TrackRefinementConfig(full_resolution=False), INTR, True,
                         np.random.default_rng(0))
    tracks = local_map.tracks
    ids = tracks.spawn(240, 320, 16)
    uv = tracks.positions.copy()
    local_map.add_keyframe(0, np.eye(4), None)
    tracks.observe(0)
    X = np.column_stack([(uv[:, 0] - INTR.cx) / INTR.fx, (uv[:, 1] - INTR.cy) / INTR.fy, np.ones(len(uv))]) * DEPTH_M
    T_wc = np.eye(4)
    T_wc[0, 3] = BASELINE_M
    moved = X - T_wc[:3, 3]
    tracks.positions[:] = moved[:, :2] / moved[:, 2:] * [INTR.fx, INTR.fy] + [INTR.cx, INTR.cy]
    return local_map, ids, T_wc, X


def test_the_scene_sits_between_the_two_angles():
    _, _, T_wc, X = _map_with_unmapped_tracks(thin_map_below=0)
    angles = parallax_deg(X, np.linalg.inv(T_wc))
    assert 0.5 < angles.min() and angles.max() < 1.0


def test_a_healthy_map_keeps_the_one_degree_test():
    local_map, ids, T_wc, _ = _map_with_unmapped_tracks(thin_map_below=0)  # 0: never thin
    assert not local_map.thin
    local_map.triangulate_new(T_wc)
    assert not local_map.tracks.has_point(ids).any()


def test_a_thin_map_maps_the_same_tracks_at_their_true_depth():
    local_map, ids, T_wc, _ = _map_with_unmapped_tracks()  # the default, 400, is above the 300 tracks here
    assert local_map.thin
    local_map.triangulate_new(T_wc)
    mapped = local_map.tracks.has_point(ids)
    assert mapped.mean() > 0.9
    assert np.allclose(local_map.tracks.xyz[ids[mapped], 2], DEPTH_M, rtol=1e-3)


def test_tracks_beside_a_mover_keep_the_one_degree_test_while_the_map_is_thin():
    local_map, ids, T_wc, _ = _map_with_unmapped_tracks()
    movers = np.zeros((240, 320), bool)
    movers[:, :100] = True  # a person over the left third; the margin reaches 8 px further
    local_map.triangulate_new(T_wc, near_movers=LocalMap._near(movers, local_map.config.thin_map_mask_margin_px))
    x = local_map.tracks.positions[:, 0]
    mapped = local_map.tracks.has_point(ids)
    assert not mapped[x < 100 + 8].any()
    assert mapped[x > 100 + 9].mean() > 0.9


def test_the_map_stops_being_thin_once_it_holds_enough_points():
    local_map, ids, T_wc, _ = _map_with_unmapped_tracks()
    local_map.config.thin_map_below = len(ids) // 2  # thin until half the tracks are mapped
    assert local_map.thin
    local_map.triangulate_new(T_wc)
    assert not local_map.thin


def test_a_negative_threshold_or_angle_is_a_config_error_naming_the_setting():
    import pytest

    from dy3dgs.errors import ConfigError
    from dy3dgs.tracking.config import TrackerConfig

    with pytest.raises(ConfigError, match="thin_map_below=-1"):
        TrackerConfig.from_options(thin_map_below=-1)
    with pytest.raises(ConfigError, match="thin_map_mask_margin_px=-1"):
        TrackerConfig.from_options(thin_map_mask_margin_px=-1)
    with pytest.raises(ConfigError, match="thin_map_min_deg=0"):
        TrackerConfig.from_options(thin_map_below=100, thin_map_min_deg=0)


def _occluded_map(**config) -> tuple[LocalMap, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A textured wall 3 m away seen from keyframe 0; 450 tracks carry points, 70 do not yet; then a person hid 200
    of the mapped ones (their tracks died) and the camera moved 3.7 cm sideways, so that the unmapped tracks' rays
    meet at ~0.7 deg -> (map, moved camera T_wc, its image, ids of the dead tracks, ids of the unmapped ones)."""
    import cv2

    rng = np.random.default_rng(0)
    noise = rng.uniform(0, 255, (60, 80)).astype(np.float32)
    gray = np.clip(cv2.GaussianBlur(cv2.resize(noise, (320, 240), interpolation=cv2.INTER_CUBIC), (0, 0), 1.5),
                   0, 255).astype(np.uint8)
    local_map = LocalMap(LocalMapConfig(**config), TrackRefinementConfig(full_resolution=False), INTR, True,
                         np.random.default_rng(0))
    tracks = local_map.tracks
    ids = tracks.spawn(240, 320, 12)[:520]
    tracks.drop(np.arange(len(tracks)) < 520)
    uv = tracks.positions.copy()
    local_map.add_keyframe(0, np.eye(4), gray)
    tracks.observe(0)
    rays = np.column_stack([(uv[:, 0] - INTR.cx) / INTR.fx, (uv[:, 1] - INTR.cy) / INTR.fy, np.ones(len(uv))])
    tracks.xyz[ids[:450]] = rays[:450] * 3.0
    baseline = 0.037
    shift_px = baseline * INTR.fx / 3.0
    moved = cv2.warpAffine(gray, np.float32([[1, 0, -shift_px], [0, 1, 0]]), (320, 240),
                           borderMode=cv2.BORDER_REFLECT)
    T_wc = np.eye(4)
    T_wc[0, 3] = baseline
    tracks.positions[:] = uv - [shift_px, 0.0]
    dead = ids[:200]
    tracks.drop(~np.isin(tracks.ids, dead))
    return local_map, T_wc, moved, dead, ids[450:]


def test_a_map_thinned_by_an_occluder_gets_its_old_points_back_as_well_as_new_ones():
    local_map, T_wc, moved, dead, unmapped = _occluded_map()  # defaults: thin below 400, reacquire when thin
    assert 200 < local_map.mapped_count() < 400 and local_map.thin
    local_map.refill(T_wc, moved, None)
    assert np.isin(dead, local_map.tracks.ids).mean() > 0.8
    assert local_map.tracks.has_point(unmapped).mean() > 0.9


def test_without_reacquire_when_thin_the_old_points_stay_dead():
    local_map, T_wc, moved, dead, unmapped = _occluded_map(reacquire_when_thin=False)
    local_map.refill(T_wc, moved, None)  # 250 map points: above reacquire_below (200)
    assert not np.isin(dead, local_map.tracks.ids).any()
    assert local_map.tracks.has_point(unmapped).mean() > 0.9


def test_a_map_that_is_not_thin_neither_mints_nor_looks_for_old_points():
    local_map, T_wc, moved, dead, unmapped = _occluded_map(thin_map_below=0)
    local_map.refill(T_wc, moved, None)
    assert not np.isin(dead, local_map.tracks.ids).any()
    assert not local_map.tracks.has_point(unmapped).any()
