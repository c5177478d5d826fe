"""A real camera's faults in the generator: only the colour image changes, each fault does what it says, the
ideal camera is still there (camera_faults=false), the cache tells the two apart, and the photometry measures
see the faults."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dy3dgs.cli import main as cli_main
from dy3dgs.data.synthetic import camera_faults as cf
from dy3dgs.data.synthetic import sensor, write
from dy3dgs.data.synthetic import write_sequence
from dy3dgs.data.synthetic.photometry import edge_width, measure, noise_sigma
from dy3dgs.data.synthetic.presets import resolve
from dy3dgs.data.synthetic.recording import Recording
from dy3dgs.data.synthetic.render import render
from dy3dgs.errors import ConfigError

K = np.array([[500.0, 0, 159.5], [0, 500.0, 119.5], [0, 0, 1]])


def _ideal_frame(recording: Recording, index: int):
    """Frame `index` rebuilt by hand the way the ideal camera makes it: render, expose, Kinect depth."""
    Ki, t = recording.intrinsics, float(recording.times[index])
    result = render(recording.scene.primitives_at(t), recording.pose(t), Ki.K, Ki.width, Ki.height,
                    recording.scene.textures, recording.config.supersample)
    rng = np.random.default_rng([recording.seed, 2, index])
    gain = sensor.exposure_gain(t, recording.config.exposure_drift, recording.exposure_phase)
    rgb = sensor.expose(result.colour, gain, recording.config.noise, rng)
    depth = sensor.kinect_depth(result.depth, Ki.fx, rng, recording.config.depth_range_m)
    return rgb, depth


def test_faults_touch_only_the_colour_image_and_off_is_the_ideal_camera():
    ideal = Recording(resolve("walking", camera_faults=False), "tum", 40, 5)
    faulty = Recording(resolve("walking"), "tum", 40, 5)
    assert faulty.config.camera_faults and faulty.faults is not None and ideal.faults is None
    a, b = ideal.frame(21), faulty.frame(21)
    rgb, depth = _ideal_frame(ideal, 21)
    np.testing.assert_array_equal(a.rgb, rgb)
    np.testing.assert_array_equal(a.depth, depth)
    # ground truth: the same depth (sensor and exact), mask and pose
    np.testing.assert_array_equal(a.depth, b.depth)
    np.testing.assert_array_equal(a.depth_exact, b.depth_exact)
    np.testing.assert_array_equal(a.mask, b.mask)
    np.testing.assert_array_equal(a.T_wc, b.T_wc)
    assert np.abs(a.rgb.astype(int) - b.rgb.astype(int)).mean() > 2
    # the same scene, not another one: the faulty image is close to the ideal one on average
    assert abs(float(a.rgb.mean()) - float(b.rgb.mean())) < 15


def test_the_cache_key_holds_the_fault_settings(tmp_path):
    on = write_sequence(tmp_path, "static", "tum", frames=2, seed=0, workers=1)
    off = write_sequence(tmp_path, "static", "tum", frames=2, seed=0, workers=1, camera_faults=False)
    softer = write_sequence(tmp_path, "static", "tum", frames=2, seed=0, workers=1, jpeg_quality=50)
    assert len({on, off, softer}) == 3
    marker = json.loads((on / write.MARKER).read_text())
    assert marker["config"]["camera_faults"] is True and marker["config"]["jpeg_quality"] == 90
    assert write_sequence(tmp_path, "static", "tum", frames=2, seed=0, workers=1, jpeg_quality=50) == softer


def test_the_synth_command_sets_knobs(tmp_path, capsys):
    assert cli_main(["synth", "static", "--out", str(tmp_path), "--frames", "2", "--set", "camera_faults=false",
                     "--set", "jpeg_quality=0"]) == 0
    folder = capsys.readouterr().out.strip()
    config = json.loads((tmp_path / folder.split("/")[-1] / write.MARKER).read_text())["config"]
    assert config["camera_faults"] is False and config["jpeg_quality"] == 0
    assert cli_main(["synth", "static", "--out", str(tmp_path), "--set", "exposure_time_s=-1"]) == 2
    assert "exposure_time_s=-1 must be >= 0" in capsys.readouterr().err


@pytest.mark.parametrize("knobs, message", [
    ({"jpeg_quality": 101}, "jpeg_quality=101"), ({"jpeg_quality": 2.5}, "jpeg_quality=2.5"),
    ({"read_noise": -1.0}, "read_noise=-1.0"), ({"vignetting": 1.0}, "vignetting=1.0 must be below 1"),
])
def test_bad_fault_knobs_fail_with_one_line(knobs, message):
    with pytest.raises(ConfigError, match=message.replace(".", r"\.")):
        resolve("static", **knobs)


def _still(t: float) -> np.ndarray:
    return np.eye(4)


def _panning(rate_rad_s: float):
    """pose_at(t) of a camera turning about its y axis (image content moves horizontally)."""
    def pose_at(t: float) -> np.ndarray:
        a = rate_rad_s * t
        T = np.eye(4)
        T[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
        return T
    return pose_at


def _bars(h: int = 240, w: int = 320) -> np.ndarray:
    colour = np.full((h, w, 3), 0.2, np.float32)
    colour[:, (np.arange(w) // 20) % 2 == 1] = 0.8  # vertical bars, sharp edges every 20 px
    return colour


def test_motion_blur_grows_with_the_exposure_and_rolling_shutter_skews_a_pan():
    colour, depth = _bars(), np.full((240, 320), 2.0, np.float32)
    pan = _panning(1.0)  # 1 rad/s: 500 px/s at f = 500
    np.testing.assert_allclose(cf.exposed_motion(colour, depth, K, _still, 0.0, 0.02, 0.03), colour, atol=1e-5)  # still
    # a box blur of L px rises from 10 % to 90 % over 0.8 L: 8 and 12 ms of exposure blur 4 and 6 px
    widths = [edge_width(255 * cf.exposed_motion(colour, depth, K, pan, 0.0, e, 0.0)[..., 0]) for e in (0, 8e-3, 12e-3)]
    assert widths[0] < 1.0 and widths[1] == pytest.approx(3.2, abs=0.5) and widths[2] == pytest.approx(4.8, abs=0.5)
    skewed = cf.exposed_motion(colour, depth, K, pan, 0.0, 0.0, 0.02)  # top row 10 ms early: 5 px the other way
    top, bottom = skewed[0, :, 0], skewed[-1, :, 0]
    shift = int(np.argmin([np.abs(np.roll(top, s) - bottom).sum() for s in range(-15, 16)])) - 15
    assert abs(abs(shift) - 10) <= 1  # rows 0 and H-1 are 20 ms apart: 10 px at 500 px/s
    np.testing.assert_allclose(skewed[120, :, 0], colour[120, :, 0], atol=0.05)  # the middle row: the instant


def test_vignetting_darkens_the_corners_by_its_strength():
    v = cf.vignette(240, 320, 0.15)
    assert v[120, 160] == pytest.approx(1.0, abs=1e-3) and v[0, 0] == pytest.approx(0.85, abs=0.01)


def test_noise_grows_with_the_signal_and_keeps_its_variance_when_correlated():
    rng = np.random.default_rng(0)
    unit = cf.correlated_noise(rng, (200, 200, 3), 0.7)
    assert unit.std() == pytest.approx(1.0, rel=0.05)
    assert noise_sigma(unit[..., 0] * 4 + 128) < 0.8 * noise_sigma(rng.standard_normal((200, 200)) * 4 + 128)
    config = resolve("static", vignetting=0.0, jpeg_quality=0, lens_blur_px=0.0, noise_grain_px=0.0)
    faults = cf.CameraFaults(config, 1.0, 0)
    flat = np.full((200, 200), 1.0, np.float32)
    sigmas = []
    for level in (0.1, 0.8):
        rgb = faults.apply(np.repeat((level * flat)[..., None], 3, axis=2), flat, K, _still, 0.0, 1.0,
                           np.random.default_rng(1))
        sigmas.append(rgb[..., 1].astype(float).std())
    expected = [np.sqrt(config.read_noise ** 2 + config.shot_noise * 255 * level) for level in (0.1, 0.8)]
    assert sigmas == pytest.approx(expected, rel=0.1) and sigmas[1] > 1.5 * sigmas[0]


def test_auto_exposure_steps_settle_and_white_balance_drifts():
    config = resolve("static", exposure_steps_per_s=2.0, exposure_step=0.1)
    faults = cf.CameraFaults(config, 10.0, 3)
    times = faults.step_times
    assert len(times) > 5
    gaps = np.diff(np.concatenate([[-1.0], times, [11.0]]))
    alone = int(np.flatnonzero((gaps[:-1] > 0.25) & (gaps[1:] > 0.25))[0])  # a step no other one overlaps
    t0, size = float(times[alone]), float(faults.step_sizes[alone])
    before, after = faults.channel_gains(t0 - 1e-3, 1.0), faults.channel_gains(t0 + 0.2, 1.0)
    assert np.log(after[1] / before[1]) == pytest.approx(size, abs=1e-6)
    halfway = faults.channel_gains(t0 + 0.1, 1.0)
    assert np.log(halfway[1] / before[1]) == pytest.approx(size / 2, abs=1e-6)  # settling, not a jump
    still = cf.CameraFaults(resolve("static", exposure_steps_per_s=0.0), 10.0, 3)
    gains = np.array([still.channel_gains(t, 1.0) for t in np.linspace(0, 10, 50)])
    assert np.allclose(gains[:, 1], 1.0)  # no steps: green follows the exposure drift alone
    assert 0.002 < np.log(gains[:, 0]).std() < 0.03  # red/blue drift at about white_balance_drift


def test_jpeg_quality_zero_means_no_compression():
    config = resolve("static", jpeg_quality=0, read_noise=0.0, shot_noise=0.0, vignetting=0.0, lens_blur_px=0.0,
                     white_balance_drift=0.0, exposure_steps_per_s=0.0)
    colour = _bars(48, 64)
    rgb = cf.CameraFaults(config, 1.0, 0).apply(colour, np.ones((48, 64), np.float32), K, _still, 0.0, 1.0,
                                                np.random.default_rng(0))
    assert set(np.unique(rgb)) == {51, 204}  # 0.2 and 0.8 of 255, exactly: nothing else touched the pixels
    lossy = cf.jpeg_roundtrip(rgb, 30)
    assert len(np.unique(lossy)) > 2


def test_photometry_sees_the_faults():
    ideal = Recording(resolve("static", camera_faults=False), "tum", 4, 0)
    faulty = Recording(resolve("static"), "tum", 4, 0)
    a = measure(ideal.frame(i).rgb for i in range(3))
    b = measure(faulty.frame(i).rgb for i in range(3))
    assert b.edge_width_px > a.edge_width_px  # lens softness and motion blur
    assert b.vignetting_ratio < a.vignetting_ratio
