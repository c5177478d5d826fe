"""The mapper on a tiny analytic scene: the loss goes down, sync mode is deterministic, NaNs are recovered from,
the concurrent worker finishes and agrees with the sync mode, map depth is served, pose updates move the map."""

import threading
import time

import numpy as np
import pytest
import torch

import map_scene_helpers as scene
from dy3dgs import registry
from dy3dgs.mapping.mapper import Mapper

# torch_threads=None: tests must not change the process-wide thread count under other tests; the 6 px default
# growth of masks over measured depth would cover most of a 32x24 view, so these maps grow every mask by 1 px
SMALL = dict(resolution=[32, 24], iterations=8, window=4, views_per_iteration=2, past_views=1, seed=0,
             torch_threads=None, mask_dilate_px_measured_depth=None)


@pytest.fixture(scope="module")
def renderer():
    return registry.build("renderer", "cpu")


def _mapper(renderer, loss="paper", **overrides):
    return Mapper(scene.intrinsics(), renderer, registry.build("loss", loss), **{**SMALL, "concurrent": False,
                                                                                   **overrides})


def _run(mapper, count=4, **kw):
    for kf in scene.keyframes(count, **kw):
        mapper.add_keyframe(kf)
    return mapper.finish()


def test_optimisation_decreases_the_loss(renderer):
    mapper = _mapper(renderer, iterations=25, init_opacity=0.2)  # faint seeds: the first render is far off
    summary = _run(mapper, count=1)
    assert summary.keyframes == 1 and summary.gaussians > 100
    first, last = mapper.loss_history[0], mapper.loss_history[-1]
    assert last < 0.6 * first


def test_map_renders_the_scene_and_serves_depth(renderer):
    mapper = _mapper(renderer)
    K = scene.intrinsics()
    assert mapper.render_depth(np.eye(4), K) is None  # nothing mapped yet
    _run(mapper, count=3)
    depth = mapper.render_depth(scene.camera_pose(1), K)
    assert depth.shape == (K.height, K.width) and depth.dtype == np.float32
    inner = depth[4:-4, 4:-4]
    assert np.median(inner) == pytest.approx(scene.WALL_Z, rel=0.05)
    rgb, _, alpha = mapper.render(scene.camera_pose(1), K)
    truth, _, _ = scene.render_truth(K, scene.camera_pose(1), None)
    assert rgb.dtype == np.uint8 and alpha[4:-4, 4:-4].mean() > 0.9
    assert np.abs(rgb[4:-4, 4:-4].astype(float) - truth[4:-4, 4:-4]).mean() < 20


def test_sync_mode_is_deterministic(renderer):
    a, b = _mapper(renderer), _mapper(renderer)
    _run(a, moving_object=True)
    _run(b, moving_object=True)
    assert len(a.gaussians) == len(b.gaussians)
    assert torch.equal(a.gaussians.means, b.gaussians.means)
    assert a.loss_history == b.loss_history


class _NaNOnce:
    """The paper loss, except that call number `at` returns NaN."""

    def __init__(self, at):
        self.inner, self.calls, self.at = registry.build("loss", "paper"), 0, at

    def __call__(self, *args):
        self.calls += 1
        loss, parts = self.inner(*args)
        return (loss * float("nan"), parts) if self.calls == self.at else (loss, parts)


def test_nan_loss_is_caught_rolled_back_and_the_learning_rate_lowered(renderer):
    mapper = Mapper(scene.intrinsics(), renderer, _NaNOnce(at=5), concurrent=False, **SMALL)
    lr_before = mapper.gaussians.lrs["means"]
    summary = _run(mapper, count=2)
    assert summary.nan_recoveries == 1
    assert mapper.gaussians.lrs["means"] == pytest.approx(0.5 * lr_before)
    assert mapper.gaussians.all_finite() and np.isfinite(mapper.loss_history).all()
    assert len(mapper.loss_history) == 2 * SMALL["iterations"] - 1  # the bad step was skipped, not applied


def test_concurrent_mode_finishes_and_matches_sync_loosely(renderer):
    sync = _mapper(renderer)
    _run(sync, count=4)
    conc = _mapper(renderer, concurrent=True)
    K = scene.intrinsics()
    depths, stop = [], threading.Event()

    def tracker_reads():  # the tracking thread asks for map depth while the worker optimises
        while not stop.is_set():
            d = conc.render_depth(scene.camera_pose(0), K)
            if d is not None:
                depths.append(d)

    reader = threading.Thread(target=tracker_reads)
    reader.start()
    try:
        summary = _run(conc, count=4)
    finally:
        stop.set()
        reader.join()
    assert summary.keyframes == 4 and summary.mapping_ms_per_kf > 0
    assert 1 <= summary.optimised_keyframes <= 4  # a backlog is coalesced, the newest is always optimised
    assert sync.finish().optimised_keyframes == 4
    assert abs(summary.gaussians - len(sync.gaussians)) <= 0.2 * len(sync.gaussians)
    assert depths and all(np.isfinite(d).all() for d in depths)
    truth, _, _ = scene.render_truth(K, scene.camera_pose(2), None)
    errors = []
    for mapper in (sync, conc):
        render, _, _ = mapper.render(scene.camera_pose(2), K)
        errors.append(np.abs(render[4:-4, 4:-4].astype(float) - truth[4:-4, 4:-4]).mean())
    assert max(errors) < 25 and abs(errors[0] - errors[1]) < 10


def test_pose_update_moves_the_keyframe_and_its_gaussians(renderer):
    mapper = _mapper(renderer, iterations=0)
    _run(mapper, count=2)
    anchored = (mapper.gaussians.anchor == 1).numpy()
    before = mapper.gaussians.means.detach().numpy().copy()
    new_pose = scene.camera_pose(1)
    new_pose[1, 3] += 0.2
    mapper.update_poses({1: new_pose})
    after = mapper.gaussians.means.detach().numpy()
    assert np.allclose(after[anchored] - before[anchored], [0, 0.2, 0], atol=1e-6)
    assert np.array_equal(after[~anchored], before[~anchored])
    assert np.allclose(mapper.keyframe_poses()[1], new_pose)


def test_worker_failure_surfaces_in_the_caller(renderer):
    class Broken:
        def __call__(self, *args):
            raise ValueError("boom")

    mapper = Mapper(scene.intrinsics(), renderer, Broken(), concurrent=True, **SMALL)
    for kf in scene.keyframes(1):
        mapper.add_keyframe(kf)
    with pytest.raises(RuntimeError, match="boom"):
        mapper.finish()


def _near_object(mapper):
    """How many Gaussians sit at the moving square's depth (it is the only thing nearer than the wall)."""
    z = mapper.gaussians.means[:, 2].detach().numpy()
    return int((np.abs(z - scene.OBJECT_Z) < 0.3).sum())


def test_dynamic_pixels_grow_no_gaussians_with_the_paper_loss_but_do_with_the_mask_blind_one(renderer):
    aware = _mapper(renderer, iterations=0)
    _run(aware, count=3, moving_object=True)
    assert _near_object(aware) == 0
    blind = _mapper(renderer, loss="uniform", iterations=0)
    assert not blind.dynamic_aware
    _run(blind, count=3, moving_object=True)
    assert _near_object(blind) > 20


def test_seeding_dynamic_pixels_flags_them_and_pruning_removes_them(renderer):
    mapper = _mapper(renderer, iterations=2, seed_dynamic=True)
    _run(mapper, count=2, moving_object=True)
    assert mapper.prune_counts["born_dynamic"] > 20
    assert _near_object(mapper) == 0 and not mapper.gaussians.born_dynamic.any()


def test_the_dynamic_mask_is_grown_by_the_dilation_at_mapping_resolution(renderer):
    K = scene.intrinsics()
    kf = scene.keyframes(1, K, moving_object=True)[0]
    plain = _mapper(renderer, iterations=0, resolution=None, mask_dilate_px=0)
    grown = _mapper(renderer, iterations=0, resolution=None, mask_dilate_px=1)
    plain.add_keyframe(kf)
    grown.add_keyframe(kf)
    exact, dilated = plain._views[0].dynamic_np, grown._views[0].dynamic_np
    assert np.array_equal(exact, kf.dynamic_mask)
    assert dilated[exact].all() and dilated.sum() > exact.sum()
    assert len(grown.gaussians) < len(plain.gaussians)  # the rim is not seeded
    # a measured depth grows it by mask_dilate_px_measured_depth instead; the tracker's map depth does not
    import dataclasses

    wider = {}
    for measured in (True, False):
        mapper = _mapper(renderer, iterations=0, resolution=None, mask_dilate_px=1, mask_dilate_px_measured_depth=2)
        mapper.add_keyframe(dataclasses.replace(kf, depth_measured=measured))
        wider[measured] = mapper._views[0].dynamic_np
    assert np.array_equal(wider[False], dilated)
    assert wider[True][dilated].all() and wider[True].sum() > dilated.sum()


def test_a_backlog_is_kept_as_views_and_the_newest_keyframe_optimised(renderer):
    mapper = _mapper(renderer, concurrent=True)
    decided, gate = threading.Event(), threading.Event()
    original = mapper._keyframe_waiting

    def held_decision():  # the worker decides about keyframe 0, then waits until the others are queued
        waiting = original()
        if not decided.is_set():
            decided.set()
            gate.wait()
        return waiting

    mapper._keyframe_waiting = held_decision
    kfs = scene.keyframes(4)
    mapper.add_keyframe(kfs[0])
    decided.wait()
    for kf in kfs[1:]:
        mapper.add_keyframe(kf)
    gate.set()
    summary = mapper.finish()
    # keyframe 0 had nothing behind it; 1 and 2 had newer ones waiting (kept as views only); 3 is the newest
    assert summary.keyframes == 4 and summary.optimised_keyframes == 2


def test_a_full_map_is_not_rendered_for_seeds(renderer):
    mapper = _mapper(renderer, iterations=0, max_gaussians=60)
    renders = []
    original = mapper._render_live
    mapper._render_live = lambda view: renders.append(view.index) or original(view)
    summary = _run(mapper, count=3)
    assert summary.gaussians == 60  # the first keyframe fills the map; the rest, and the hole fill, add none
    assert renders == []


def test_keep_up_ends_an_optimisation_once_a_newer_keyframe_waits(renderer):
    mapper = _mapper(renderer, concurrent=True, iterations=40, keep_up=True, keep_up_min_iterations=3)
    started, gate = threading.Event(), threading.Event()
    original = mapper._keyframe_waiting
    calls = []

    def held():  # the worker's queue peeks, in order, with the test deciding what is queued at each
        calls.append(1)
        if len(calls) == 2:  # keyframe 0's first yield check (after 3 steps): wait until keyframe 1 is queued
            started.set()
            gate.wait()
        if len(calls) == 3:  # keyframe 1's backlog decision: wait until finish() was called
            mapper._finishing.wait()
        return original()

    mapper._keyframe_waiting = held
    kfs = scene.keyframes(2)
    mapper.add_keyframe(kfs[0])
    started.wait()
    steps_before = len(mapper.loss_history)
    mapper.add_keyframe(kfs[1])
    gate.set()
    summary = mapper.finish()
    assert steps_before == 3  # keyframe 0 yielded to keyframe 1 at the first check, after the minimum of 3 steps
    # keyframe 1, the run's last, was taken up after finish(): it still got its minimum of 3 steps
    assert summary.keyframes == 2 and summary.optimised_keyframes == 2
    assert len(mapper.loss_history) == 3 + 3


def test_keep_up_yields_at_once_to_finish_but_gives_the_last_keyframe_its_minimum(renderer):
    mapper = _mapper(renderer, concurrent=True, keep_up=True, keep_up_min_iterations=3)
    waiting = [False]
    mapper._keyframe_waiting = lambda: waiting[0]
    assert not mapper._should_yield(5, after_tracking=False)  # nothing newer queued, tracking goes on
    waiting[0] = True
    assert not mapper._should_yield(2, after_tracking=False) and mapper._should_yield(3, after_tracking=False)
    waiting[0] = False
    mapper._finishing.set()  # finish() was called
    assert mapper._should_yield(1, after_tracking=False)  # the keyframe being optimised gives way at once
    assert not mapper._should_yield(2, after_tracking=True) and mapper._should_yield(3, after_tracking=True)
    mapper.finish()
    inline = _mapper(renderer, keep_up=True, keep_up_min_iterations=1)
    inline._finishing.set()
    assert not inline._should_yield(5, after_tracking=False)  # inline runs never yield
    _run(inline, count=2)
    assert len(inline.loss_history) == 2 * SMALL["iterations"]


def test_keep_up_leaves_the_final_iterations_whole(renderer):
    mapper = _mapper(renderer, concurrent=True, keep_up=True, keep_up_min_iterations=2, iterations=50,
                     final_iterations=5)
    original = mapper._keyframe_waiting

    def after_finish():  # the worker takes the keyframe up only once finish() was called
        mapper._finishing.wait()
        return original()

    mapper._keyframe_waiting = after_finish
    _run(mapper, count=1)
    # the keyframe, begun after tracking ended, got its minimum of 2 steps; then the final 5 ran whole
    assert len(mapper.loss_history) == 2 + 5


def test_keep_up_minimum_must_not_be_negative():
    from dy3dgs.errors import ConfigError

    with pytest.raises(ConfigError, match="keep_up_min_iterations"):
        Mapper(scene.intrinsics(), None, None, keep_up_min_iterations=-1)


def test_pose_update_after_finish_applies_at_once_in_concurrent_mode(renderer):
    mapper = _mapper(renderer, concurrent=True, iterations=0)
    _run(mapper, count=2)
    new_pose = scene.camera_pose(0)
    new_pose[0, 3] += 0.1
    mapper.update_poses({0: new_pose})
    assert np.allclose(mapper.keyframe_poses()[0], new_pose)


def test_the_paper_loss_leaves_no_ghost_of_the_moving_square_where_uniform_does(renderer):
    from dy3dgs.eval.images import psnr

    K = scene.intrinsics()
    scores = {}
    for loss in ("paper", "uniform"):
        mapper = _mapper(renderer, loss=loss, resolution=None, iterations=12)
        _run(mapper, count=5, moving_object=True)
        # held-out views between the keyframes, scored where the static wall is visible
        views = []
        for i in (0.5, 1.5, 2.5, 3.5):
            pose = scene.camera_pose(0)
            pose[0, 3] = 0.05 * i
            truth, _, dynamic = scene.render_truth(K, pose, -0.3 + 0.15 * i)
            render, _, _ = mapper.render(pose, K)
            views.append(psnr(render, truth, ~dynamic))
        scores[loss] = float(np.mean(views))
    assert scores["paper"] > scores["uniform"] + 2.0, scores  # the target: at least 2 dB


def test_exposure_compensation_absorbs_a_keyframe_brightness_change(renderer):
    """Keyframe 2 seen 30 % brighter (an exposure step): its learnt gain goes up; keyframe 0's stays the identity."""
    mapper = _mapper(renderer, iterations=30, exposure_compensation=True, lr_exposure=0.02)
    for kf in scene.keyframes(3):
        if kf.index == 2:
            kf.rgb = np.clip(kf.rgb.astype(np.float32) * 1.3, 0, 255).astype(np.uint8)
        mapper.add_keyframe(kf)
    mapper.finish()
    gains = [float(torch.exp(e[0].detach()).mean()) for e in mapper._exposure]
    assert gains[0] == 1.0 and not mapper._exposure[0].requires_grad
    assert gains[2] > 1.05 and gains[2] > gains[1]


def test_training_crops_and_error_weighted_views_still_fit_the_scene(renderer):
    mapper = _mapper(renderer, iterations=16, train_crop=[16, 12], error_weighted_views=True)
    _run(mapper, count=3)
    kf = scene.keyframes(3)[-1]
    rgb, _, _ = mapper.render(kf.T_wc, scene.intrinsics())
    assert np.abs(rgb.astype(float) - kf.rgb).mean() < 20  # 0..255 scale: the textured wall is reproduced
    assert all(np.isfinite(mapper._view_loss)) and len(mapper._view_loss) == 3


def test_holes_left_by_a_coalesced_backlog_are_seeded_at_finish(renderer):
    """A keyframe kept only as a view (a coalesced backlog: not seeded) leaves the wall it alone saw empty;
    fill_holes_at_finish seeds it from that keyframe's own colour and depth."""
    K = scene.intrinsics()
    alphas = {}
    for fill in (False, True):
        mapper = _mapper(renderer, iterations=4, fill_holes_at_finish=fill)
        first, far = scene.keyframes(8)[0], scene.keyframes(8)[7]  # 0.35 m apart: new wall at one side
        mapper._integrate(first)
        mapper._integrate(far, optimise=False)
        mapper.finish()
        alphas[fill] = mapper.render(far.T_wc, K)[2]
    assert alphas[False].mean() < 0.9 and alphas[True].mean() > alphas[False].mean() + 0.05


def test_contribution_render_books_each_gaussians_blending_weight(renderer):
    """The weights from the gradient trick sum to the rendered alpha image, and a Gaussian covered by an opaque
    one in front of it gets (almost) none."""
    mapper = _mapper(renderer, prune_min_contribution_px=0.5, prune_hidden_streak=1, iterations=0)
    _run(mapper, count=1)
    view = mapper._views[0]
    n = len(mapper.gaussians)
    captured = {}
    real = mapper.gaussians.record_contribution

    def spy(weights, in_view, min_weight):
        captured["w"], captured["in_view"] = weights.clone(), in_view.clone()
        real(weights, in_view, min_weight)

    mapper.gaussians.record_contribution = spy
    _, _, alpha = mapper._render_contribution(view)
    assert captured["w"].shape == (n,) and bool(captured["in_view"].all())
    assert float(captured["w"].sum()) == pytest.approx(float(alpha.sum()), rel=1e-4)
    # the seeds tile the wall at one depth: all of them show; a copy pushed behind the wall shows through nowhere
    from dy3dgs.mapping.gaussians import Seeds

    g = mapper.gaussians
    behind = g.means.detach().numpy() + np.array([0, 0, 0.5], np.float32) @ view.T_wc[:3, :3].T.astype(np.float32)
    with torch.no_grad():
        g.opacity_logits[:] = 6.0  # opaque wall
    g.add(Seeds(means=behind, radii=np.exp(g.log_scales.detach().numpy()[:, 0]),
                colors=np.full((n, 3), 0.5, np.float32), born_dynamic=np.zeros(n, bool), anchor=0))
    mapper._render_contribution(view)
    w = captured["w"]
    assert float(w[n:].sum()) < 0.05 * float(w[:n].sum())
    assert mapper.gaussians.prune(0.0, 1e9, 1.0, 10**6, hidden_streak=1)["hidden"] >= 0.9 * n


def test_the_trackers_own_map_depth_seeds_the_map_but_is_no_depth_loss_target(renderer):
    """depth=map keyframes (depth_measured=False): seeds start on the depth, the depth term has no target, unless
    mapping.depth_loss_on_map_depth; a measured depth is a target as before."""
    import dataclasses

    for measured, flag, supervised in ((False, False, False), (False, True, True), (True, False, True)):
        mapper = _mapper(renderer, depth_loss_on_map_depth=flag, iterations=2)
        for kf in scene.keyframes(2):
            mapper.add_keyframe(dataclasses.replace(kf, depth_measured=measured))
        mapper.finish()
        view = mapper._views[-1]
        assert len(mapper.gaussians) > 100 and view.depth_np.max() > 0
        assert bool((view.depth > 0).any()) == supervised


class _SizeSpy:
    """A renderer that records the (cameras, width, height) of each rasterize call and passes it on."""

    def __init__(self, inner):
        self.inner, self.calls, self.optimising = inner, [], []

    def rasterize(self, means, quats, scales, opacities, colors, viewmats, Ks, width, height, **kw):
        self.calls.append((len(viewmats), width, height))
        self.optimising.append(bool(torch.is_grad_enabled() and means.requires_grad))
        return self.inner.rasterize(means, quats, scales, opacities, colors, viewmats, Ks, width, height, **kw)


def test_past_views_at_half_scale_are_rendered_at_half_the_resolution_and_still_fit(renderer):
    spy = _SizeSpy(renderer)
    mapper = Mapper(scene.intrinsics(), spy, registry.build("loss", "paper"),
                    **{**SMALL, "concurrent": False, "window": 2, "views_per_iteration": 1, "past_view_scale": 0.5})
    _run(mapper, count=4)
    # from the third keyframe on a step has a past view: one window-view call at 32x24, one past-view call at 16x12
    assert (1, 16, 12) in spy.calls and (1, 32, 24) in spy.calls
    assert not any(width not in (16, 32) for _, width, _ in spy.calls)
    past_steps = sum(1 for (_, width, _), grad in zip(spy.calls, spy.optimising) if grad and width == 16)
    assert sum(spy.optimising) == len(mapper.loss_history) + past_steps  # a second render only for the past view
    coarse = mapper._views[0].coarse
    assert coarse.rgb.shape == (12, 16, 3) and coarse.dynamic.shape == (12, 16)
    assert coarse.K[0, 0] == pytest.approx(mapper._views[0].K[0, 0] / 2)
    rgb, _, alpha = mapper.render(scene.camera_pose(1), scene.intrinsics())
    truth, _, _ = scene.render_truth(scene.intrinsics(), scene.camera_pose(1), None)
    assert alpha[4:-4, 4:-4].mean() > 0.9
    assert np.abs(rgb[4:-4, 4:-4].astype(float) - truth[4:-4, 4:-4]).mean() < 25


def test_past_views_at_full_scale_share_one_call_with_the_window_views(renderer):
    spy = _SizeSpy(renderer)
    mapper = Mapper(scene.intrinsics(), spy, registry.build("loss", "paper"),
                    **{**SMALL, "concurrent": False, "window": 2, "views_per_iteration": 1})
    _run(mapper, count=4)
    assert (2, 32, 24) in spy.calls and mapper._views[0].coarse is None
    # one render per optimisation step: the window and past views of a step share it, none is rendered twice
    assert sum(spy.optimising) == len(mapper.loss_history)


def test_past_view_scale_must_be_a_fraction():
    with pytest.raises(Exception, match="past_view_scale"):
        Mapper(scene.intrinsics(), None, registry.build("loss", "paper"), **{**SMALL, "past_view_scale": 1.5})


def test_a_keyframe_without_depth_seeds_nothing_until_the_map_has_depth(renderer):
    """A monocular start (no depth, no map yet): seeding it at the fallback depth made a fronto-parallel plane of
    the whole keyframe. It is kept as a view only; the next keyframe with depth seeds the map, and at finish the
    hole fill seeds what is left (from the fallback only when no keyframe ever had depth)."""
    first, second = scene.keyframes(2)
    first.depth = np.zeros_like(first.depth)
    mapper = _mapper(renderer, fill_holes_at_finish=False)
    mapper.add_keyframe(first)
    assert len(mapper.gaussians) == 0
    mapper.add_keyframe(second)
    assert len(mapper.gaussians) > 0 and bool(torch.all(mapper.gaussians.anchor == second.index))
    blind = _mapper(renderer)                 # no keyframe ever has depth: the fill's guess still maps something
    only, = scene.keyframes(1)
    only.depth = np.zeros_like(only.depth)
    blind.add_keyframe(only)
    assert len(blind.gaussians) == 0
    assert blind.finish().gaussians > 0
