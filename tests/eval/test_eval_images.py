"""PSNR and SSIM: known values, masks, and SSIM's defining properties."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dy3dgs.errors import Dy3dgsError
from dy3dgs.eval.images import psnr, ssim, ssim_map


def _image(seed=0, shape=(48, 64, 3)):
    rng = np.random.default_rng(seed)
    base = np.linspace(0, 200, shape[1])[None, :, None] + np.linspace(0, 40, shape[0])[:, None, None]
    return np.clip(base + rng.normal(0, 10, shape), 0, 255).astype(np.uint8)


def test_psnr_of_a_known_error():
    a = np.full((10, 10, 3), 100, np.uint8)
    b = a.copy()
    b[..., 0] += 10  # MSE = 100 / 3 over all channels
    assert psnr(a, b) == pytest.approx(10 * np.log10(255**2 / (100 / 3)))
    assert psnr(a, a) == math.inf
    floats = np.zeros((4, 4)), np.full((4, 4), 0.1)
    assert psnr(*floats) == pytest.approx(20.0)  # data_range 1: 10 log10(1 / 0.01)


def test_psnr_only_counts_masked_pixels():
    a = np.zeros((8, 8, 3), np.uint8)
    b = a.copy()
    b[:4] = 255  # top half wrong
    bottom = np.zeros((8, 8), bool)
    bottom[4:] = True
    assert psnr(a, b, bottom) == math.inf
    assert psnr(a, b, ~bottom) == pytest.approx(0.0)
    assert math.isnan(psnr(a, b, np.zeros((8, 8), bool)))


def test_ssim_identical_is_one_and_degrades_with_noise():
    img = _image()
    assert ssim(img, img) == pytest.approx(1.0, abs=1e-12)
    rng = np.random.default_rng(1)
    light = np.clip(img + rng.normal(0, 5, img.shape), 0, 255).astype(np.uint8)
    heavy = np.clip(img + rng.normal(0, 40, img.shape), 0, 255).astype(np.uint8)
    assert 1.0 > ssim(img, light) > ssim(img, heavy) > 0.0
    assert ssim(img, heavy) == pytest.approx(ssim(heavy, img))  # symmetric


def test_ssim_of_a_constant_offset_matches_the_luminance_term():
    # For b = a + d with constant d, variance and covariance terms cancel: SSIM = (2 mu (mu+d) + C1) /
    # (mu^2 + (mu+d)^2 + C1) everywhere.
    a = np.full((32, 32), 0.4)
    b = a + 0.1
    c1 = (0.01 * 1.0) ** 2
    expected = (2 * 0.4 * 0.5 + c1) / (0.4**2 + 0.5**2 + c1)
    assert ssim(a, b) == pytest.approx(expected, rel=1e-9)
    assert ssim_map(a, b).shape == (32, 32, 1)


def test_ssim_mask_and_shape_errors():
    img = _image(shape=(32, 32, 3))
    other = img.copy()
    other[:, 16:] = 0
    left = np.zeros((32, 32), bool)
    left[:, :8] = True  # far from the changed half (more than the 5-pixel window radius)
    assert ssim(img, other, left) == pytest.approx(1.0, abs=1e-9)
    assert ssim(img, other) < 0.9
    with pytest.raises(Dy3dgsError, match="differ in shape"):
        ssim(img, img[:16])
    with pytest.raises(Dy3dgsError, match="pixel mask"):
        psnr(img, img, np.ones((4, 4), bool))


def test_matches_scikit_image_on_a_real_frame():
    """Wang et al.'s SSIM as scikit-image computes it (Gaussian sigma 1.5, population covariance), which crops
    the 5-pixel border that our masked mean keeps: equal on the interior."""
    metrics = pytest.importorskip("skimage.metrics")
    import cv2

    from repo_testing import real_data

    frame = real_data("tum_frame", "1341846313.553992.png")

    a = cv2.cvtColor(cv2.imread(str(frame)), cv2.COLOR_BGR2RGB)
    b = np.clip(a + np.random.default_rng(0).normal(0, 12, a.shape), 0, 255).astype(np.uint8)
    reference = metrics.structural_similarity(a, b, channel_axis=2, gaussian_weights=True, sigma=1.5,
                                              use_sample_covariance=False, data_range=255)
    interior = np.zeros(a.shape[:2], bool)
    interior[5:-5, 5:-5] = True
    assert ssim(a, b, interior) == pytest.approx(reference, abs=1e-12)
    assert psnr(a, b) == pytest.approx(metrics.peak_signal_noise_ratio(a, b, data_range=255), abs=1e-9)
