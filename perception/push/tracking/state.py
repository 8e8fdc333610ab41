"""The tracker's state across the pushes of an object, and what each push analyses.

:class:`TrackerState` holds the frame before the next push, its table plane, the initial
hypotheses, the hypotheses being followed and the pairs of them a push told apart.
:func:`candidates` chooses the hypotheses a push's after frame is searched for: the followed
one (first), or the initial hypotheses lying mostly in changed space and new ones clustered
from the changed points; :func:`parts` splits a followed hypothesis that no longer moved as
one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception.push.change import ChangeResult
from perception.push.cloud import OrganisedCloud
from perception.push.colour_icp import ColourTree, colour_scale
from perception.push.hypotheses import hypothesis_from_pixels
from perception.push.tracking.config import TrackerConfig
from perception.push.tracking.geometry import dedupe, width_m
from perception.push.types import Hypothesis
from perception.push.xmeans import xmeans


@dataclass
class TrackerState:
    """What the tracker carries from one push to the next.

    Attributes:
        before: the cloud of the frame before the next push (None: none observed yet).
        plane: (4,) its supporting plane, world frame.
        initial: the hypotheses generated on the first before frame.
        tracked: the object hypotheses being followed, most confirmed points first.
        apart: pairs of tracked hypothesis ids that an earlier push moved differently.
        pushes: pushes that changed something.
        next_id: the id the next new hypothesis gets.
        before_tree: colour KD-tree over the valid points of ``before`` when the last push's
            search built it (its after cloud is ``before``); None: built when needed.
    """

    before: OrganisedCloud | None = None
    plane: np.ndarray | None = None
    initial: list[Hypothesis] = field(default_factory=list)
    tracked: list[Hypothesis] = field(default_factory=list)
    apart: set[frozenset[int]] = field(default_factory=set)
    pushes: int = 0
    next_id: int = 1
    before_tree: ColourTree | None = None

    def new_id(self) -> int:
        """A fresh hypothesis id."""
        i = self.next_id
        self.next_id += 1
        return i


def candidates(
    state: TrackerState,
    before: OrganisedCloud,
    change: ChangeResult,
    above_b: np.ndarray,
    cfg: TrackerConfig,
    pushed_id: int | None = None,
) -> list[Hypothesis]:
    """The hypotheses a push is analysed for, in order.

    While following: the followed hypotheses (the first one first). Otherwise the initial
    hypotheses with more than ``min_changed_share`` of their points in changed space and
    x-means clusters of the changed points above the table (``above_b``), the thin ones
    (under ``min_width_m``) left out; largest first, those mostly inside a larger one
    (``max_overlap``) dropped, at most ``max_analysed``. The pushed hypothesis is always
    analysed.
    """
    tracked = state.tracked
    if tracked:
        base = list(tracked)
    else:
        base = []
        for hyp in state.initial:
            idx, inside = before.project(hyp.points_world)
            share = float(np.mean(inside & change.changed_before[idx])) if len(hyp) else 0.0
            if share > cfg.min_changed_share:
                base.append(hyp)
    # new hypotheses: x-means on the changed points (before the push)
    pool = np.flatnonzero(change.changed_before & above_b)
    if len(pool) >= 2 * cfg.xmeans_k[0] and not tracked:
        labels = xmeans(before.points_world[pool], cfg.xmeans_k[0], cfg.xmeans_k[1], seed=cfg.seed)
        for lab in np.unique(labels):
            pix = pool[labels == lab]
            if len(pix) >= cfg.verify.min_points:
                base.append(hypothesis_from_pixels(before, pix, "xmeans", state.new_id()))
    base = [h for h in base if h in tracked or width_m(h.points_world) >= cfg.min_width_m]
    base.sort(key=len, reverse=True)
    if tracked:  # the followed hypothesis first: never dropped inside a larger one
        base.remove(tracked[0])
        base.insert(0, tracked[0])
    out = dedupe(base, cfg.max_overlap)[: cfg.max_analysed]
    pushed = [h for h in state.initial if h.id == pushed_id and h not in out]
    return pushed + out  # the pushed hypothesis is always analysed


def parts(
    hyp: Hypothesis, before: OrganisedCloud, cfg: TrackerConfig, state: TrackerState
) -> list[Hypothesis]:
    """The followed hypothesis split by x-means in position + colour (``split_k`` clusters,
    each of at least ``verify.min_points``), largest first; new ids from ``state``."""
    if len(hyp) < 2 * cfg.verify.min_points or hyp.core is None:
        return []
    feats = np.hstack(
        [
            hyp.points_world,
            colour_scale(cfg.icp.colour_weight_m) * hyp.chroma.astype(np.float64),
        ]
    )
    labels = xmeans(feats, cfg.split_k[0], cfg.split_k[1], seed=cfg.seed)
    out = []
    for lab in np.unique(labels):
        sel = labels == lab
        if sel.sum() < cfg.verify.min_points or sel.all():
            continue
        part = hypothesis_from_pixels(
            before,
            hyp.pixel_index[sel],
            "part",
            state.new_id(),
            hyp.confirmations[sel],
        )
        part.pushes_moved = hyp.pushes_moved
        part.core = hyp.core[sel]
        part.core_chroma = hyp.core_chroma
        out.append(part)
    out.sort(key=len, reverse=True)
    return out
