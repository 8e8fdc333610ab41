"""The relocalisation contest: one place after the push for one place before it.

An identical copy or a same-coloured neighbour the push moved too can fit where the pushed
object went as well as the object does; colour and shape cannot tell them apart, but the
motions can. While an object is followed, what stood where it landed (:func:`occupant`) and
what else the push moved within reach of it (:func:`moved_elsewhere`, :func:`within_reach`)
are relocalised as rivals; :func:`resolve_contest` then settles the focus' place by the smaller
total motion.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree

from perception.push.change import ChangeResult
from perception.push.cloud import OrganisedCloud
from perception.push.hypotheses import hypothesis_from_pixels
from perception.push.tracking.config import TrackerConfig
from perception.push.tracking.geometry import near_share, width_m
from perception.push.tracking.relocalisation import Search, agrees_with_push, elsewhere
from perception.push.types import Hypothesis, HypothesisOutcome
from perception.push.xmeans import xmeans

log = logging.getLogger(__name__)

#: Relocalise an outcome's hypothesis without the after pixels given (the bool: it is the
#: pushed one, so the push's starts are tried too); :func:`~.relocalisation.elsewhere`.
Relocate = Callable[[HypothesisOutcome, np.ndarray, bool], HypothesisOutcome]


def last_accepted(outcomes: list[HypothesisOutcome], focus: int) -> int | None:
    """Index of the last accepted outcome of hypothesis ``focus`` with a result."""
    return next(
        (
            i
            for i in range(len(outcomes) - 1, -1, -1)
            if outcomes[i].hypothesis_id == focus
            and outcomes[i].accepted
            and outcomes[i].result is not None
            and outcomes[i].before is not None
        ),
        None,
    )


def _rival(
    p: HypothesisOutcome, outcomes: list[HypothesisOutcome], cfg: TrackerConfig
) -> int | None:
    """Index of the outcome contesting ``p``'s place: accepted, from elsewhere before the
    push (sharing at most ``contest_shared`` of the points either way), matched within
    ``contest_max_score_m``, holding ``contest_overlap`` of ``p``'s result and moved at
    least ``contest_margin_m`` less; of those the one that moved least."""
    assert p.result is not None and p.before is not None
    step = cfg.verify.extend_step_m
    p_tree = cKDTree(p.before.points_world)
    rival: int | None = None
    for oi, o in enumerate(outcomes):
        if o is p or not o.accepted or o.result is None or o.before is None:
            continue
        if len(o.before) == 0 or o.motion_m >= p.motion_m - cfg.contest_margin_m:
            continue
        if o.score_m > cfg.contest_max_score_m:
            continue
        if np.isin(p.result.pixel_index, o.result.pixel_index).mean() < cfg.contest_overlap:
            continue
        if near_share(p_tree, o.before.points_world, step) > cfg.contest_shared:
            continue
        o_tree = cKDTree(o.before.points_world)
        if near_share(o_tree, p.before.points_world, step) > cfg.contest_shared:
            continue
        if rival is None or o.motion_m < outcomes[rival].motion_m:
            rival = oi
    return rival


def resolve_contest(
    outcomes: list[HypothesisOutcome],
    focus: int,
    search: Search,
    cfg: TrackerConfig,
    relocate: Relocate | None = None,
) -> None:
    """One place after the push for one place before it: settle the focus' place; in place.

    When an accepted hypothesis from elsewhere before the push (sharing at most
    ``contest_shared`` of the points either way) that matched well (score at most
    ``contest_max_score_m``) lands where the focus landed (holding ``contest_overlap`` of
    its result) by a shorter motion, one of the two is wrong. Each is relocalised and
    verified again without the other's result (``relocate``, by default
    :func:`~.relocalisation.elsewhere` in ``search``); the pair of places with the smaller
    total motion wins (a place the other cannot leave for an accepted one counts as
    infinitely far). The losing outcome is replaced by its new one. A focus that went where
    the push sent it (:func:`~.relocalisation.agrees_with_push`) is not contested.
    """
    if relocate is None:

        def relocate(o: HypothesisOutcome, gone: np.ndarray, pushed: bool) -> HypothesisOutcome:
            return elsewhere(o, gone, search, cfg, pushed=pushed)

    pi = last_accepted(outcomes, focus)
    if pi is None:
        return
    p = outcomes[pi]
    assert p.result is not None and p.before is not None
    rival = _rival(p, outcomes, cfg)
    if rival is None or agrees_with_push(p.before, p.T_motion, search, cfg):
        return  # (the focus went where the push sent it: it keeps its place)
    o = outcomes[rival]
    assert o.result is not None
    p_new = relocate(p, o.result.pixel_index, True)
    o_new = relocate(o, p.result.pixel_index, False)

    def far(x: HypothesisOutcome, was: HypothesisOutcome) -> float:
        # a new place must match well, or about as well as the contested one
        limit = max(cfg.contest_max_score_m, cfg.contest_score_ratio * was.score_m)
        good = x.accepted and x.score_m <= limit
        return x.motion_m if good else float(np.inf)

    keep = p.motion_m + far(o_new, o)
    switch = far(p_new, p) + o.motion_m
    if cfg.contest_fallback and not (np.isfinite(keep) or np.isfinite(switch)):
        # neither pair of places passes the close-match limit: the pair that passes the
        # acceptance tests at all (holding half the points), with the smaller total motion
        def held(x: HypothesisOutcome, was: HypothesisOutcome) -> float:
            # accepted, and verifying at least half as many points as the contested place
            n_was = was.result.n_confirmed if was.result is not None else 0
            ok = x.accepted and x.result is not None and 2 * x.result.n_confirmed >= n_was
            return x.motion_m if ok else float(np.inf)

        keep = p.motion_m + held(o_new, o)
        switch = held(p_new, p) + o.motion_m
        log.info("contest fallback: neither pair matches closely; acceptance alone")
    log.info(
        "hypothesis %d and %d landed on one place: total motion %.2f m keeping it, "
        "%.2f m giving it up",
        p.hypothesis_id,
        o.hypothesis_id,
        keep,
        switch,
    )
    if switch < keep:
        outcomes[pi] = p_new
    elif np.isfinite(keep):
        outcomes[rival] = o_new


def moved_elsewhere(
    followed: Hypothesis,
    before: OrganisedCloud,
    change: ChangeResult,
    above_b: np.ndarray,
    cfg: TrackerConfig,
    new_id: Callable[[], int],
) -> list[Hypothesis]:
    """While following an object: x-means clusters of the changed points before the push
    away from it (other objects the push moved), the ``tracking_rivals`` largest."""
    t = followed
    mask = change.changed_before & above_b
    mask[t.pixel_index] = False
    pool = np.flatnonzero(mask)
    if len(pool) < max(2 * cfg.xmeans_k[0], cfg.verify.min_points):
        return []
    pts = before.points_world[pool]
    d, _ = cKDTree(t.points_world).query(pts, distance_upper_bound=cfg.verify.extend_step_m)
    pool = pool[~np.isfinite(d)]
    if len(pool) < max(2 * cfg.xmeans_k[0], cfg.verify.min_points):
        return []
    labels = xmeans(before.points_world[pool], cfg.xmeans_k[0], cfg.xmeans_k[1], seed=cfg.seed)
    out = []
    for lab in np.unique(labels):
        pix = pool[labels == lab]
        if len(pix) >= cfg.verify.min_points and width_m(before.points_world[pix]) >= (
            cfg.min_width_m
        ):
            out.append(hypothesis_from_pixels(before, pix, "rival", new_id()))
    out.sort(key=len, reverse=True)
    return out[: cfg.tracking_rivals]


def within_reach(
    rivals: list[Hypothesis],
    outcomes: list[HypothesisOutcome],
    focus: int,
    cfg: TrackerConfig,
) -> list[Hypothesis]:
    """Of the :func:`moved_elsewhere` ``rivals``, those that can bear on the focus' place:
    none when the focus was not accepted (a rival then decides nothing: no contest, and it
    can hold none of the focus' points to stand in for it), else those with a point within
    ``2 × motion + verify.extend_step_m`` of the focus' points before the push or of its
    accepted result, ``motion`` its mean displacement (metres). A rival contests the place
    only by landing on the focus' result with a smaller motion, and groups with the focus only
    by overlapping its result; twice the motion bounds how far a rotated point moves further
    than the mean. In a full scene the change since a followed object's last look holds
    what other pushes moved across the table: those clusters are left out.
    """
    i = last_accepted(outcomes, focus)
    if i is None or not rivals:
        return []
    p = outcomes[i]
    assert p.result is not None and p.before is not None
    reach = 2.0 * p.motion_m + cfg.verify.extend_step_m
    place = np.concatenate([p.before.points_world, p.result.points_world])
    tree = cKDTree(place)
    kept = []
    for r in rivals:
        d, _ = tree.query(r.points_world, distance_upper_bound=reach)
        if np.isfinite(d).any():
            kept.append(r)
    return kept


def occupant(
    outcomes: list[HypothesisOutcome],
    focus: int,
    before: OrganisedCloud,
    above_b: np.ndarray,
    cfg: TrackerConfig,
    new_id: Callable[[], int],
) -> Hypothesis | None:
    """What the camera saw before the push where the followed hypothesis landed.

    The before-frame points (above the table) at the pixels of its accepted result that
    were not its own: when they are at least ``occupant_share`` of that result, something
    stood there (an identical copy the push nudged, or a static object behind); as a
    hypothesis of its own it competes for the place (:func:`resolve_contest`).
    """
    p = next(
        (
            o
            for o in reversed(outcomes)
            if o.hypothesis_id == focus
            and o.accepted
            and o.result is not None
            and o.before is not None
        ),
        None,
    )
    if p is None:
        return None
    assert p.result is not None and p.before is not None
    pix = p.result.pixel_index
    pix = pix[above_b[pix] & ~np.isin(pix, p.before.pixel_index)]
    if len(pix) < max(cfg.verify.min_points, cfg.occupant_share * len(p.result)):
        return None
    return hypothesis_from_pixels(before, pix, "occupant", new_id())
