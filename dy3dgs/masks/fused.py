"""The paper's Dynamic Mask Fusion (`mask=fused`): flow and depth cues fused per object by Bayes' rule.

1. Cues. F_m = the flow-residual mask (`FlowMask`), D_m = the depth-consistency mask (`DepthMask`, None without
   depth for both frames). Candidate dynamic pixels C = soft flow detections (residual above `soft_factor` x the
   F_m threshold) united with D_m: a lower bar than either cue, so that an object's weakly moving or textureless
   parts are candidates too.
2. Objects. K-means over C with per-pixel features (u/W, v/H, inverse depth scaled to [0, 1] when depth is known,
   log residual / its spread), each weighted; k in 1..`max_objects` is chosen by the silhouette score on a
   subsample unless `objects` fixes it (k = 1 when no split reaches a silhouette of 0.5). With
   `split_by_region`, candidate regions that do not touch are never one object: a K-means cluster is cut along
   the connected regions of C (k = 1 had put a person, a strip of flow noise on the plain ceiling and another on
   a white wall into one object, which then took the person's verdict: generated walking scene, tuning seed 10,
   far-off false positives 14 % of the true mask's area, 3 % when split).
3. Posterior per object o: the evidence is the fraction f_o of its pixels that F_m marks (each pixel weighted
   by its texture, since flow in a plain area is interpolated and tells nothing) and d_o that D_m marks. The
   weighting normalises within the object, so an object made only of plain pixels still shows a full fraction:
   with `texture_tempered_flow` its flow likelihood ratio below is raised to the power of its mean texture
   weight (in [0.05, 1]), the share of its evidence that was measured rather than interpolated. Likelihood models (why: a moving object has most of its pixels flagged by a cue that sees its motion,
   a false candidate blob few; neighbouring pixels are strongly correlated, so a per-pixel Bernoulli product
   would be absurdly over-confident, a density on the *fraction* is not; and each cue is blind to one kind of
   motion - depth consistency to motion across the view, the flow residual to motion along the viewing ray -
   so "this cue saw nothing" must not veto the other):
       P(f | M=0) = Beta(f; 1, b) = b (1-f)^(b-1)                    (b: how cleanly the cue stays off static
                                                                     parts; the depth cue is near-exact there)
       P(f | M=1) = (1 - rho) Beta(f; a, 1) + rho Beta(f; 1, b)      (rho = the cue's miss rate)
   likewise for d with its own a, b and rho; a cue that could not be computed has likelihood ratio 1. Prior
   P(M=1) = `prior` (candidate blobs are a biased sample, 0.5 by default) for an object seen for the first time.
   Objects persist, so the posterior is filtered over time (the prediction step of a two-state hidden Markov
   model): an object at least half of whose pixels were candidates in the previous frame takes as its prior
       P(M_t=1) = s p + p0 (1 - p),   p = the previous frame's posterior averaged over those pixels,
   with s = `stay` the probability that a moving object is still moving one frame later and p0 = `prior`
   (s = 0.99: a mover keeps moving for 1/(1-s) = 100 frames, about 3 s at 30 Hz, on average; 0.95 expected it to
   stop within a second and let the slow box flicker out: six-seed box IoU 0.434 vs 0.459 with 0.99). The
   transitions are asymmetric on purpose: a moving object is a physical thing that keeps moving, while a static
   candidate blob is flow noise with no identity to keep, so being judged static carries no memory (a
   symmetric model locks a mover out for good once a few weak frames - e.g. the two-view initialisation,
   before any pose - have pushed its prior down). Evidence then accumulates: a slow mover whose every frame is
   only mildly convincing (the pushed box: about half its pixels above the flow threshold) crosses T after a
   few frames instead of flickering in and out. Without a previous posterior (the previous frame's strategy
   gave none) an object mostly inside the previous dynamic mask takes p = 1. Then with the likelihood ratio
   L(f) = (1 - rho) a f^(a-1) / (b (1-f)^(b-1)) + rho (f clipped to [0.01, 0.99]) and the prior pi:
       P(M=1 | D_m, F_m) = L_F L_D pi / (L_F L_D pi + (1 - pi)).
   An object is dynamic when the posterior exceeds T = `threshold` (0.95).
4. The mask is the union of the dynamic objects' candidate pixels, closed and with holes filled. With a sensor's
   dense depth each object is then snapped to the depth segments of frame t-1 (`depth_mask.depth_segments`):
   dense flow bleeds an object's motion onto the background around it, and that halo lies on a background
   segment of which the object covers only a sliver, so pixels whose segment overlaps the union by less than
   `segment_overlap` are dropped. A network's depth (`depth=learned`) is smooth across object edges (it runs at
   128x96, upsampled), so its segments leak from the object into the background and snapping to them dropped
   most of the object (generated box scene, tuning seeds 10-11: IoU 0.26 snapped against 0.67):
   `network_segment_overlap` (0 by default) replaces `segment_overlap` there. Without snapping (that, or the
   monocular map depth, which renders the static scene and so shows the background where a mover stands:
   `MaskInputs.depth0_from_map`) the mask is shrunk by `halo_px` instead, about the width of that halo, and
   with an observed depth (a network's; a sensor's only when too sparse to segment) each object then loses its
   pixels farther than its own depth by more than `depth_gate_rel` (`_gate_by_depth`; an object is a K-means
   object within a connected region, so two movers that touch in the image keep their own depths): the wall in its halo and between a walker's legs, which blurred edges
   do not cut but a median depth does (tuning seeds 10-11, 150 frames, IoU walking / balloon / box
   0.607 / 0.705 / 0.665 -> 0.668 / 0.720 / 0.688 at 0.25; 0.15 took balloon down to 0.693). The gate never
   cuts a pixel that both cues flag (`depth_gate_spares_depth_cue`): a second, farther person whose candidates
   touch the nearer one's is one K-means object with it, and was cut away whole although the flow and the depth
   cue both saw it (tuning seeds 10-13, 150 frames: IoU walking / balloon / box 0.778 / 0.797 / 0.779 -> 0.797 /
   0.840 / 0.790; sparing every depth-cue pixel instead cost walking 0.02, results/mask_region_objects.md).
5. Pixels leaving the view. The pixels of frame t-1 whose expected position in frame t lies outside the image
   (`FlowMask.leaving_view`, `exit_margin_px`) are cut from an unsnapped mask (snapping to a sensor's depth
   segments already drops what they flag: with sensor depth the cut changed IoU by +-0.005 on the tuning seeds and
   cost 10 % ATE on walking, 0.86 -> 0.95 cm): their content is not in frame t,
   so their flow is the matcher's extrapolation, and what it flags there is a strip of false movers along the
   border the camera moves away from (tuning seeds 10, depth=learned: IoU +0.04 to +0.06). Everything before
   (candidates, objects, posteriors) and the pose's exclusion below still see them: a mover at the border leaves
   the view too, and cutting them earlier put its points back into the monocular pose (tuning seeds: walking
   1.10 -> 1.28 cm).
6. What the pose may use. T = 0.95 makes the mask cautious: an object is called dynamic only when that is near
   certain. The pose needs the opposite guarantee, pixels that are surely static, because a mover taken for
   static drags the pose along with it (and the map points seeded on it keep doing so) while a static pixel
   left out costs almost nothing. So `MaskResult.pose_exclude` is the mask united with every pixel the flow cue
   flags on its own, whatever its object's verdict, and - when the flow cue is the only one (no observed depth,
   so no D_m) - every candidate object more likely moving than not (posterior > 0.5). With two cues the
   posteriors are sharp (near 0 or 1) and that last rule only takes static pixels from the pose: measured, it
   doubled the RGB-D error on the two-sphere box room; with the flow cue alone the objects between 0.5 and T
   are mostly slow movers, and leaving them out lowered the monocular synthetic ATE (results/README.md).
"""

from __future__ import annotations

import cv2
import numpy as np

from dy3dgs import kernels
from dy3dgs.errors import ConfigError
from dy3dgs.masks.base import MaskInputs, MaskResult, MaskStrategy, clean_mask
from dy3dgs.masks.depth_mask import DepthMask, depth_segments
from dy3dgs.masks.flow_mask import FlowMask
from dy3dgs.registry import register


def beta_likelihood_ratio(fraction: np.ndarray, sharpness: float, static_sharpness: float,
                          miss_rate: float) -> np.ndarray:
    """P(fraction | M=1) / P(fraction | M=0) of the module docstring:
    (1 - rho) a f^(a-1) / (b (1-f)^(b-1)) + rho, with a = sharpness, b = static_sharpness, rho = miss_rate."""
    f = np.clip(fraction, 0.01, 0.99)
    a, b = sharpness, static_sharpness
    return (1.0 - miss_rate) * (a * f ** (a - 1.0)) / (b * (1.0 - f) ** (b - 1.0)) + miss_rate


def object_posterior(flow_fraction: np.ndarray, depth_fraction: np.ndarray | None, prior: float | np.ndarray,
                     flow_sharpness: float, depth_sharpness: float, flow_miss: float = 0.0,
                     depth_miss: float = 0.0, flow_static_sharpness: float | None = None,
                     depth_static_sharpness: float | None = None,
                     flow_power: np.ndarray | None = None) -> np.ndarray:
    """(n_objects,) fractions of F_m and D_m pixels per object -> (n_objects,) P(M=1 | D_m, F_m).
    The static sharpness b defaults to the moving one a (the symmetric model). flow_power: (n_objects,) exponents
    in (0, 1] tempering the flow cue's likelihood ratio (how much of its evidence counts), None = 1."""
    ratio = beta_likelihood_ratio(flow_fraction, flow_sharpness, flow_static_sharpness or flow_sharpness,
                                  flow_miss)
    if flow_power is not None:
        ratio = ratio ** np.clip(flow_power, 0.0, 1.0)
    if depth_fraction is not None:
        ratio = ratio * beta_likelihood_ratio(depth_fraction, depth_sharpness,
                                              depth_static_sharpness or depth_sharpness, depth_miss)
    odds = ratio * prior / (1.0 - prior)
    return odds / (1.0 + odds)


def pairwise_distances(features: np.ndarray) -> np.ndarray:
    """(n, d) -> (n, n) float32 Euclidean distances."""
    f = features.astype(np.float32)
    sq = (f * f).sum(axis=1)
    return np.sqrt(np.maximum(sq[:, None] + sq[None, :] - 2.0 * (f @ f.T), 0.0))


def silhouette(dist: np.ndarray, labels: np.ndarray) -> float:
    """Mean silhouette score of a clustering, from its (n, n) pairwise distances and (n,) labels (compiled:
    `kernels.silhouette`)."""
    return float(kernels.silhouette(np.ascontiguousarray(dist, dtype=np.float32),
                                    np.ascontiguousarray(labels, dtype=np.int32)))


def kmeans(features: np.ndarray, k: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """cv2.kmeans on (n, d) float features -> (labels (n,), centres (k, d))."""
    cv2.setRNGSeed(seed)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 1e-3)
    _, labels, centres = cv2.kmeans(features.astype(np.float32), k, None, criteria, 2, cv2.KMEANS_PP_CENTERS)
    return labels.ravel(), centres


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """HxW bool -> the same with enclosed holes filled (flood fill of the background from the border)."""
    flood = np.pad(mask.astype(np.uint8), 1)  # a new array: the flood fill may write into it
    cv2.floodFill(flood, None, (0, 0), 1)
    holes = flood[1:-1, 1:-1] == 0
    return mask | holes


WHEN = ("never", "network", "always")  # when an option applies: "network" = the depth cue works from a network


@register("mask", "fused")
class FusedMask(MaskStrategy):
    """Bayesian fusion of the flow and depth masks per K-means object (the paper's Dynamic Mask Fusion).

    threshold: posterior T above which an object is dynamic, in (0, 1) (the paper: 0.95);
    prior: P(M=1) of a candidate object seen for the first time, in (0, 1); stay: probability that an object
    is still moving in the next frame, in [0.5, 1) (the temporal filter, step 3);
    flow_sharpness, depth_sharpness: Beta shape a of each cue's likelihood under M=1 (larger = sharper);
    flow_static_sharpness, depth_static_sharpness: Beta shape b of each cue's likelihood under M=0;
    flow_miss, depth_miss: each cue's miss rate rho, in [0, 1): how often it sees nothing of a moving object;
    soft_factor: candidate pixels need a flow residual above this fraction of the F_m threshold;
    objects: fixed number of K-means objects, or null to choose 1..max_objects by silhouette;
    max_objects: largest k tried; max_samples: candidate pixels K-means sees (subsampled, for speed);
    min_object_frac: objects smaller than this fraction of the image are dropped;
    segment_overlap: snap to depth segments covered at least this much by the mask (0 = no snapping);
    network_segment_overlap: the same when the depth is a network's (step 4);
    depth_gate_rel: where the mask was not snapped but an observed depth exists (a network's, or a sensor's too
        sparse to segment), drop object pixels farther than the object by this fraction (0 = off);
    texture_tempered_flow: temper each object's flow likelihood ratio by its mean texture weight (step 3), one of
        WHEN: "never", "network" (where the depth cue works from a network's depth), "always";
    split_by_region: cut K-means objects along the connected regions of the candidates (step 2), one of WHEN;
    depth_gate_spares_depth_cue: the depth gate keeps the pixels both cues flag (step 4);
    depth_gate_per_object: gate each K-means object of a connected region against its own depth (False: the
        region as one, which cuts the farther of two touching movers away);
    halo_px: without a dense depth to snap to, shrink the mask by this many pixels instead (the flow's halo);
    texture_percentile: a pixel's flow evidence weighs fully when its texture (structure-tensor minimum
    eigenvalue) reaches this percentile of the frame's, proportionally less below (null = all pixels weigh 1);
    flow: options of the flow cue (as conf/mask/flow.yaml); depth: options of the depth cue (conf/mask/depth.yaml);
    seed: the candidate subsampling and K-means initialisation (a run adds its own seed: dy3dgs.run_config).
    """

    def __init__(self, threshold: float = 0.95, prior: float = 0.5, stay: float = 0.99,
                 flow_sharpness: float = 3.0,
                 depth_sharpness: float = 3.0, flow_static_sharpness: float = 6.0,
                 depth_static_sharpness: float = 12.0, flow_miss: float = 0.2, depth_miss: float = 0.6, soft_factor: float = 0.6, objects: int | None = None,
                 max_objects: int = 4, max_samples: int = 1500, min_object_frac: float = 0.002,
                 segment_overlap: float = 0.5, halo_px: int = 4, texture_percentile: float | None = 50.0,
                 network_segment_overlap: float = 0.0,
                 depth_gate_rel: float = 0.25, depth_gate_per_object: bool = True,
                 texture_tempered_flow: str = "network", split_by_region: str = "network",
                 depth_gate_spares_depth_cue: bool = True,
                 flow: dict | None = None, depth: dict | None = None, seed: int = 0) -> None:
        if not 0.0 < threshold < 1.0:
            raise ConfigError(f"mask.threshold={threshold} must be in (0, 1) (the paper uses 0.95)")
        if not (0.0 < prior < 1.0 and 0.5 <= stay < 1.0):
            raise ConfigError(f"mask.prior={prior} must be in (0, 1) and mask.stay={stay} in [0.5, 1)")
        if objects is not None and objects < 1:
            raise ConfigError(f"mask.objects={objects} must be >= 1, or null to choose it from the data")
        if max_objects < 1 or not 0 < soft_factor <= 1:
            raise ConfigError(f"mask.max_objects={max_objects} must be >= 1 and mask.soft_factor={soft_factor} in (0, 1]")
        self.threshold, self.prior, self.stay = threshold, prior, stay
        if not (0 <= flow_miss < 1 and 0 <= depth_miss < 1):
            raise ConfigError(f"mask.flow_miss={flow_miss} and mask.depth_miss={depth_miss} must be in [0, 1)")
        self.flow_sharpness, self.depth_sharpness = flow_sharpness, depth_sharpness
        self.flow_miss, self.depth_miss = flow_miss, depth_miss
        if min(flow_sharpness, depth_sharpness, flow_static_sharpness, depth_static_sharpness) < 1:
            raise ConfigError("mask.*_sharpness must all be >= 1 (Beta shapes; 1 = flat)")
        self.flow_static_sharpness, self.depth_static_sharpness = flow_static_sharpness, depth_static_sharpness
        self.soft_factor, self.objects, self.max_objects = soft_factor, objects, max_objects
        self.max_samples, self.min_object_frac = max_samples, min_object_frac
        for key, value in (("segment_overlap", segment_overlap), ("network_segment_overlap", network_segment_overlap)):
            if not 0 <= value < 1:
                raise ConfigError(f"mask.{key}={value} must be in [0, 1) (0 = no snapping)")
        self.segment_overlap, self.halo_px = segment_overlap, halo_px
        self.network_segment_overlap = network_segment_overlap
        if texture_percentile is not None and not 0 < texture_percentile <= 100:
            raise ConfigError(f"mask.texture_percentile={texture_percentile} must be in (0, 100], or null for no "
                              "texture weighting")
        self.texture_percentile = texture_percentile
        if depth_gate_rel < 0:
            raise ConfigError(f"mask.depth_gate_rel={depth_gate_rel} must be >= 0 (0 = no depth gate)")
        self.depth_gate_rel = float(depth_gate_rel)
        self.depth_gate_per_object = bool(depth_gate_per_object)
        for key, value in (("texture_tempered_flow", texture_tempered_flow), ("split_by_region", split_by_region)):
            if value not in WHEN:
                raise ConfigError(f"mask.{key}={value!r} must be one of {WHEN} (conf/mask/fused.yaml)")
        self.texture_tempered_flow, self.split_by_region = texture_tempered_flow, split_by_region
        self.depth_gate_spares_depth_cue = bool(depth_gate_spares_depth_cue)
        self._texture_cache: tuple[np.ndarray, np.ndarray] | None = None  # (image, its weights), the last one
        self.flow_cue = FlowMask(**(flow or {}))
        self.depth_cue = DepthMask(**(depth or {}))
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)

    def attach_depth_source(self, source) -> None:
        """Hand the depth cue a network depth source (`DepthMask.attach_depth_source`)."""
        self.depth_cue.attach_depth_source(source)

    def _applies(self, when: str) -> bool:
        """Whether an option set to `when` (one of WHEN) applies in this run."""
        return when == "always" or (when == "network" and self.depth_cue.depth_source is not None)

    def choose_k(self, features: np.ndarray) -> int:
        """Number of K-means objects: `objects` when configured, else the k in 2..max_objects with the best
        silhouette on a 200-pixel subsample, or 1 when none reaches 0.5 (one coherent moving region)."""
        if self.objects is not None:
            return min(self.objects, len(features))
        sub = features[self._rng.choice(len(features), min(200, len(features)), replace=False)]
        best_k, best_score = 1, 0.5
        dist = pairwise_distances(sub)
        for k in range(2, min(self.max_objects, len(sub) - 1) + 1):
            labels, _ = kmeans(sub, k, self.seed)
            score = silhouette(dist, labels)
            if score > best_score:
                best_k, best_score = k, score
        return best_k

    def __call__(self, inputs: MaskInputs) -> MaskResult:
        h, w = inputs.flow.shape[:2]
        empty = np.zeros((h, w), dtype=bool)
        rt = self.flow_cue.residual_and_threshold(inputs)
        segments = None
        observed_depth = None if inputs.depth0_from_map else inputs.depth0
        if observed_depth is not None and (observed_depth > 0).mean() >= 0.5:
            segments = depth_segments(observed_depth, self.depth_cue.edge_rel, self.depth_cue.edge_step_px)
        depth_result = self.depth_cue(inputs, segments)
        depth_mask = depth_result.depth_mask
        if rt is None:
            flow_mask, soft, residual, threshold = empty, empty, np.zeros((h, w), np.float32), np.ones((h, w))
        else:
            residual, threshold = rt
            flow_mask = self.flow_cue.binarise(residual > threshold)
            soft = clean_mask(residual > self.soft_factor * threshold, 3, 0, 0)
        candidates = soft | flow_mask | (depth_mask if depth_mask is not None else empty)
        # objects are found on a half-resolution grid (4x fewer pixels), then applied to the full-resolution
        # candidates: object extents do not need single-pixel precision
        sub = (slice(0, None, 2), slice(0, None, 2))
        rows, cols = np.nonzero(candidates[sub])
        min_object_px = self.min_object_frac * h * w / 4
        if len(rows) < max(10, min_object_px):
            return MaskResult(mask=empty, probability=np.zeros((h, w), np.float32), flow_mask=flow_mask,
                              depth_mask=depth_mask, pose_exclude=flow_mask)
        depth_sub = observed_depth[sub] if observed_depth is not None else None
        features = self._features(rows, cols, depth_sub, residual[sub], threshold[sub], h // 2, w // 2)
        pick = self._rng.choice(len(rows), min(self.max_samples, len(rows)), replace=False)
        k = self.choose_k(features[pick])
        _, centres = kmeans(features[pick], k, self.seed)
        labels = (((features[:, None, :] - centres[None, :, :]) ** 2).sum(-1)).argmin(axis=1)
        if self._applies(self.split_by_region):
            # candidate regions that do not touch are different objects, whatever K-means grouped: a strip of
            # flow noise on a plain ceiling must not share the verdict of the person below it
            _, region = cv2.connectedComponents(candidates[sub].astype(np.uint8), connectivity=8)
            _, labels = np.unique(region[rows, cols].astype(np.int64) * k + labels, return_inverse=True)
            labels = labels.ravel()
            k = int(labels.max()) + 1
        n = np.bincount(labels, minlength=k).astype(np.float64)
        # the flow cue's evidence is weighed by texture: in a plain area the flow is interpolated from the
        # edges around it and its residual says nothing either way (a pushed box's plain faces would otherwise
        # dilute the box's fraction of flagged pixels below any threshold)
        weight = self._texture_weight(inputs.rgb0)[sub][rows, cols]
        f_frac = (np.bincount(labels, weights=weight * flow_mask[sub][rows, cols], minlength=k)
                  / np.maximum(np.bincount(labels, weights=weight, minlength=k), 1e-9))
        d_frac = None
        if depth_mask is not None:
            d_frac = np.bincount(labels, weights=depth_mask[sub][rows, cols], minlength=k) / np.maximum(n, 1)
        prior = self._temporal_prior(inputs, labels, rows, cols, n, sub)
        flow_power = None
        if self._applies(self.texture_tempered_flow):
            # an object of plain pixels carries little flow evidence however many of them the cue flags (a
            # ceiling or a white wall: the flow there is interpolated): its flow likelihood ratio is tempered
            # by the object's mean texture weight, the share of its pixels whose flow was measured
            flow_power = np.bincount(labels, weights=weight, minlength=k) / np.maximum(n, 1)
        posterior = object_posterior(f_frac, d_frac, prior, self.flow_sharpness, self.depth_sharpness,
                                     self.flow_miss, self.depth_miss, self.flow_static_sharpness,
                                     self.depth_static_sharpness, flow_power)
        accepted = (posterior > self.threshold) & (n >= min_object_px)
        hs, ws = candidates[sub].shape
        prob_sub = np.zeros((hs, ws), np.float32)
        prob_sub[rows, cols] = posterior[labels]
        probability = cv2.resize(prob_sub, (w, h), interpolation=cv2.INTER_NEAREST) * candidates
        mask = (probability > self.threshold) & candidates
        if not accepted.any():
            mask = empty
        mask = fill_holes(clean_mask(mask, 0, 7, int(self.min_object_frac * h * w)))
        # a network's depth is smooth across object edges: its segments leak into the background (step 4)
        overlap = self.network_segment_overlap if self.depth_cue.depth_source is not None else self.segment_overlap
        snapped = overlap > 0 and segments is not None and mask.any()
        if snapped:
            mask = self._snap_to_segments(mask, segments, overlap)
        elif mask.any():
            if self.halo_px > 0:
                kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * self.halo_px + 1, 2 * self.halo_px + 1))
                mask = cv2.erode(mask.astype(np.uint8), kernel).astype(bool)
            if self.depth_gate_rel > 0 and observed_depth is not None:
                objects_full = None
                if self.depth_gate_per_object:
                    label_sub = np.zeros((hs, ws), np.int32)
                    label_sub[rows, cols] = labels + 1
                    objects_full = cv2.resize(label_sub, (w, h), interpolation=cv2.INTER_NEAREST)
                spared = None
                if self.depth_gate_spares_depth_cue and depth_mask is not None:
                    spared = depth_mask & flow_mask
                mask = self._gate_by_depth(mask, flow_mask, observed_depth, objects_full, spared)
        # for the pose, the cautious T = 0.95 verdict is not enough (MaskResult.pose_exclude, step 6)
        exclude = mask | flow_mask
        if mask.any() and not snapped:
            # pixels leaving the view are not judged dynamic (step 5); the pose's exclusion above keeps them
            mask = self.flow_cue.without_leaving(mask, inputs, int(self.min_object_frac * h * w))
        if depth_mask is None:
            exclude |= (probability > 0.5) & candidates
        return MaskResult(mask=mask, probability=probability.astype(np.float32), flow_mask=flow_mask,
                          depth_mask=depth_mask, pose_exclude=exclude)

    def _texture_weight(self, rgb: np.ndarray) -> np.ndarray:
        """HxW float weight in [0.05, 1] of each pixel's flow evidence: the smaller eigenvalue of the local
        structure tensor (how well flow is determined there) relative to its `texture_percentile` over the frame;
        all ones when `texture_percentile` is null."""
        if self.texture_percentile is None:
            return np.ones(rgb.shape[:2], np.float32)
        # the iterative pose update segments the same frame pair once per round: weigh its image once
        if self._texture_cache is not None and self._texture_cache[0] is rgb:
            return self._texture_cache[1]
        strength = cv2.cornerMinEigenVal(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), 5, 3)
        reference = max(float(np.percentile(strength[::4, ::4], self.texture_percentile)), 1e-9)
        weight = np.clip(strength / reference, 0.05, 1.0)
        self._texture_cache = (rgb, weight)
        return weight

    def _temporal_prior(self, inputs: MaskInputs, labels: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                        n: np.ndarray, sub) -> np.ndarray:
        """(k,) P(M=1) of each object before this frame's evidence: the HMM prediction of step 3."""
        k = len(n)
        prior = np.full(k, self.prior)
        if inputs.previous_probability is not None:
            previous = inputs.previous_probability[sub][rows, cols]
            seen = previous > 0
        elif inputs.previous_mask is not None:
            seen = inputs.previous_mask[sub][rows, cols]
            previous = seen.astype(np.float64)
        else:
            return prior
        support = np.bincount(labels, weights=seen, minlength=k)
        p = np.bincount(labels, weights=previous * seen, minlength=k) / np.maximum(support, 1)
        tracked = support >= 0.5 * n
        prior[tracked] = self.stay * p[tracked] + self.prior * (1.0 - p[tracked])
        return np.clip(prior, 1e-3, 1.0 - 1e-3)

    def _gate_by_depth(self, mask: np.ndarray, flow_mask: np.ndarray, depth: np.ndarray,
                       objects: np.ndarray | None = None, spared: np.ndarray | None = None) -> np.ndarray:
        """Drop the pixels of each connected object of `mask` that lie farther than its own depth by more than
        `depth_gate_rel` (relative): the background the flow's halo and the gaps between a walker's legs put into
        it. An object's depth is the median observed depth (HxW metres, 0 = unknown) over its pixels the flow cue
        flagged (its moving core), or over all of them when the cue flagged none.

        objects: HxW int32 K-means object of each candidate pixel (1..k; 0 = none), or None. With it, a connected
        region is gated per K-means object inside it, each against its own depth: two movers that touch in the
        image (a walker's leg against a ball in front of him) are one connected region, and gated as one, the
        farther mover lies beyond the nearer one's limit and is cut away whole. Pixels of no object (the mask's
        closing and hole filling) take the most permissive of the region's object limits. spared: HxW bool pixels
        never cut (those both cues flag: a farther person that touches a nearer one), or None."""
        count, regions = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
        known = depth > 0
        keep = mask.copy()
        for label in range(1, count):
            body = regions == label
            limit = self._depth_limit(body, flow_mask, depth, known)
            if limit is None:
                continue
            parts = [] if objects is None else [v for v in np.unique(objects[body]) if v > 0]
            if len(parts) < 2:
                keep[body & known & (depth > limit)] = False
                continue
            limits = {}
            for value in parts:
                limits[value] = self._depth_limit(body & (objects == value), flow_mask, depth, known) or limit
            # pixels of no object belong to whichever mover they fill in: the most permissive limit
            limits[0] = max(limits.values())
            for value, part_limit in limits.items():
                keep[body & (objects == value) & known & (depth > part_limit)] = False
        if spared is not None:
            keep |= mask & spared
        return clean_mask(keep, 3, 0, int(self.min_object_frac * mask.size))

    def _depth_limit(self, body: np.ndarray, flow_mask: np.ndarray, depth: np.ndarray,
                     known: np.ndarray) -> float | None:
        """The farthest depth (metres) `_gate_by_depth` keeps in the HxW bool region `body`: its moving core's
        median depth x (1 + depth_gate_rel), or None when fewer than 20 of its pixels have a depth."""
        core = body & flow_mask & known
        if core.sum() < 20:
            core = body & known
        if core.sum() < 20:
            return None
        return float(np.median(depth[core])) * (1.0 + self.depth_gate_rel)

    def _snap_to_segments(self, mask: np.ndarray, segments: tuple[int, np.ndarray], overlap: float) -> np.ndarray:
        """Drop mask pixels on depth segments (of a dense depth) the mask covers less than `overlap` of
        (see step 4); pixels without a segment (edges, unknown depth) are kept."""
        count, labels = segments
        area = np.bincount(labels.ravel(), minlength=count)
        covered = np.bincount(labels.ravel(), weights=mask.ravel().astype(np.float64), minlength=count)
        keep = covered >= overlap * np.maximum(area, 1)
        keep[0] = True
        snapped = mask & keep[labels]
        return clean_mask(snapped, 3, 5, int(self.min_object_frac * mask.size))

    @staticmethod
    def _features(rows, cols, depth0, residual, threshold, h, w) -> np.ndarray:
        """(n, 4) K-means features of candidate pixels: position, inverse depth, log normalised residual."""
        pos = np.stack([cols / w, rows / h], axis=1)
        if depth0 is not None:
            d = depth0[rows, cols]
            inv = np.where(d > 0, 1.0 / np.maximum(d, 1e-6), 0.0)
            span = max(float(np.percentile(inv, 95)), 1e-6)
            inv = np.clip(inv / span, 0, 1.5)[:, None]
        else:
            inv = np.zeros((len(rows), 1))
        z = np.log1p(residual[rows, cols] / np.maximum(threshold[rows, cols], 1e-6))
        z = (z / max(float(z.std()), 1e-6) * 0.15)[:, None]
        return np.concatenate([pos, inv, z], axis=1).astype(np.float32)
