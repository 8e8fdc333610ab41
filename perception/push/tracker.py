"""The push tracker: hypotheses before a push, change, relocalisation and verification after.

:class:`PushTracker` is a pure class; :class:`~perception.push.session.PushSession` drives one
across the pushes of an object (for the perception service and ``interseg eval push``)::

    tracker = PushTracker()
    hyps = tracker.observe_before(frame)        # initial hypotheses (or the tracked object)
    ...  # push one of them
    analysis = tracker.observe_after(frame2)    # what moved, accepted, segment masks

The after frame becomes the next before frame, so pushes can be chained; a fresh
``observe_before`` call replaces it (e.g. after the head moved).

:meth:`PushTracker.observe_after` runs the stages of :mod:`perception.push.tracking` in turn:
the hypotheses to analyse (:mod:`~perception.push.tracking.state`), their relocalisation and
verification (:mod:`~perception.push.tracking.relocalisation`), the contest for a place two
landed on (:mod:`~perception.push.tracking.contest`), grouping into objects
(:mod:`~perception.push.tracking.grouping`) and the claims of neighbours on the followed
object's points (:mod:`~perception.push.tracking.claims`).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from bus.errors import InputError
from bus.messages import RgbdFrame
from perception.push.change import ChangeResult, detect_change
from perception.push.cloud import OrganisedCloud, fit_support_plane, organise
from perception.push.colour_icp import colour_scale, evaluate
from perception.push.hypotheses import generate_hypotheses
from perception.push.tracking.claims import cut_apart, moved_apart
from perception.push.tracking.config import TrackerConfig
from perception.push.tracking.contest import (
    last_accepted,
    moved_elsewhere,
    occupant,
    resolve_contest,
    within_reach,
)
from perception.push.tracking.grouping import group, pushed_moved, stayed_or_proxy
from perception.push.tracking.relocalisation import (
    AfterView,
    Search,
    SearchContext,
    build_search,
    relocalise_and_verify,
    slid,
    slide_only,
)
from perception.push.tracking.state import TrackerState, candidates, parts
from perception.push.types import Hypothesis, HypothesisOutcome, PushAnalysis
from perception.push.verify import height_threshold

__all__ = [
    "MOSTLY_ON",
    "PushTracker",
    "SearchContext",
    "TrackerConfig",
    "analyse_push",
    "pushed_hypothesis",
]

log = logging.getLogger(__name__)


class PushTracker:
    """Segment unknown objects by pushing them (Schiebener et al., §III–IV).

    Args:
        config: parameters.
    """

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self.state = TrackerState()
        self.last_context: SearchContext | None = None

    # ------------------------------------------------------------------ state
    @property
    def tracked(self) -> list[Hypothesis]:
        """The object hypotheses being followed, most confirmed points first."""
        return list(self.state.tracked)

    @property
    def plane(self) -> np.ndarray | None:
        """(4,) supporting plane of the last before frame, world frame."""
        return self.state.plane

    @property
    def pushes(self) -> int:
        """Pushes observed that changed something."""
        return self.state.pushes

    @property
    def apart(self) -> set[frozenset[int]]:
        """Pairs of hypothesis ids that an earlier push moved differently."""
        return set(self.state.apart)

    def reset(self) -> None:
        """Forget every hypothesis and frame."""
        self.state = TrackerState()
        self.last_context = None

    # ------------------------------------------------------------------ before
    def observe_before(self, frame: RgbdFrame) -> list[Hypothesis]:
        """Take the frame before a push.

        Returns:
            The tracked hypotheses when an object is being followed, else fresh initial
            hypotheses (those higher than their surroundings), largest first.

        Raises:
            InputError: the frame has no valid depth.
        """
        st = self.state
        cloud = organise(frame)
        st.before = cloud
        st.before_tree = None
        st.plane = fit_support_plane(cloud)
        if st.tracked:
            return self.tracked
        st.initial = generate_hypotheses(cloud, st.plane, self.config.hypotheses, st.new_id)
        log.info("%d initial hypotheses", len(st.initial))
        return list(st.initial)

    # ------------------------------------------------------------------ after
    def observe_after(
        self,
        frame: RgbdFrame,
        pushed_id: int | None = None,
        push_vector: np.ndarray | None = None,
        view: AfterView | None = None,
    ) -> PushAnalysis:
        """Analyse the frame after a push against the frame before it.

        Args:
            frame: the frame after the push.
            pushed_id: id of the hypothesis that was pushed, when known; the object it moved
                with is then followed first (otherwise the one with most confirmed points,
                as in the paper). While following an object, that object counts as pushed.
            push_vector: (3,) the push's intended displacement of the pushed (or followed)
                hypothesis, metres, when known: its relocalisation also starts from there
                (:func:`~perception.push.colour_icp.push_starts`). Zeros count as unknown.
            view: ``frame`` organised with its colour tree, when already built (shared by
                the trackers that look at one frame); built here when None, or when its
                shape or colour weight do not fit.

        Raises:
            InputError: no before frame was observed, or the frame has no valid depth.
        """
        st = self.state
        if st.before is None or st.plane is None:
            raise InputError("observe_after called before observe_before: no frame before the push")
        push_shift = _push_shift(push_vector)
        t0 = time.perf_counter()
        cfg = self.config
        timings: dict[str, float] = {}
        view = _fitting_view(view, st.before, cfg)
        after = organise(frame) if view is None else view.cloud
        before, plane = st.before, st.plane
        change = detect_change(before, after, cfg.change)
        timings["change"] = time.perf_counter() - t0
        if not change.any_change:
            return self._unchanged(after, change, t0, timings)
        st.pushes += 1
        t1 = time.perf_counter()
        up = plane[:3]
        height_a = after.points_world @ up + plane[3]
        height_b = before.points_world @ up + plane[3]
        min_h = height_threshold(height_b[before.valid], cfg.verify)
        above_a = after.valid & (np.nan_to_num(height_a, nan=-1.0) > min_h)
        above_b = before.valid & (np.nan_to_num(height_b, nan=-1.0) > min_h)
        tracking = bool(st.tracked)
        queue = candidates(st, before, change, above_b, cfg, pushed_id)
        timings["hypotheses"] = time.perf_counter() - t1

        t2 = time.perf_counter()
        search = build_search(
            before, after, change, up, above_a, push_shift, cfg, before_tree=st.before_tree,
            full_tree=None if view is None else view.full_tree,
        )  # fmt: skip
        timings["trees"] = time.perf_counter() - t2
        self.last_context = search.context()

        focus = pushed_id if pushed_id is not None else (st.tracked[0].id if tracking else None)
        outcomes = self._relocalise_all(queue, search, focus, tracking, timings)
        if cfg.exclusive and focus is not None:
            ts = time.perf_counter()
            if tracking:
                self._add_rivals(outcomes, focus, search, change, above_b)
            resolve_contest(outcomes, focus, search, cfg)
            timings["contest"] = time.perf_counter() - ts

        if pushed_id is None and tracking:
            pushed_id = st.tracked[0].id
        objects, others_moved = self._objects(outcomes, pushed_id, search, tracking)
        analysis = self._follow(objects, outcomes, others_moved, search, tracking)
        st.before = after
        st.before_tree = search.full_tree  # the next push's tree over its before points
        analysis.change = change
        analysis.seconds = time.perf_counter() - t0
        analysis.timings_s = timings
        return analysis

    # ------------------------------------------------------------------ stages
    def _unchanged(
        self, after: OrganisedCloud, change: ChangeResult, t0: float, timings: dict[str, float]
    ) -> PushAnalysis:
        """Nothing changed: the after frame is the next before frame; a followed object is
        where it was."""
        h, w = after.image_shape
        empty = np.zeros((h, w), dtype=bool)
        self.state.before = after
        self.state.before_tree = None
        if self.state.tracked:  # nothing moved: the tracked object is where it was
            idx, inside = after.project(self.state.tracked[0].points_world)
            empty.reshape(-1)[idx[inside]] = True
        return PushAnalysis(
            changed=False,
            message=f"nothing changed ({change.changed_fraction:.2%} of the pixels): the push "
            "moved nothing",
            change=change,
            segment_mask=empty,
            seconds=time.perf_counter() - t0,
            timings_s=timings,
        )

    def _relocalise_all(
        self,
        queue: list[Hypothesis],
        search: Search,
        focus: int | None,
        tracking: bool,
        timings: dict[str, float],
    ) -> list[HypothesisOutcome]:
        """Relocalise and verify every candidate (the focus with its retry). A followed
        hypothesis that no longer moves as one held two objects that moved alike until now:
        its parts are relocalised on their own (the hypothesis then follows the part that
        matches, paper §IV-B)."""
        cfg = self.config
        st = self.state
        outcomes: list[HypothesisOutcome] = []
        t_rel = 0.0
        t_ver = 0.0
        queue = list(queue)
        split = False
        while queue:
            hyp = queue.pop(0)
            outcome, reloc_s = relocalise_and_verify(
                hyp, search, cfg, retry=hyp.id == focus, pushed=hyp.id == focus
            )
            t_rel += reloc_s
            t_ver += outcome.seconds - reloc_s
            outcomes.append(outcome)
            if (
                tracking
                and not split
                and hyp is st.tracked[0]
                and not outcome.accepted
                and not (cfg.follow_slide and slide_only(outcome, cfg))
            ):
                split = True
                queue = parts(hyp, search.before, cfg, st) + queue
        timings["relocalise"] = t_rel
        timings["verify"] = t_ver
        return outcomes

    def _add_rivals(
        self,
        outcomes: list[HypothesisOutcome],
        focus: int,
        search: Search,
        change: ChangeResult,
        above_b: np.ndarray,
    ) -> None:
        """While following (no other hypotheses were analysed): what stood where the object
        went, and what else the push moved within reach of it, relocalised as rivals for its
        place (none of the latter when the object was not accepted)."""
        cfg = self.config
        st = self.state
        before = search.before
        rivals = [occupant(outcomes, focus, before, above_b, cfg, st.new_id)]
        if cfg.tracking_rivals > 0 and last_accepted(outcomes, focus) is not None:
            moved = moved_elsewhere(st.tracked[0], before, change, above_b, cfg, st.new_id)
            rivals += within_reach(moved, outcomes, focus, cfg)
        for occ in rivals:
            if occ is None:
                continue
            o, _ = relocalise_and_verify(occ, search, cfg)
            outcomes.append(o)

    def _objects(
        self,
        outcomes: list[HypothesisOutcome],
        pushed_id: int | None,
        search: Search,
        tracking: bool,
    ) -> tuple[list[Hypothesis], int]:
        """The objects this push moved, the followed one first, and how many moved while the
        pushed object stayed in place (then none is followed)."""
        cfg = self.config
        st = self.state
        stayed = False
        if pushed_id is not None and not pushed_moved(outcomes, pushed_id):
            # the pushed hypothesis was not verified: follow the accepted hypothesis holding
            # most of its points; none, or it still matches in place: what moved was something
            # else (the hand met another object) and is not followed
            pushed_hyp = (
                st.tracked[0]
                if tracking
                else next((hy for hy in st.initial if hy.id == pushed_id), None)
            )
            if pushed_hyp is not None:
                stayed, proxy = stayed_or_proxy(pushed_hyp, outcomes, search.full_tree, cfg)
                if not stayed and proxy is not None:
                    pushed_id = proxy
        objects = group(outcomes, cfg, pushed_id, search)
        others_moved = 0
        if stayed and objects:
            others_moved, objects = len(objects), []
        if tracking and objects:
            # after the first push only the best-confirmed moving object is followed
            objects = objects[:1] if st.pushes >= 2 else objects
        if cfg.cut_apart and objects and tracking:
            objects[0] = cut_apart(objects[0], outcomes, st.apart, cfg)
        if cfg.cut_apart:
            st.apart |= moved_apart(objects, outcomes, cfg)
        return objects, others_moved

    def _follow(
        self,
        objects: list[Hypothesis],
        outcomes: list[HypothesisOutcome],
        others_moved: int,
        search: Search,
        tracking: bool,
    ) -> PushAnalysis:
        """What is followed from now on, and the analysis of the push (its change, seconds
        and timings are the caller's to fill in)."""
        cfg = self.config
        st = self.state
        after = search.after
        h, w = after.image_shape
        kept_in_place = False
        slid_to: Hypothesis | None = None
        if tracking and not objects:
            # the followed object did not move (the push missed it): it stays where it was
            # (its points still match the cloud where they were)
            t = st.tracked[0]
            still = evaluate(t.points_world, t.chroma, search.full_tree, np.eye(4), cfg.icp)
            if cfg.follow_slide:
                slid_to = slid(t, outcomes, search, still.score_m, cfg)
            kept_in_place = slid_to is None and still.score_m <= cfg.verify.max_score_m
        segment = np.zeros((h, w), dtype=bool)
        if kept_in_place:
            idx, inside = after.project(st.tracked[0].points_world)
            segment.reshape(-1)[idx[inside]] = True
            st.tracked = st.tracked[:1]
        elif slid_to is not None:
            st.tracked = [slid_to]
            segment = slid_to.mask((h, w))
        else:
            st.tracked = objects
            if objects:
                segment = objects[0].mask((h, w))
        n_acc = sum(o.accepted for o in outcomes)
        if slid_to is not None:
            msg = "the followed object moved too little to verify it; followed where it slid"
        elif objects:
            msg = (
                f"{n_acc} of {len(outcomes)} hypotheses moved and verified; "
                f"{len(objects)} object(s), best {objects[0].n_confirmed} confirmed points"
            )
        elif others_moved:
            msg = (
                f"the pushed object stayed in place; {others_moved} other object(s) moved "
                "and are not followed"
            )
        else:
            msg = f"something changed but none of {len(outcomes)} hypotheses was verified"
        return PushAnalysis(
            changed=True,
            message=msg,
            change=search.change,
            outcomes=outcomes,
            objects=objects,
            segment_mask=segment,
        )


def _push_shift(push_vector: np.ndarray | None) -> np.ndarray | None:
    """The push's intended displacement as (3,) float64, None when unknown or zero.

    Raises:
        InputError: not 3 finite numbers.
    """
    if push_vector is None:
        return None
    push_shift = np.asarray(push_vector, dtype=np.float64).reshape(-1)
    if push_shift.shape != (3,) or not np.isfinite(push_shift).all():
        raise InputError(f"push_vector must be 3 finite numbers (metres), got {push_vector!r}")
    if not push_shift.any():
        return None
    return push_shift


def analyse_push(
    before: RgbdFrame,
    after: RgbdFrame,
    config: TrackerConfig | None = None,
    target_mask: np.ndarray | None = None,
    push_vector: np.ndarray | None = None,
) -> PushAnalysis:
    """One-shot analysis of a push from its two frames.

    Generates hypotheses on ``before``, then analyses ``after``; see :class:`PushTracker`.

    Args:
        before, after: the frames before and after the push.
        config: parameters.
        target_mask: (H, W) or (H*W,) bool of ``before``: the segment that was pushed. The
            hypothesis on it (:func:`pushed_hypothesis`) counts as the pushed one.
        push_vector: (3,) the push's intended displacement of the target, metres.

    Raises:
        InputError: a frame without valid depth, a mask that does not fit ``before``, or a
            push vector that is not 3 finite numbers.
    """
    tracker = PushTracker(config)
    hyps = tracker.observe_before(before)
    pushed = None
    if target_mask is not None:
        mask = np.asarray(target_mask)
        h, w = before.shape
        if mask.shape not in ((h, w), (h * w,)):
            raise InputError(
                f"target mask {mask.shape} does not fit the frame before the push {before.shape}"
            )
        pushed = pushed_hypothesis(hyps, mask.astype(bool).reshape(-1))
    return tracker.observe_after(after, pushed, push_vector=push_vector)


#: A hypothesis with at least this share of its pixels on a pushed segment stands for it
#: before any that merely has half (:func:`pushed_hypothesis`).
MOSTLY_ON = 0.75


def pushed_hypothesis(
    hyps: list[Hypothesis], target: np.ndarray, mostly: float = MOSTLY_ON
) -> int | None:
    """Id of the hypothesis standing for a pushed segment: of those with at least ``mostly``
    of their pixels on it, the one with most on it; when there is none, of those with at
    least half on it (None: none).

    A hypothesis barely half on the segment holds much of a neighbour too (feature groups on
    a plane two touching objects share): pushed at its middle it pushes both, and it is
    relocalised as neither (measurements: ``docs/tuning.md``).

    Args:
        hyps: hypotheses of the frame before the push.
        target: (H*W,) bool, the pushed segment's pixels in that frame.
        mostly: the share on the segment that makes a hypothesis preferred.
    """
    best: tuple[tuple[bool, int], int] | None = None
    for h in hyps:
        n = len(h.pixel_index)
        n_on = int(target[h.pixel_index].sum())
        if not n or 2 * n_on < n:
            continue
        key = (n_on >= mostly * n, n_on)
        if best is None or key > best[0]:
            best = (key, h.id)
    return None if best is None else best[1]


def _fitting_view(
    view: AfterView | None, before: OrganisedCloud, cfg: TrackerConfig
) -> AfterView | None:
    """``view`` when it fits the frame before (its image shape) and the colour weight, else None."""
    if view is None:
        return None
    if tuple(view.cloud.image_shape) != tuple(before.image_shape):
        return None
    return view if view.full_tree.scale == colour_scale(cfg.icp.colour_weight_m) else None
