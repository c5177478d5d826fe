"""Keyframe-anchored track refinement: drifted chained positions are pulled back to the true ones, slipped tracks
are flagged, and the processing/refinement pixel conventions agree."""

import cv2
import numpy as np

from dy3dgs.tracking.track_refinement import (TrackRefinementConfig, backward_check, exposure_gain,
                                              refine_from_reference, refinement_scale)
from dy3dgs.types import Intrinsics


def _textured(seed: int = 0, size=(240, 320)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    noise = rng.uniform(0, 255, (size[0] // 4, size[1] // 4)).astype(np.float32)
    return cv2.GaussianBlur(cv2.resize(noise, (size[1], size[0]), interpolation=cv2.INTER_CUBIC), (0, 0), 1.5)


def _shifted(image: np.ndarray, dx: float, dy: float) -> np.ndarray:
    """The image content moved by (dx, dy) pixels (sub-pixel, bilinear)."""
    M = np.float32([[1, 0, dx], [0, 1, dy]])
    return cv2.warpAffine(image, M, (image.shape[1], image.shape[0]), flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REFLECT)


def _grid(n: int = 6) -> np.ndarray:
    xs, ys = np.meshgrid(np.linspace(60, 260, n), np.linspace(50, 190, n))
    return np.stack([xs.ravel(), ys.ravel()], axis=1)


def test_drifted_tracks_are_pulled_back_to_the_true_motion():
    ref = _textured()
    dx, dy = 3.3, -1.7
    cur = _shifted(ref, dx, dy)
    uv_ref = _grid()
    truth = uv_ref + [dx, dy]
    chained = truth + [0.9, -0.6]  # a chained flow that wandered by about a pixel
    refined, slipped = refine_from_reference(np.clip(ref, 0, 255).astype(np.uint8),
                                             np.clip(cur, 0, 255).astype(np.uint8), uv_ref, chained, 1.0,
                                             TrackRefinementConfig())
    assert not slipped.any()
    assert np.abs(refined - truth).max() < 0.1
    assert np.abs(chained - truth).max() > 0.8  # the refinement did the work


def test_refinement_at_full_resolution_reports_processing_pixels():
    """Tracks live at the processing resolution; the images are twice as large: the answer comes back in
    processing pixels, under the pixel-centre convention of Intrinsics.resized."""
    ref_full = _textured(1, (480, 640))
    dx_full, dy_full = 4.0, 2.0
    cur_full = _shifted(ref_full, dx_full, dy_full)
    uv_ref = _grid()  # processing pixels (320x240)
    truth = uv_ref + [dx_full / 2, dy_full / 2]
    refined, slipped = refine_from_reference(np.clip(ref_full, 0, 255).astype(np.uint8),
                                             np.clip(cur_full, 0, 255).astype(np.uint8), uv_ref, truth + 0.4,
                                             2.0, TrackRefinementConfig())
    assert not slipped.any()
    assert np.abs(refined - truth).max() < 0.05


def test_a_frame_of_another_aspect_scales_rows_and_columns_apart():
    """A 16:9 frame (848x480) tracked at 320x240: columns scale by 2.65, rows by 2. One factor from the width put
    every refined track's row a third off (a 16:9 walking run went from 0.98 to 8.41 cm)."""
    proc = Intrinsics(fx=200.0, fy=200.0, cx=160.0, cy=120.0, width=320, height=240)
    assert refinement_scale((480, 640), proc) == 2.0  # one factor where the axes agree: the old arithmetic
    scale = refinement_scale((480, 848), proc)
    assert np.allclose(scale, [848 / 320, 2.0])
    ref_full = _textured(3, (480, 848))
    dx_full, dy_full = 5.3, 4.0
    cur_full = _shifted(ref_full, dx_full, dy_full)
    uv_ref = _grid()  # processing pixels
    truth = uv_ref + [dx_full / scale[0], dy_full / scale[1]]
    chained = truth + [0.4, -0.5]
    ref8, cur8 = (np.clip(x, 0, 255).astype(np.uint8) for x in (ref_full, cur_full))
    refined, slipped = refine_from_reference(ref8, cur8, uv_ref, chained, scale, TrackRefinementConfig())
    assert not slipped.any()
    assert np.abs(refined - truth).max() < 0.05
    # the forward-backward check measures its disagreement in processing pixels along each axis too
    assert not backward_check(ref8, cur8, uv_ref, refined, scale, TrackRefinementConfig()).any()


def test_a_track_far_from_its_measured_position_has_slipped():
    ref = np.clip(_textured(2), 0, 255).astype(np.uint8)
    cur = np.clip(_shifted(ref.astype(np.float32), 2.0, 0.0), 0, 255).astype(np.uint8)
    uv_ref = _grid(3)
    chained = uv_ref + [2.0, 0.0]
    chained[4] += [6.0, 0.0]  # this one was carried 6 px off by the chained flow (an occlusion edge)
    config = TrackRefinementConfig(max_correction_px=3.0)
    refined, slipped = refine_from_reference(ref, cur, uv_ref, chained, 1.0, config)
    assert slipped[4] and slipped.sum() == 1


def test_tracks_without_a_reference_keep_their_chained_position():
    ref = np.clip(_textured(3), 0, 255).astype(np.uint8)
    uv_ref = _grid(2)
    uv_ref[0] = np.nan  # born after the keyframe: nothing to measure against
    chained = uv_ref.copy()
    chained[0] = [100.0, 100.0]
    refined, slipped = refine_from_reference(ref, ref, uv_ref, chained, 1.0, TrackRefinementConfig())
    assert np.array_equal(refined[0], [100.0, 100.0]) and not slipped[0]


def _occluded_pair():
    """A textured reference, and the current image moved by (2, 0) px with one grid track's neighbourhood painted
    over by a foreign texture (an occluder): LK converges there to a spot some 7 px off, which the backward solve
    disowns."""
    ref = np.clip(_textured(4), 0, 255).astype(np.uint8)
    cur = np.clip(_shifted(ref.astype(np.float32), 2.0, 0.0), 0, 255).astype(np.uint8)
    uv_ref = _grid(3)
    u, v = (uv_ref[4] + [2.0, 0.0]).astype(int)
    cur[v - 12:v + 13, u - 12:u + 13] = np.clip(_textured(9), 0, 255).astype(np.uint8)[:25, :25]
    return ref, cur, uv_ref, uv_ref + [2.0, 0.0]


def test_the_backward_check_can_be_left_for_the_keyframe():
    ref, cur, uv_ref, chained = _occluded_pair()
    config = TrackRefinementConfig(max_correction_px=10.0)  # so that only the backward check can see the occluder
    _, slipped_checked = refine_from_reference(ref, cur, uv_ref, chained, 1.0, config)
    refined, slipped_unchecked = refine_from_reference(ref, cur, uv_ref, chained, 1.0, config, backward=False)
    assert slipped_checked[4] and slipped_checked.sum() == 1
    assert not slipped_unchecked[4]  # without the check the occluded track passes ...
    failed = backward_check(ref, cur, uv_ref, refined, 1.0, config)
    assert failed[4] and failed.sum() == 1  # ... and the keyframe's own check catches it


def test_an_exposure_step_since_the_keyframe_is_undone_before_lk():
    """Auto exposure brightened the current frame by 15 % since the keyframe. LK assumes constant brightness and
    reads the gain as motion along the edges; the refinement first scales the frame back to the keyframe's
    exposure (the median patch ratio at the tracks), so the tracks land where they belong and none is dropped."""
    ref = np.clip(_textured(5) * 0.7 + 30, 0, 255)
    dx, dy = 2.2, 1.4
    cur = np.clip(_shifted(ref, dx, dy) * 1.15, 0, 255).astype(np.uint8)
    ref = ref.astype(np.uint8)
    uv_ref = _grid(12)  # 144 tracks: the gain needs at least 100 patches
    truth = uv_ref + [dx, dy]
    p0, p1 = (x.astype(np.float32).reshape(-1, 1, 2) for x in (uv_ref, truth))
    assert abs(exposure_gain(ref, cur, p0, p1) - 1.15) < 0.02
    on = TrackRefinementConfig()
    off = TrackRefinementConfig(exposure_tolerance=None)
    refined, slipped = refine_from_reference(ref, cur, uv_ref, truth + [0.5, -0.4], 1.0, on)
    assert not slipped.any() and np.abs(refined - truth).max() < 0.2  # 8-bit rounding of the scaled frame
    blind, blind_slipped = refine_from_reference(ref, cur, uv_ref, truth + [0.5, -0.4], 1.0, off)
    kept = ~blind_slipped
    error_blind = np.abs(blind[kept] - truth[kept]).max() if kept.any() else np.inf
    assert blind_slipped.any() or error_blind > 2 * np.abs(refined - truth).max()
    # the forward-backward check compares like with like as well
    assert not backward_check(ref, cur, uv_ref, refined, 1.0, on).any()
    # within the tolerance the frame is left as it is (no change where the exposure holds)
    same = np.clip(_shifted(ref.astype(np.float32), dx, dy), 0, 255).astype(np.uint8)
    assert abs(exposure_gain(ref, same, p0, p1) - 1.0) < 0.02
