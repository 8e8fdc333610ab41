"""Grouping: which accepted hypotheses are one object, and which of them is followed.

Accepted hypotheses that end up on the same points, or overlap and share the motion, are one
object (:func:`group`); the object the pushed hypothesis moved with comes first, represented
by the pushed hypothesis or a better matched part of it (:func:`representative`). A pushed
hypothesis that was not accepted either stayed in place or moved with an accepted proxy
(:func:`stayed_or_proxy`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from perception.push.colour_icp import ColourTree, evaluate, transform
from perception.push.tracking.config import TrackerConfig
from perception.push.tracking.geometry import near_share
from perception.push.tracking.relocalisation import Search, agrees_with_push
from perception.push.types import Hypothesis, HypothesisOutcome


def pushed_moved(outcomes: list[HypothesisOutcome], pushed_id: int) -> bool:
    """Whether the pushed hypothesis was accepted as moved."""
    return any(o.accepted and o.hypothesis_id == pushed_id for o in outcomes)


def stayed_or_proxy(
    pushed_hyp: Hypothesis,
    outcomes: list[HypothesisOutcome],
    full_tree: ColourTree,
    cfg: TrackerConfig,
) -> tuple[bool, int | None]:
    """For a pushed hypothesis that was not accepted: whether it stayed in place, and the
    id of the accepted hypothesis holding most of its points (:func:`sharing`, None: none).

    It stayed when it still matches in place (within ``verify.max_score_m``) and, moved by
    its own relocalisation (more than ``verify.min_motion_m``) or by its proxy's motion, it
    does not match better than ``moved_better`` × its in-place score; or when it has no
    proxy. A large object pushed a little keeps much of itself in unchanged space and fails
    only that test: it moved, and is followed through its proxy.
    """
    stay = evaluate(pushed_hyp.points_world, pushed_hyp.chroma, full_tree, np.eye(4), cfg.icp)
    proxy = sharing(pushed_hyp, outcomes, cfg.verify.extend_step_m)
    moved_scores = [
        o.score_m
        for o in outcomes
        if o.hypothesis_id == pushed_hyp.id and o.motion_m > cfg.verify.min_motion_m
    ]
    via = next((o for o in outcomes if o.accepted and o.hypothesis_id == proxy), None)
    if via is not None:
        moved_scores.append(
            evaluate(
                pushed_hyp.points_world, pushed_hyp.chroma, full_tree, via.T_motion, cfg.icp
            ).score_m
        )
    moved_better = min(moved_scores, default=np.inf) < cfg.moved_better * stay.score_m
    stayed = (stay.score_m <= cfg.verify.max_score_m and not moved_better) or (proxy is None)
    return stayed, proxy


def group(
    outcomes: list[HypothesisOutcome],
    cfg: TrackerConfig,
    pushed_id: int | None = None,
    search: Search | None = None,
) -> list[Hypothesis]:
    """One hypothesis per object: the one with most confirmed points.

    Accepted hypotheses that end up mostly on the same points (symmetric objects can be
    matched with different rotations), or that overlap and share the motion, are one object;
    the others moved differently and are separate objects.
    """
    acc = [o for o in outcomes if o.accepted and o.result is not None]
    acc.sort(key=lambda o: -(o.result.n_confirmed if o.result is not None else 0))
    groups: list[tuple[HypothesisOutcome, np.ndarray]] = []
    members: list[list[HypothesisOutcome]] = []
    pushed_group: int | None = None
    for o in acc:
        assert o.result is not None
        ref_pts = o.result.points_world
        same = False
        for gi, (g, _) in enumerate(groups):
            assert g.result is not None
            # apply both motions to this hypothesis' old points (approximated by moving the
            # new points back with its own motion) and compare
            back = transform(np.linalg.inv(o.T_motion), ref_pts)
            diff = np.linalg.norm(transform(g.T_motion, back) - ref_pts, axis=1).mean()
            overlap = np.isin(o.result.pixel_index, g.result.pixel_index).mean()
            if overlap > 0.5 or (diff < cfg.same_motion_m and overlap > 0.2):
                same = True
                members[gi].append(o)
                if o.hypothesis_id == pushed_id:
                    pushed_group = gi
                break
        if not same:
            if o.hypothesis_id == pushed_id:
                pushed_group = len(groups)
            groups.append((o, ref_pts))
            members.append([o])
    if pushed_group is not None:  # the object that moved with the pushed hypothesis first,
        pushed = next(o for o in acc if o.hypothesis_id == pushed_id)  # represented by it
        rep = representative(pushed, acc, cfg, search)  # or a part of it that matched better
        if rep is not pushed:
            pushed = rep
            pushed_group = next(gi for gi, m in enumerate(members) if rep in m)
        groups.pop(pushed_group)
        groups.insert(
            0,
            (
                pushed,
                pushed.result.points_world if pushed.result is not None else np.zeros((0, 3)),
            ),
        )
    return [g.result for g, _ in groups if g.result is not None]


def representative(
    pushed: HypothesisOutcome,
    accepted: list[HypothesisOutcome],
    cfg: TrackerConfig,
    search: Search | None = None,
) -> HypothesisOutcome:
    """The accepted hypothesis to follow for the pushed one.

    The pushed one itself, unless it matched poorly (score above ``poor_match_m``) and an
    accepted one lying mostly within it before and after the push (``sub_share`` of its
    points) matched clearly better (score below ``better_match`` × the pushed one's); of
    those holding at least ``sub_share`` of the pushed hypothesis' points (its main
    object, not a neighbour it reached onto) the one holding most. A pushed hypothesis
    reaching over touching neighbours that moved a little differently matches worse than
    its part on one object. With ``rep_elsewhere`` one at least as large as the pushed
    one need not lie within it after the push: the same points matched clearly better
    somewhere else (a pushed hypothesis placed on a moved twin). With the ``search``
    (the push's displacement), a pushed hypothesis that went where the push sent it
    (:func:`~.relocalisation.agrees_with_push`) is not given up for one that did not (a
    larger hypothesis of the object matched onto a moved look-alike).
    """
    if pushed.before is None or len(pushed.before) == 0 or pushed.score_m <= cfg.poor_match_m:
        return pushed
    step = cfg.verify.extend_step_m
    tree = cKDTree(pushed.before.points_world)
    best, best_held = pushed, 0.0
    went = search is not None and agrees_with_push(pushed.before, pushed.T_motion, search, cfg)
    for o in accepted:
        if o is pushed or o.before is None or len(o.before) == 0:
            continue
        if went and search is not None and not agrees_with_push(o.before, o.T_motion, search, cfg):
            continue
        if o.score_m >= cfg.better_match * pushed.score_m:
            continue
        if near_share(tree, o.before.points_world, step) < cfg.sub_share:
            continue
        # and after it, unless it is at least as large: then the pushed hypothesis' own
        # relocalisation is the doubtful one
        larger = cfg.rep_elsewhere and len(o.before) >= len(pushed.before)
        if (
            not larger
            and pushed.result is not None
            and o.result is not None
            and np.isin(o.result.pixel_index, pushed.result.pixel_index).mean() < cfg.sub_share
        ):
            continue
        held = near_share(cKDTree(o.before.points_world), pushed.before.points_world, step)
        if held >= cfg.sub_share and held > best_held:
            best, best_held = o, held
    return best


def sharing(
    hyp: Hypothesis, outcomes: list[HypothesisOutcome], distance_m: float, share: float = 0.2
) -> int | None:
    """Id of the accepted hypothesis that (before the push) best shares ``hyp``'s points.

    Of those holding at least ``share`` of ``hyp``'s points (within ``distance_m``), the one
    with the most shared points on both sides (held share × the share of its own points near
    ``hyp``): a hypothesis spanning the pushed object and its neighbours holds as much of it as
    one on the object alone, but most of it lies elsewhere. ``None`` when none holds enough.
    """
    best, best_f = None, 0.0
    if len(hyp) == 0:
        return None
    hyp_tree = cKDTree(hyp.points_world)
    for o in outcomes:
        if not o.accepted or o.before is None or len(o.before) == 0:
            continue
        held = near_share(cKDTree(o.before.points_world), hyp.points_world, distance_m)
        if held < share:
            continue
        f = held * near_share(hyp_tree, o.before.points_world, distance_m)
        if f > best_f:
            best, best_f = o.hypothesis_id, f
    return best
