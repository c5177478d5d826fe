"""The mapping settings file matches the Mapper's signature, and static views are rendered, saved and scored."""

import dataclasses
from pathlib import Path

import cv2
import numpy as np
import pytest
from omegaconf import OmegaConf

import map_scene_helpers as scene
from dy3dgs import registry
from dy3dgs.errors import ConfigError
from dy3dgs.mapping.mapper import Mapper, MappingSettings
from dy3dgs.mapping.views import HEADER_PX, StaticView, held_out_indices, mask_overlay, save_view, score_static_views

REPO = Path(__file__).resolve().parents[2]


def test_mapping_yaml_lists_every_mapper_option_with_its_default():
    cfg = OmegaConf.to_container(OmegaConf.load(REPO / "conf" / "mapping" / "default.yaml"))
    assert cfg.pop("enabled") is True  # read by the pipeline, not the mapper
    options = {f.name: f.default for f in dataclasses.fields(MappingSettings)}
    assert set(cfg) == set(options)
    for key, default in options.items():
        value = cfg[key]
        assert (list(value) if isinstance(value, list) else value) == (
            list(default) if isinstance(default, tuple) else default), key


def test_an_unknown_or_bad_mapping_option_is_one_config_error():
    with pytest.raises(ConfigError, match="no option 'iteration'"):
        Mapper(scene.intrinsics(), registry.build("renderer", "cpu"), registry.build("loss", "paper"),
               iteration=3, torch_threads=None)
    with pytest.raises(ConfigError, match="mapping.resolution"):
        MappingSettings(resolution=[4])


def test_loss_yamls_build():
    for name in ("paper", "uniform", "static_only", "no_depth"):
        cfg = OmegaConf.to_container(OmegaConf.load(REPO / "conf" / "loss" / f"{name}.yaml"))
        assert cfg["name"] == name
        registry.build("loss", cfg)


def test_static_views_are_scored_on_static_pixels_and_saved(tmp_path):
    K = scene.intrinsics()
    mapper = Mapper(K, registry.build("renderer", "cpu"), registry.build("loss", "paper"), concurrent=False,
                    resolution=[32, 24], iterations=10, torch_threads=None, mask_dilate_px_measured_depth=None)
    for kf in scene.keyframes(2, K, moving_object=True):
        mapper.add_keyframe(kf)
    mapper.finish()
    views = []
    for kf in scene.keyframes(2, K, moving_object=True):
        views.append(StaticView(kf.index, kf.T_wc, kf.rgb, ~kf.dynamic_mask))
    scores = score_static_views(mapper, views, K, out_dir=tmp_path)
    assert len(scores.per_view) == 2 and 15 < scores.psnr_static < 60 and 0 < scores.ssim_static <= 1
    saved = cv2.imread(str(tmp_path / "kf_000000.png"))
    assert saved.shape == (HEADER_PX + K.height, 3 * K.width, 3)  # labelled render | input | mask over input
    # scoring the moving object's pixels too makes it worse: the map does not contain it
    with_object = score_static_views(mapper, [StaticView(v.index, v.T_wc, v.rgb, np.ones_like(v.static))
                                              for v in views], K)
    assert with_object.psnr_static < scores.psnr_static - 1.0


def test_every_mapping_preset_composes_into_valid_settings():
    from hydra import compose, initialize_config_dir

    for preset in sorted(p.stem for p in (REPO / "conf" / "mapping").glob("*.yaml")):
        with initialize_config_dir(config_dir=str(REPO / "conf"), version_base=None):
            cfg = compose(config_name="config", overrides=[f"mapping={preset}"])
        settings = OmegaConf.to_container(cfg.mapping, resolve=True)
        settings.pop("enabled")
        MappingSettings(**settings)


def test_held_out_views_are_non_keyframes_spread_over_the_run():
    picks = held_out_indices(100, range(0, 100, 10), 9)
    assert len(picks) == 9 and not set(picks) & set(range(0, 100, 10)) and 0 not in picks
    assert picks[0] < 15 and picks[-1] > 85  # spread, not the first nine
    assert held_out_indices(5, [0, 2], 10) == [1, 3, 4]
    assert held_out_indices(5, range(5), 3) == []


def test_mask_overlay_tints_the_mask_outlines_it_and_leaves_the_rest(tmp_path):
    image = np.full((60, 80, 3), 100, np.uint8)
    mask = np.zeros((60, 80), bool)
    mask[20:40, 30:50] = True
    out = mask_overlay(image, mask)
    inside = out[30, 40].astype(int)
    assert inside[0] > 150 and inside[1] < 100  # red tint
    assert (out[5, 5] == 100).all()  # untouched away from the mask
    assert tuple(out[20, 40]) == (255, 230, 0)  # the outline on the mask's rim
    path = save_view(tmp_path / "v.png", image, image, ~mask, labels=("render", "input", "mask"))
    saved = cv2.imread(str(path))[..., ::-1]
    assert saved.shape == (HEADER_PX + 60, 240, 3)
    assert saved[:HEADER_PX].max() == 255 and (saved[:HEADER_PX] < 40).mean() > 0.5  # white text on dark strip
