"""Relocalisation and verification: where did a hypothesis go, and did it move as one object.

A push's after frame is searched once (:func:`build_search`: colour KD-trees over the after
cloud and its changed part, the seed regions of the multi-start search); each hypothesis is
then relocalised by colour ICP from those starts (and from where the push sent it) and
verified there (:func:`relocalise_and_verify`): moved far enough, matched closely, landed in
changed space, enough points verified; an accepted one is extended over the changed points
that continue its surface (paper §IV-A, §IV-C).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from bus.messages import RgbdFrame
from perception.push.change import ChangeResult
from perception.push.cloud import OrganisedCloud, organise
from perception.push.colour_icp import (
    ColourTree,
    along_push,
    chroma_histogram,
    relocalise,
    transform,
)
from perception.push.hypotheses import hypothesis_from_pixels
from perception.push.surface import connected_extension, pixel_normals
from perception.push.tracking.config import TrackerConfig
from perception.push.tracking.geometry import colour_set, near_pixels
from perception.push.types import Hypothesis, HypothesisOutcome
from perception.push.verify import (
    extend,
    mean_displacement,
    motion_consistent,
    verify_points,
)
from perception.push.xmeans import xmeans


@dataclass
class SearchContext:
    """What the relocalisation of the last push searched (for comparisons and debugging).

    Attributes:
        after: the cloud after the push.
        full_tree: colour KD-tree over its valid points.
        search_tree: colour KD-tree over its changed points (dilated).
        regions: seed regions of the multi-start search, ``(points, chroma)`` each.
        up: (3,) table normal.
    """

    after: OrganisedCloud
    full_tree: ColourTree
    search_tree: ColourTree
    regions: list[tuple[np.ndarray, np.ndarray]]
    up: np.ndarray


@dataclass
class NormalsCache:
    """The after frame's pixel normals, computed when first needed (shared by the copies of
    a :class:`Search`)."""

    value: np.ndarray | None = None


@dataclass(frozen=True)
class Search:
    """The after-push view one hypothesis is relocalised and verified in.

    Attributes:
        after: the cloud after the push.
        full_tree: colour KD-tree over the ``valid`` points.
        search_tree: colour KD-tree over the ``search_idx`` points.
        regions: seed regions of the multi-start search.
        up: (3,) table normal.
        valid: flat indices of the after points a match may land on.
        search_idx: flat indices of the changed (dilated) after points.
        change: the change detection of this push.
        pool: (N,) bool, changed after points above the table a result may grow into.
        before_tree: colour KD-tree over the valid before points (consistent extension).
        before: the cloud before the push.
        push_shift: (3,) the push's intended displacement of the pushed (or followed)
            hypothesis, when known.
        normals: the after frame's pixel normals (computed once per push).
    """

    after: OrganisedCloud
    full_tree: ColourTree
    search_tree: ColourTree
    regions: list[tuple[np.ndarray, np.ndarray]]
    up: np.ndarray
    valid: np.ndarray
    search_idx: np.ndarray
    change: ChangeResult
    pool: np.ndarray
    before_tree: ColourTree | None
    before: OrganisedCloud
    push_shift: np.ndarray | None = None
    normals: NormalsCache = field(default_factory=NormalsCache)

    def context(self) -> SearchContext:
        """What this search searched, for :attr:`PushTracker.last_context`."""
        return SearchContext(
            self.after, self.full_tree, self.search_tree, self.regions, self.up.copy()
        )


@dataclass(frozen=True)
class AfterView:
    """A frame after a push, organised, and the colour KD-tree over its valid points: built
    once when several trackers look at one frame (the follows of one segmentation).

    Attributes:
        cloud: the organised frame.
        full_tree: colour KD-tree over ``cloud``'s valid points.
    """

    cloud: OrganisedCloud
    full_tree: ColourTree


def after_view(frame: RgbdFrame, colour_weight_m: float) -> AfterView:
    """The :class:`AfterView` of ``frame`` with colour weighted as ``colour_weight_m``."""
    cloud = organise(frame)
    v = np.flatnonzero(cloud.valid)
    return AfterView(cloud, ColourTree(cloud.points_world[v], cloud.chroma[v], colour_weight_m))


def build_search(
    before: OrganisedCloud,
    after: OrganisedCloud,
    change: ChangeResult,
    up: np.ndarray,
    above_a: np.ndarray,
    push_shift: np.ndarray | None,
    cfg: TrackerConfig,
    before_tree: ColourTree | None = None,
    full_tree: ColourTree | None = None,
) -> Search:
    """The search of one push: colour KD-trees over the valid after points, over the changed
    ones grown by ``search_dilate_px`` and (for consistent extension) over the valid before
    points; the seed regions of the changed points above the table (``above_a``).

    ``before_tree``: the tree over the valid before points when already built (the last
    push's ``full_tree``, its after cloud being this ``before``); built here when None.
    ``full_tree``: likewise the tree over the valid after points (an :class:`AfterView`'s)."""
    h, w = after.image_shape
    valid_a = np.flatnonzero(after.valid)
    if full_tree is None:
        full_tree = ColourTree(
            after.points_world[valid_a], after.chroma[valid_a], cfg.icp.colour_weight_m
        )
    k = cv2.getStructuringElement(
        cv2.MORPH_ELLIPSE, (2 * cfg.search_dilate_px + 1, 2 * cfg.search_dilate_px + 1)
    )
    search_mask = cv2.dilate(change.changed_after.reshape(h, w).astype(np.uint8), k).reshape(-1)
    search_idx = np.flatnonzero(search_mask.astype(bool) & after.valid)
    search_tree = ColourTree(
        after.points_world[search_idx], after.chroma[search_idx], cfg.icp.colour_weight_m
    )
    if not cfg.verify.consistent_extension:
        before_tree = None
    elif before_tree is None:
        vb = np.flatnonzero(before.valid)
        before_tree = ColourTree(
            before.points_world[vb], before.chroma[vb], cfg.icp.colour_weight_m
        )
    regions = seed_regions(after, change.changed_after & above_a, cfg)
    pool = change.changed_after & above_a
    return Search(
        after, full_tree, search_tree, regions, up, valid_a, search_idx, change, pool,
        before_tree, before, push_shift, NormalsCache(),
    )  # fmt: skip


def seed_regions(
    after: OrganisedCloud, mask: np.ndarray, cfg: TrackerConfig
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Seed regions of the multi-start search: x-means clusters of changed after points."""
    pix = np.flatnonzero(mask)
    if len(pix) < 10:
        return []
    out = [(after.points_world[pix], after.chroma[pix])]
    labels = xmeans(after.points_world[pix], cfg.xmeans_k[0], cfg.xmeans_k[1], seed=cfg.seed)
    for lab in np.unique(labels):
        sel = pix[labels == lab]
        out.append((after.points_world[sel], after.chroma[sel]))
    return out


def colour_regions(
    hyp: Hypothesis, after: OrganisedCloud, mask: np.ndarray, cfg: TrackerConfig
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Seed regions where the changed after points have the hypothesis' colours.

    The changed points whose (r, g) chromaticity bin holds at least
    ``colour_region_share`` of the hypothesis' points, split into 8-connected image parts;
    the parts of at least ``colour_region_min`` × its size, nearest its old centre first.
    """
    n = cfg.colour_regions
    pix = np.flatnonzero(mask)
    if n <= 0 or len(pix) < 10 or len(hyp) < 10:
        return []
    bins = cfg.icp.histogram_bins
    hist = chroma_histogram(hyp.chroma, bins).reshape(bins, bins)
    ch = after.chroma[pix]
    qr = np.clip((ch[:, 0] * bins).astype(np.int64), 0, bins - 1)
    qg = np.clip((ch[:, 1] * bins).astype(np.int64), 0, bins - 1)
    sel = pix[hist[qr, qg] >= cfg.colour_region_share]
    if len(sel) < 10:
        return []
    h, w = after.image_shape
    m = np.zeros(h * w, dtype=np.uint8)
    m[sel] = 1
    _, lab = cv2.connectedComponents(m.reshape(h, w), connectivity=8)
    lab_sel = lab.reshape(-1)[sel]
    ids, counts = np.unique(lab_sel, return_counts=True)
    need = max(10, int(cfg.colour_region_min * len(hyp)))
    centre = hyp.points_world.mean(axis=0)
    parts = []
    for i in ids[counts >= need]:
        part = sel[lab_sel == i]
        pts = after.points_world[part]
        dist = float(np.linalg.norm(pts.mean(axis=0) - centre))
        parts.append((dist, pts, after.chroma[part]))
    parts.sort(key=lambda p: p[0])
    return [(p, c) for _, p, c in parts[:n]]


def relocalise_and_verify(
    hyp: Hypothesis, s: Search, cfg: TrackerConfig, retry: bool = False, pushed: bool = False
) -> tuple[HypothesisOutcome, float]:
    """Relocalise ``hyp`` in the after view (changed regions and regions of its colours
    as starts, and where the push sent it when it is the ``pushed`` one), then verify
    it; returns the outcome (with its start, the hypothesis and the seconds of both)
    and the seconds the relocalisation took.

    With ``retry`` (the pushed or followed hypothesis), a relocalisation that matched
    well but landed largely on unchanged space away from the hypothesis' old place
    (:func:`on_static`: a static same-coloured neighbour, which stayed where it was) is
    tried once more without the after points it landed on (:func:`elsewhere`); the new
    outcome replaces it when accepted and matching within ``contest_max_score_m`` or
    ``contest_score_ratio`` × the first one's score (a larger object, of which the
    hypothesis held a part, lands on its own unchanged rest: a worse match elsewhere)."""
    ts = time.perf_counter()
    reloc = relocalise(
        hyp.points_world,
        hyp.chroma,
        s.full_tree,
        s.search_tree,
        s.regions + colour_regions(hyp, s.after, s.pool, cfg),
        s.up,
        cfg.icp,
        cfg.seed,
        view=s.after,
        push_shift=s.push_shift if pushed else None,
    )
    reloc_s = time.perf_counter() - ts
    outcome = verify(hyp, reloc.result.T, s, cfg)
    outcome.relocalisation_start = reloc.start
    outcome.before = hyp
    outcome.seconds = time.perf_counter() - ts
    if (
        retry
        and on_static(hyp, outcome.T_motion, s, cfg)
        and not (pushed and agrees_with_push(hyp, outcome.T_motion, s, cfg))
    ):
        landing = near_pixels(
            s.after, s.valid, transform(outcome.T_motion, hyp.points_world),
            cfg.verify.extend_step_m,
        )  # fmt: skip
        new = elsewhere(outcome, landing, s, cfg, pushed=pushed)
        # the new place must match about as well as the first (as in a contest)
        limit = max(cfg.contest_max_score_m, cfg.contest_score_ratio * outcome.score_m)
        if new.accepted and new.score_m <= limit:
            new.seconds += outcome.seconds
            return new, reloc_s
        outcome.seconds += new.seconds
    return outcome, reloc_s


def agrees_with_push(hyp: Hypothesis, T: np.ndarray, s: Search, cfg: TrackerConfig) -> bool:
    """Whether ``hyp`` moved by ``T`` went where the push sent it (``push_along``,
    ``push_across``); False when the push is unknown (``s.push_shift`` None; only it and
    ``s.up`` are read)."""
    if s.push_shift is None or cfg.push_across <= 0:
        return False
    along, across, length = along_push(hyp.points_world, T, s.push_shift, s.up)
    if length < 1e-6:
        return False
    lo, hi = cfg.push_along
    return lo * length <= along <= hi * length and across <= cfg.push_across * length


def on_static(hyp: Hypothesis, T: np.ndarray, s: Search, cfg: TrackerConfig) -> bool:
    """Whether ``hyp`` moved by ``T`` moved and matches well but lands on more than
    ``verify.max_foreign_unchanged`` of unchanged space away from its old place."""
    vc = cfg.verify
    if vc.max_foreign_unchanged >= 1.0 or mean_displacement(T, hyp.points_world) <= (
        vc.min_motion_m
    ):
        return False
    ver = verify_points(hyp, T, s.after, s.full_tree, s.valid, s.change.changed_after, vc, cfg.icp)
    return ver.score_m <= vc.max_score_m and ver.foreign_unchanged > vc.max_foreign_unchanged


def verify(
    hyp: Hypothesis,
    T: np.ndarray,
    s: Search,
    cfg: TrackerConfig,
    min_motion_m: float | None = None,
) -> HypothesisOutcome:
    """The outcome of ``hyp`` moved by ``T``: accepted when it moved more than
    ``min_motion_m`` (default ``verify.min_motion_m``), matched within
    ``verify.max_score_m``, landed on at least ``verify.min_changed_fraction`` changed space
    and verified ``verify.min_points``; an accepted one is extended (:func:`grow`)."""
    if min_motion_m is None:
        min_motion_m = cfg.verify.min_motion_m
    motion = mean_displacement(T, hyp.points_world)
    ver = verify_points(
        hyp, T, s.after, s.full_tree, s.valid, s.change.changed_after, cfg.verify, cfg.icp
    )
    reasons = []
    if motion <= min_motion_m:
        reasons.append(f"moved {motion * 100:.1f} cm ≤ {min_motion_m * 100:.0f} cm")
    if ver.score_m > cfg.verify.max_score_m:
        reasons.append(f"match distance {ver.score_m * 100:.2f} cm too large")
    if ver.changed_fraction < cfg.verify.min_changed_fraction:
        reasons.append(f"only {ver.changed_fraction:.0%} in changed space")
    if int(ver.verified.sum()) < cfg.verify.min_points:
        reasons.append(f"only {int(ver.verified.sum())} points verified")
    accepted = not reasons
    result = None
    if accepted:
        result = grow(hyp, T, ver.matched_index[ver.verified], ver.verified, s, cfg)
    return HypothesisOutcome(
        hypothesis_id=hyp.id,
        source=hyp.source,
        T_motion=T,
        motion_m=motion,
        score_m=ver.score_m,
        changed_fraction=ver.changed_fraction,
        accepted=accepted,
        reason="; ".join(reasons),
        verified=ver.verified,
        result=result,
    )


def grow(
    hyp: Hypothesis,
    T: np.ndarray,
    seeds: np.ndarray,
    verified: np.ndarray,
    s: Search,
    cfg: TrackerConfig,
) -> Hypothesis:
    """The accepted result of ``hyp``: the after pixels its ``verified`` points matched
    (``seeds``, with one more confirmation each) and the changed pixels they extend to
    (candidates, no confirmation), over the surface that continues the object's core
    (``verify.continuous_extension``) among the points that moved consistently with ``T``
    (``verify.consistent_extension``)."""
    after, pool = s.after, s.pool
    conf_src = hyp.confirmations[verified] + 1
    uniq = np.unique(seeds)
    conf = np.zeros(len(uniq), dtype=np.int32)
    np.maximum.at(conf, np.searchsorted(uniq, seeds), conf_src.astype(np.int32))
    pool_h = pool
    if cfg.verify.consistent_extension and s.before_tree is not None:
        pix = np.flatnonzero(pool)
        ok = motion_consistent(pix, T, after, s.before, s.before_tree, cfg.verify.point_distance_m)
        pool_h = np.zeros_like(pool)
        pool_h[pix[ok]] = True
    if cfg.verify.continuous_extension:
        if hyp.core is None or hyp.core_chroma is None:  # first accepted push
            core_idx = uniq
            core_chroma = colour_set(after.chroma[uniq])
        else:
            core_idx = np.unique(seeds[hyp.core[verified]])
            core_chroma = hyp.core_chroma
            if len(core_idx) < cfg.verify.min_core_points:
                # the faces first verified turned away: every verified point is
                # the object's core now, its colours the core's too
                core_idx = uniq
                core_chroma = np.unique(
                    np.vstack([core_chroma, colour_set(after.chroma[uniq])]), axis=0
                )
        if s.normals.value is None:
            s.normals.value = pixel_normals(after)
        kept, cand = connected_extension(
            uniq, core_idx, core_chroma, after, pool_h, cfg.verify, s.normals.value
        )
        keep = np.isin(uniq, kept)
        uniq, conf = uniq[keep], conf[keep]
    else:
        core_idx = uniq
        core_chroma = colour_set(after.chroma[uniq])
        cand = extend(uniq, after, pool_h, cfg.verify)
    pix = np.concatenate([uniq, cand])
    confirmations = np.concatenate([conf, np.zeros(len(cand), dtype=np.int32)])
    result = hypothesis_from_pixels(after, pix, hyp.source, hyp.id, confirmations)
    result.pushes_moved = hyp.pushes_moved + 1
    result.core = np.isin(pix, core_idx)
    result.core_chroma = core_chroma
    return result


def elsewhere(
    outcome: HypothesisOutcome,
    gone: np.ndarray,
    s: Search,
    cfg: TrackerConfig,
    pushed: bool = False,
) -> HypothesisOutcome:
    """The outcome's hypothesis relocalised and verified without the after pixels ``gone``
    (with the push's starts when it is the ``pushed`` one)."""
    hyp = outcome.before
    assert hyp is not None
    ts = time.perf_counter()
    keep_v = s.valid[~np.isin(s.valid, gone)]
    keep_s = s.search_idx[~np.isin(s.search_idx, gone)]
    w = cfg.icp.colour_weight_m
    pts, chroma = s.after.points_world, s.after.chroma
    pool_r = s.pool.copy()
    pool_r[gone] = False
    without = replace(
        s,
        full_tree=ColourTree(pts[keep_v], chroma[keep_v], w),
        search_tree=ColourTree(pts[keep_s], chroma[keep_s], w),
        valid=keep_v,
        search_idx=keep_s,
        pool=pool_r,
    )
    new, _ = relocalise_and_verify(hyp, without, cfg, pushed=pushed)
    new.relocalisation_start = "elsewhere/" + new.relocalisation_start
    new.seconds = time.perf_counter() - ts
    return new


def slide_only(o: HypothesisOutcome, cfg: TrackerConfig) -> bool:
    """Whether a relocalisation matched cleanly (within ``poor_match_m``) by a motion too
    small to verify: the hypothesis moved as one, only a little (not a compromise between
    two objects that moved differently, which matches poorly)."""
    return o.score_m <= cfg.poor_match_m and o.motion_m <= cfg.verify.min_motion_m


def slid(
    t: Hypothesis,
    outcomes: list[HypothesisOutcome],
    s: Search,
    still_m: float,
    cfg: TrackerConfig,
) -> Hypothesis | None:
    """The followed hypothesis ``t`` where its own relocalisation put it, when that
    matched cleanly (score within ``poor_match_m``) and clearly better than in place
    (below ``moved_better`` × ``still_m``, its in-place score) by a motion too small to
    verify (at most ``verify.min_motion_m``): verified and extended there as after an
    accepted push, the motion test waived (it tells an object from noise; this one is
    known to be an object) and its points verified in unchanged space too. ``None``
    otherwise or when it fails the other tests."""
    o = next((o for o in outcomes if o.before is t), None)
    if o is None or not slide_only(o, cfg):
        return None
    if o.score_m >= cfg.moved_better * still_m:
        return None
    # a slide leaves much of the object on its old place, where nothing changed: its
    # matched points there are verified too (candidates still only in changed space)
    anywhere = replace(s.change, changed_after=np.ones_like(s.change.changed_after))
    res = verify(t, o.T_motion, replace(s, change=anywhere), cfg, min_motion_m=-1.0)
    return res.result if res.accepted else None
