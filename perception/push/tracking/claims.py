"""Claims between neighbours: which points of the followed result belong to a neighbour.

Growth from the followed object's verified points runs through any surface it shares with a
touching neighbour of its colour. A neighbour that a push moved differently is a separate
object for good (:func:`moved_apart`, paper §IV-B); a later push that moves the two as one
no longer lets the object's result keep the candidates lying on that neighbour
(:func:`cut_apart`). Only a neighbour whose own hypothesis was accepted and landed beside the
object, not on it, takes points (:func:`claimants`).
"""

from __future__ import annotations

import logging
from collections.abc import Iterator

import numpy as np
from scipy.spatial import cKDTree

from perception.push.colour_icp import transform
from perception.push.tracking.config import TrackerConfig
from perception.push.tracking.geometry import motion_gap, subset
from perception.push.types import Hypothesis, HypothesisOutcome

log = logging.getLogger(__name__)


def claimants(
    p: HypothesisOutcome, own: np.ndarray, outcomes: list[HypothesisOutcome], cfg: TrackerConfig
) -> Iterator[tuple[HypothesisOutcome, np.ndarray]]:
    """The accepted hypotheses other than ``p`` that may take points from its result,
    with the after pixels each verified: held points before the push, matched within
    ``claim_max_score_m``, verified something and at most ``claim_overlap`` of it on the
    result's confirmed pixels ``own`` (more: it landed on the object, not beside it)."""
    for o in outcomes:
        if o is p or not o.accepted or o.result is None or o.before is None:
            continue
        if len(o.before) == 0 or o.hypothesis_id == p.hypothesis_id:
            continue
        if o.score_m > cfg.claim_max_score_m:
            continue
        claimed = o.result.pixel_index[o.result.confirmations > 0]
        if len(claimed) == 0 or np.isin(claimed, own).mean() > cfg.claim_overlap:
            continue
        yield o, claimed


def moved_apart(
    objects: list[Hypothesis], outcomes: list[HypothesisOutcome], cfg: TrackerConfig
) -> set[frozenset[int]]:
    """The pairs of this push's objects (ids) whose motions differed by more than
    ``apart_motion_m`` on either one's points: separate objects, whatever later pushes
    do to them (paper §IV-B: objects that moved differently are separated by their
    motions)."""
    by_result = {id(o.result): o for o in outcomes if o.accepted and o.result is not None}
    moved = [by_result[id(h)] for h in objects if id(h) in by_result]
    pairs: set[frozenset[int]] = set()
    for i, a in enumerate(moved):
        for b in moved[i + 1 :]:
            if a.before is None or b.before is None or a.hypothesis_id == b.hypothesis_id:
                continue
            diffs = [
                motion_gap(a.T_motion, b.T_motion, pts)
                for pts in (a.before.points_world, b.before.points_world)
                if len(pts)
            ]
            if diffs and min(diffs) > cfg.apart_motion_m:
                log.info(
                    "hypotheses %d and %d moved apart by %.1f cm",
                    a.hypothesis_id,
                    b.hypothesis_id,
                    100 * min(diffs),
                )
                pairs.add(frozenset((a.hypothesis_id, b.hypothesis_id)))
    return pairs


def cut_apart(
    obj: Hypothesis,
    outcomes: list[HypothesisOutcome],
    apart: set[frozenset[int]],
    cfg: TrackerConfig,
) -> Hypothesis:
    """The followed result without its candidates (unconfirmed points) that lie on a
    neighbour an earlier push moved apart from it (a pair in ``apart``, see
    :func:`moved_apart`): within ``verify.point_distance_m`` of the points the neighbour
    held before this push, moved by its motion, and less than ``apart_nearer`` times as far
    from them as from the object's (moved by its own). A touching neighbour that moves as
    one with the object from the second push on is grown into through the surface they
    share; the earlier push told the two apart. Only a :func:`claimants` neighbour takes
    points."""
    p = next((o for o in outcomes if o.result is obj and o.before is not None), None)
    cand = obj.confirmations == 0
    if p is None or p.before is None or len(p.before) == 0 or not cand.any():
        return obj
    if not any(p.hypothesis_id in pair for pair in apart):
        return obj
    d_own, _ = cKDTree(transform(p.T_motion, p.before.points_world)).query(obj.points_world[cand])
    drop = np.zeros(int(cand.sum()), dtype=bool)
    for o, _claimed in claimants(p, obj.pixel_index[~cand], outcomes, cfg):
        if frozenset((p.hypothesis_id, o.hypothesis_id)) not in apart:
            continue
        assert o.before is not None
        d_other, _ = cKDTree(transform(o.T_motion, o.before.points_world)).query(
            obj.points_world[cand]
        )
        # on the neighbour's surface, and clearly nearer to it than to the object
        drop |= (d_other < cfg.verify.point_distance_m) & (d_other < cfg.apart_nearer * d_own)
    if not drop.any():
        return obj
    keep = np.ones(len(obj), dtype=bool)
    keep[np.flatnonzero(cand)[drop]] = False
    out = subset(obj, keep)
    p.result = out
    return out
