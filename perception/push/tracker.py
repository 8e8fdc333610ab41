"""The push tracker: hypotheses before a push, change, relocalisation and verification after.

:class:`PushTracker` is a pure class; :class:`~perception.push.session.PushSession` drives one
across the pushes of an object (for the perception service and ``interseg eval push``)::

    tracker = PushTracker()
    hyps = tracker.observe_before(frame)        # initial hypotheses (or the tracked object)
    ...  # push one of them
    analysis = tracker.observe_after(frame2)    # what moved, accepted, segment masks

The after frame becomes the next before frame, so pushes can be chained; a fresh
``observe_before`` call replaces it (e.g. after the head moved).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from dataclasses import dataclass, field, replace

import cv2
import numpy as np
from scipy.spatial import cKDTree

from bus.errors import InputError
from bus.messages import RgbdFrame
from perception.push.change import ChangeConfig, ChangeResult, detect_change
from perception.push.cloud import OrganisedCloud, fit_support_plane, organise
from perception.push.colour_icp import (
    ColourTree,
    IcpConfig,
    along_push,
    chroma_histogram,
    colour_scale,
    evaluate,
    relocalise,
    transform,
)
from perception.push.hypotheses import HypothesisConfig, generate_hypotheses, hypothesis_from_pixels
from perception.push.types import Hypothesis, HypothesisOutcome, PushAnalysis
from perception.push.verify import (
    VerifyConfig,
    connected_extension,
    extend,
    height_threshold,
    mean_displacement,
    motion_consistent,
    pixel_normals,
    verify_points,
)
from perception.push.xmeans import xmeans

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrackerConfig:
    """All parameters of the push pipeline.

    Attributes:
        change: change detection.
        icp: colour ICP and multi-start search.
        verify: acceptance, per-point verification and extension.
        hypotheses: initial hypothesis generation.
        min_changed_share: a hypothesis is analysed when more than this share of its points
            lies in changed space (paper: half).
        same_motion_m: two accepted motions closer than this (mean point displacement between
            them) belong to one object, metres.
        xmeans_k: cluster-count range of x-means on the changed points.
        search_dilate_px: the multi-start search target is the changed region grown by this.
        max_analysed: at most this many hypotheses are relocalised (largest first).
        max_overlap: a hypothesis sharing more than this share of its pixels with a larger one
            is not analysed separately.
        min_width_m: new hypotheses thinner than this (second principal extent) are slivers
            of change along an object's edge, not objects, metres.
        split_k: cluster-count range of x-means splitting a followed hypothesis that no longer
            moved as one.
        sub_share, better_match, poor_match_m: see :meth:`PushTracker._representative`.
        carve: cut better matched hypotheses that moved differently out of a poorly matched
            followed one (:meth:`PushTracker._carve`). Off: on the real-twin replays it changes
            little (all pushes FP 0.030 -> 0.028, ratio 0.878 both) but on bench_push's
            touching pairs that moved differently it cut the pushed box itself (ratio 0.936 ->
            0.564).
        colour_regions: besides the x-means clusters, the multi-start search is seeded at up
            to this many connected parts of the changed points whose colours the hypothesis
            has (histogram back-projection, nearest to its old place first): a moved object
            that x-means lumped with a larger neighbour is still found.
        colour_region_share: a chroma bin counts as the hypothesis' colour when it holds at
            least this share of its points.
        colour_region_min: a back-projected part needs at least this share of the
            hypothesis' point count (and 10 points).
        exclusive: one place after the push for one place before it: when a well matched
            hypothesis from elsewhere lands where the followed one landed by a shorter
            motion, the pair of places with the smaller total motion is kept
            (:meth:`PushTracker._resolve_contest`).
        contest_overlap: the rival holds at least this share of the followed result, …
        contest_shared: … shares at most this share of the points before the push either
            way (within ``verify.extend_step_m``), …
        contest_margin_m: … moved at least this much less, metres, …
        contest_max_score_m: … and matched within this, metres; a new place must match
            within this or ``contest_score_ratio`` × the contested place's score. 7 mm
            (was 5): seed 710's banana was placed 22 cm off on the yellow box it had
            pushed, which moved 7.5 cm and matched there at 6.4 mm, so it was no rival.
            Push 1 replayed from the eval-push dumps of seeds 630-734 (431 trials): that
            banana's two trials 0.00 -> 0.93 segmentation ratio (false positives 1.00 ->
            0.00), no other trial changed. Paired lockstep evals of the held-out seeds
            740-774 (156 trials, 11 changed): similar view 142 -> 143 of 154, different
            view 138 -> 139, occluded 140 either way (seed 744 obj 1 gained it, seed 770
            obj 1 lost it with push ratios equal to 2 places), relocalisation 0.973 ->
            0.975, push 3 ratio 0.927 either way, false positives 8 either way.
        moved_better: a pushed hypothesis that was not accepted did not stay in place when,
            moved by its own relocalisation (more than ``verify.min_motion_m``) or by its
            proxy's motion, it matches better than this × its in-place score.
        occupant_share: while following an object, the before-frame points where its result
            lies that were not its own compete for the place when they are at least this
            share of it (:meth:`PushTracker._occupant`).
        tracking_rivals: while following an object, up to this many x-means clusters of the
            changed points away from it are relocalised too, as rivals for its place
            (:meth:`PushTracker._moved_elsewhere`; 0: none).
        rep_elsewhere: see :meth:`PushTracker._representative`.
        cut_claimed: while following an object (push 2 on), :meth:`PushTracker._cut_claimed`:
            a touching same-coloured neighbour that moved differently is no longer grown into
            (seed 140's blue cube and blue can: push 2 FP 0.356 -> 0.043). bench_push_offline
            DIR -v over the eight dump sets (push 1/2/3 ratio/FP, off -> on): seeds 140-144
            0.946/0.098 0.945/0.064 0.936/0.091 -> 0.946/0.098 0.945/0.056 0.936/0.080,
            100-104 push 2 FP 0.075 -> 0.073, 120-124 push 3 FP 0.026 -> 0.025; 70-74, 80-84,
            90-94, 110-114, 130-134 unchanged; relocalisation unchanged on all. At push 1 too
            (as first written, ungated) it cut the pushed object's own faces that a second
            hypothesis of the same object had verified with a different motion (push 1
            ratio: seeds 70-74 0.898 -> 0.877, 100-104 0.943 -> 0.926, 120-124 0.935 ->
            0.916, 140-144 0.946 -> 0.919). Off: a trade on the held-out seeds 150-174
            (same command on the final eval's dumps, an estimate after push 1; on -> off):
            150-154 push 2 ratio 0.887 -> 0.889 (seed 154 obj 3 0.920 -> 0.997), 160-164
            push 2 ratio 0.793 -> 0.801 (seed 162 obj 1 0.801 -> 0.923, seed 164 obj 3 0.678
            -> 0.902) but push 3 FP 0.124 -> 0.126 (seed 161 obj 4 0.456 -> 0.530), 170-174
            push 2 FP 0.090 -> 0.092 (seed 171 obj 4 0.487 -> 0.559); push 3 ratio within
            0.001. Table I from the same dumps (``--json EVAL --recognition``): on 170-174 a
            recognition false positive more off (seed 171 obj 4: 4 -> 5 of 37), on 160-164
            one after-push-3 find fewer (seed 162 obj 1).
        cut_apart: while following an object (push 2 on), :meth:`PushTracker._cut_apart`:
            the followed result gives up its candidates that lie on a neighbour an earlier
            push moved differently (:meth:`PushTracker._moved_apart`). A touching neighbour of
            the object's colour that moves as one with it from the second push on is
            otherwise grown into through the surface they share (seed 751: a green cube
            pushed 11 cm and a green can beside it 4 cm on push 1, then both 15 cm: push 2 FP
            0.32, and the model learned then was not found in the similar view). Replayed
            (``bench_push_offline.py DIR -v``, off -> on) on the eval-push dumps of seeds
            630-634, 660-664, 680-684 and 740-774 (273 trials; push 1 cannot change): push 2
            FP 0.444 -> 0.116 (seed 742 obj 4), 0.324 -> 0.056 (751 obj 1), 0.082 -> 0.005
            (751 obj 3), 0.287 / 0.259 -> 0.185 / 0.130 (630 obj 1 x2), push 3 FP 0.398 ->
            0.130 (751 obj 1); no ratio fell by more than 0.013 (630 obj 1 and 774 obj 1 at
            push 2, 742 obj 4 at push 3), and no other push changed. Table I
            from the same replays of those trials (``--json EVAL --recognition``): similar 2,
            different 2, occluded 1, after push 3 3 finds more, 1 false positive fewer (751
            obj 3), none lost.
        apart_motion_m: two objects of one push whose motions differ by more than this (mean
            displacement of either one's points) are apart, metres: two hypotheses of one
            object fitted with different motions differ less (seed 741 obj 2: 1.8 cm), objects
            pushed apart 4-13 cm in the dumps of seeds 740-754.
        apart_nearer: a candidate lies on the neighbour when it is within
            ``verify.point_distance_m`` of the neighbour's points and less than this times as
            far from them as from the object's (both moved by their motions). On the dumps of
            seeds 740-754 the candidates on the neighbour lay 1.6-2.6 mm from its points
            (median; at most 0.31 times as far as from the object's, 90th percentile), those on
            the object itself that a plain nearest-object split gave away 12-33 mm (at least
            0.49 times as far, 10th percentile).
        claim_max_score_m: a hypothesis claims points only when it matched within this, metres
            (a rival of the followed object's own unheld points, or one landed on it by a
            poor fit, matched at 3.5-11.7 mm on seeds 83 and 120; the neighbours claiming
            their own points at 1.0-2.3 mm), …
        claim_overlap: … and when at most this share of the points it verified lie on the
            followed result's confirmed points (more: it landed on the object, not beside it;
            seeds 100, 111, 130 lost 10-20 % of the object at push 2 without this).
        contest_fallback: when in a contest neither pair of places passes the
            ``contest_score_ratio`` limit, the pair passing the acceptance tests (each new
            place verifying at least half the points of the contested one) with the smaller
            total motion wins (:meth:`PushTracker._resolve_contest`).
        follow_slide: a followed object that neither verified as moved nor still matches
            where it was, but whose own relocalisation matches well by a motion too small to
            verify, is followed where it slid (:meth:`PushTracker._slid`) instead of lost.
        push_along: when the push's intended displacement is known, a motion of the pushed
            (or followed) hypothesis agrees with it when its centre went along the push by
            this range of fractions of the push's length …
        push_across: … and sideways by at most this fraction of it (twin pushes: the
            object went 0.75-1.08 of the 15 cm planned, within 14° of its direction). A place
            that agrees is not given up for one elsewhere: neither for landing on unchanged
            space (:meth:`PushTracker._on_static`), nor to a rival in a contest
            (:meth:`PushTracker._resolve_contest`), nor for a better-matched representative
            whose motion does not agree (:meth:`PushTracker._representative`: seed 192's
            cube, pushed 14 cm along a 15 cm push, was given up for a larger hypothesis of
            it matched onto a moved wood block 23 cm away; replayed on the dumps of seeds
            190-194 push 3 0.761 / 0.123 -> 0.785 / 0.098, that trial 0.00 -> 0.97 at push
            2 and 3, no other push changed; 200-204 unchanged). ``push_across`` 0: never.
            The upper fraction was 1.3 until a same-coloured neighbour the push moved less
            took the pushed object's place at 1.27 of the push (seed 831's soup-can lid on a
            blue box, 19 cm along a 15 cm push; it went 14 cm): 1.15, above the twin's 1.08,
            lets the contest settle that place. Push 1 replayed (as
            ``bench/bench_push_offline.py`` does) on the eval-push dumps of seeds 520-734,
            740-774 and 780-854, 1323 trials, against the evals' own push-1 figures: three
            trials changed, 831 obj 2 0.000 / 1.000 -> 0.997 / 0.000 and 710 obj 1 (both
            trials) 0.000 / 1.000 -> 0.933 / 0.000 and 0.924 / 0.000, and 761 obj 4's ratio
            went 0.974 -> 0.980; none other.
        seed: random seed.
    """

    change: ChangeConfig = field(default_factory=ChangeConfig)
    icp: IcpConfig = field(default_factory=IcpConfig)
    verify: VerifyConfig = field(default_factory=VerifyConfig)
    hypotheses: HypothesisConfig = field(default_factory=HypothesisConfig)
    min_changed_share: float = 0.5
    same_motion_m: float = 0.015
    xmeans_k: tuple[int, int] = (2, 5)
    search_dilate_px: int = 3
    max_analysed: int = 12
    max_overlap: float = 0.7
    min_width_m: float = 0.02
    split_k: tuple[int, int] = (2, 3)
    sub_share: float = 0.5
    better_match: float = 0.8
    poor_match_m: float = 0.005
    carve: bool = False
    colour_regions: int = 3
    colour_region_share: float = 0.02
    colour_region_min: float = 0.2
    exclusive: bool = True
    contest_overlap: float = 0.8
    contest_shared: float = 0.2
    contest_margin_m: float = 0.03
    contest_max_score_m: float = 0.007
    contest_score_ratio: float = 2.0
    moved_better: float = 0.6
    occupant_share: float = 0.3
    tracking_rivals: int = 2
    follow_slide: bool = True
    rep_elsewhere: bool = True
    cut_claimed: bool = False
    cut_apart: bool = True
    apart_motion_m: float = 0.03
    apart_nearer: float = 0.5
    claim_overlap: float = 0.1
    claim_max_score_m: float = 0.003
    contest_fallback: bool = True
    push_along: tuple[float, float] = (0.4, 1.15)
    push_across: float = 0.35
    seed: int = 0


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


@dataclass(frozen=True)
class _Search:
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


class PushTracker:
    """Segment unknown objects by pushing them (Schiebener et al., §III–IV).

    Args:
        config: parameters.
    """

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self._before: OrganisedCloud | None = None
        self._plane: np.ndarray | None = None
        self._initial: list[Hypothesis] = []
        self._tracked: list[Hypothesis] = []
        self._next_id = 1
        self.pushes = 0
        self.last_context: SearchContext | None = None
        self._normals: np.ndarray | None = None
        # pairs of tracked hypothesis ids that an earlier push moved differently
        self._apart: set[frozenset[int]] = set()

    # ------------------------------------------------------------------ state
    @property
    def tracked(self) -> list[Hypothesis]:
        """The object hypotheses being followed, most confirmed points first."""
        return list(self._tracked)

    @property
    def plane(self) -> np.ndarray | None:
        """(4,) supporting plane of the last before frame, world frame."""
        return self._plane

    def reset(self) -> None:
        """Forget every hypothesis and frame."""
        self.__init__(self.config)  # type: ignore[misc]

    def _new_id(self) -> int:
        i = self._next_id
        self._next_id += 1
        return i

    # ------------------------------------------------------------------ before
    def observe_before(self, frame: RgbdFrame) -> list[Hypothesis]:
        """Take the frame before a push.

        Returns:
            The tracked hypotheses when an object is being followed, else fresh initial
            hypotheses (those higher than their surroundings), largest first.

        Raises:
            InputError: the frame has no valid depth.
        """
        cloud = organise(frame)
        self._before = cloud
        self._plane = fit_support_plane(cloud)
        if self._tracked:
            return self.tracked
        self._initial = generate_hypotheses(
            cloud, self._plane, self.config.hypotheses, self._new_id
        )
        log.info("%d initial hypotheses", len(self._initial))
        return list(self._initial)

    # ------------------------------------------------------------------ after
    def observe_after(
        self,
        frame: RgbdFrame,
        pushed_id: int | None = None,
        push_vector: np.ndarray | None = None,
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

        Raises:
            InputError: no before frame was observed, or the frame has no valid depth.
        """
        if self._before is None or self._plane is None:
            raise InputError("observe_after called before observe_before: no frame before the push")
        push_shift = None
        if push_vector is not None:
            push_shift = np.asarray(push_vector, dtype=np.float64).reshape(-1)
            if push_shift.shape != (3,) or not np.isfinite(push_shift).all():
                raise InputError(
                    f"push_vector must be 3 finite numbers (metres), got {push_vector!r}"
                )
            if not push_shift.any():
                push_shift = None
        t0 = time.perf_counter()
        cfg = self.config
        timings: dict[str, float] = {}
        after = organise(frame)
        before, plane = self._before, self._plane
        change = detect_change(before, after, cfg.change)
        timings["change"] = time.perf_counter() - t0
        h, w = after.image_shape
        empty = np.zeros((h, w), dtype=bool)
        if not change.any_change:
            self._before = after
            if self._tracked:  # nothing moved: the tracked object is where it was
                idx, inside = after.project(self._tracked[0].points_world)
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
        self.pushes += 1
        self._normals = None  # of the after frame, computed when first needed
        t1 = time.perf_counter()
        up = plane[:3]
        height_a = after.points_world @ up + plane[3]
        height_b = before.points_world @ up + plane[3]
        min_h = height_threshold(height_b[before.valid], cfg.verify)
        above_a = after.valid & (np.nan_to_num(height_a, nan=-1.0) > min_h)
        above_b = before.valid & (np.nan_to_num(height_b, nan=-1.0) > min_h)
        tracking = bool(self._tracked)
        candidates = self._candidates(before, change, above_b, pushed_id)
        timings["hypotheses"] = time.perf_counter() - t1

        t2 = time.perf_counter()
        valid_a = np.flatnonzero(after.valid)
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
        before_tree = None
        if cfg.verify.consistent_extension:
            vb = np.flatnonzero(before.valid)
            before_tree = ColourTree(
                before.points_world[vb], before.chroma[vb], cfg.icp.colour_weight_m
            )
        regions = self._regions(after, change.changed_after & above_a)
        timings["trees"] = time.perf_counter() - t2
        self.last_context = SearchContext(after, full_tree, search_tree, regions, up.copy())

        outcomes: list[HypothesisOutcome] = []
        pool = change.changed_after & above_a
        search = _Search(
            after, full_tree, search_tree, regions, up, valid_a, search_idx, change, pool,
            before_tree, before, push_shift,
        )  # fmt: skip
        t_rel = 0.0
        t_ver = 0.0
        queue = list(candidates)
        split = False
        focus = pushed_id if pushed_id is not None else (self._tracked[0].id if tracking else None)
        while queue:
            hyp = queue.pop(0)
            outcome, reloc_s = self._relocalise_and_verify(
                hyp, search, retry=hyp.id == focus, pushed=hyp.id == focus
            )
            t_rel += reloc_s
            t_ver += outcome.seconds - reloc_s
            outcomes.append(outcome)
            if (
                tracking
                and not split
                and hyp is self._tracked[0]
                and not outcome.accepted
                and not (cfg.follow_slide and _slide_only(outcome, cfg))
            ):
                # the followed hypothesis no longer moves as one: it held two objects that
                # moved alike until now; its parts are relocalised on their own (the
                # hypothesis then follows the part that matches, paper §IV-B)
                split = True
                queue = self._parts(hyp, before) + queue
        timings["relocalise"] = t_rel
        timings["verify"] = t_ver

        if cfg.exclusive and focus is not None:
            ts = time.perf_counter()
            if tracking:  # no other hypotheses are analysed: what was where it went, and
                # what else moved?
                rivals = [self._occupant(outcomes, focus, before, above_b)]
                if cfg.tracking_rivals > 0:
                    rivals += self._moved_elsewhere(before, change, above_b)
                for occ in rivals:
                    if occ is None:
                        continue
                    o, _ = self._relocalise_and_verify(occ, search)
                    outcomes.append(o)
            self._resolve_contest(outcomes, focus, search)
            timings["contest"] = time.perf_counter() - ts

        if pushed_id is None and tracking:
            pushed_id = self._tracked[0].id
        others_moved = 0
        stayed = False
        if pushed_id is not None and not self._pushed_moved(outcomes, pushed_id):
            # the pushed hypothesis was not verified: follow the accepted hypothesis holding
            # most of its points; none, or it still matches in place: what moved was something
            # else (the hand met another object) and is not followed
            pushed_hyp = (
                self._tracked[0]
                if tracking
                else next((hy for hy in self._initial if hy.id == pushed_id), None)
            )
            if pushed_hyp is not None:
                stay = evaluate(
                    pushed_hyp.points_world, pushed_hyp.chroma, full_tree, np.eye(4), cfg.icp
                )
                proxy = _sharing(pushed_hyp, outcomes, cfg.verify.extend_step_m)
                # moved by its own relocalisation or by the motion of its proxy it matches
                # clearly better than in place: it moved (a large object pushed a little keeps
                # much of itself in unchanged space and fails only that test), it did not stay
                moved_scores = [
                    o.score_m
                    for o in outcomes
                    if o.hypothesis_id == pushed_hyp.id and o.motion_m > cfg.verify.min_motion_m
                ]
                via = next((o for o in outcomes if o.accepted and o.hypothesis_id == proxy), None)
                if via is not None:
                    moved_scores.append(
                        evaluate(
                            pushed_hyp.points_world,
                            pushed_hyp.chroma,
                            full_tree,
                            via.T_motion,
                            cfg.icp,
                        ).score_m
                    )
                moved_better = min(moved_scores, default=np.inf) < cfg.moved_better * stay.score_m
                stayed = (stay.score_m <= cfg.verify.max_score_m and not moved_better) or (
                    proxy is None
                )
                if not stayed and proxy is not None:
                    pushed_id = proxy
        objects = self._group(outcomes, pushed_id, search)
        if stayed and objects:
            others_moved, objects = len(objects), []
        if tracking and objects:
            # after the first push only the best-confirmed moving object is followed
            objects = objects[:1] if self.pushes >= 2 else objects
        if cfg.cut_claimed and objects and tracking:
            objects[0] = self._cut_claimed(objects[0], outcomes)
        if cfg.cut_apart and objects and tracking:
            objects[0] = self._cut_apart(objects[0], outcomes)
        if cfg.cut_apart:
            self._apart |= self._moved_apart(objects, outcomes)
        kept_in_place = False
        slid: Hypothesis | None = None
        if tracking and not objects:
            # the followed object did not move (the push missed it): it stays where it was
            # (its points still match the cloud where they were)
            t = self._tracked[0]
            still = evaluate(t.points_world, t.chroma, full_tree, np.eye(4), cfg.icp)
            if cfg.follow_slide:
                slid = self._slid(t, outcomes, search, still.score_m)
            kept_in_place = slid is None and still.score_m <= cfg.verify.max_score_m
        segment = empty.copy()
        if kept_in_place:
            idx, inside = after.project(self._tracked[0].points_world)
            segment.reshape(-1)[idx[inside]] = True
            self._tracked = self._tracked[:1]
        elif slid is not None:
            self._tracked = [slid]
            segment = slid.mask((h, w))
        else:
            self._tracked = objects
            if objects:
                segment = objects[0].mask((h, w))
        self._before = after
        n_acc = sum(o.accepted for o in outcomes)
        if slid is not None:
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
            change=change,
            outcomes=outcomes,
            objects=objects,
            segment_mask=segment,
            seconds=time.perf_counter() - t0,
            timings_s=timings,
        )

    # ------------------------------------------------------------------ pieces
    def _candidates(
        self,
        before: OrganisedCloud,
        change: ChangeResult,
        above_b: np.ndarray,
        pushed_id: int | None = None,
    ) -> list[Hypothesis]:
        cfg = self.config
        if self._tracked:
            base = list(self._tracked)
        else:
            base = []
            for hyp in self._initial:
                idx, inside = before.project(hyp.points_world)
                share = float(np.mean(inside & change.changed_before[idx])) if len(hyp) else 0.0
                if share > cfg.min_changed_share:
                    base.append(hyp)
        # new hypotheses: x-means on the changed points (before the push)
        pool = np.flatnonzero(change.changed_before & above_b)
        if len(pool) >= 2 * cfg.xmeans_k[0] and not self._tracked:
            labels = xmeans(
                before.points_world[pool], cfg.xmeans_k[0], cfg.xmeans_k[1], seed=cfg.seed
            )
            for lab in np.unique(labels):
                pix = pool[labels == lab]
                if len(pix) >= cfg.verify.min_points:
                    base.append(hypothesis_from_pixels(before, pix, "xmeans", self._new_id()))
        base = [
            h for h in base if h in self._tracked or _width_m(h.points_world) >= cfg.min_width_m
        ]
        base.sort(key=len, reverse=True)
        if self._tracked:  # the followed hypothesis first: never dropped inside a larger one
            base.remove(self._tracked[0])
            base.insert(0, self._tracked[0])
        out = _dedupe(base, cfg.max_overlap)[: cfg.max_analysed]
        pushed = [h for h in self._initial if h.id == pushed_id and h not in out]
        return pushed + out  # the pushed hypothesis is always analysed

    def _parts(self, hyp: Hypothesis, before: OrganisedCloud) -> list[Hypothesis]:
        """The followed hypothesis split by x-means in position + colour (largest first)."""
        cfg = self.config
        if len(hyp) < 2 * cfg.verify.min_points or hyp.core is None:
            return []
        feats = np.hstack(
            [
                hyp.points_world,
                colour_scale(cfg.icp.colour_weight_m) * hyp.chroma.astype(np.float64),
            ]
        )
        labels = xmeans(feats, cfg.split_k[0], cfg.split_k[1], seed=cfg.seed)
        parts = []
        for lab in np.unique(labels):
            sel = labels == lab
            if sel.sum() < cfg.verify.min_points or sel.all():
                continue
            part = hypothesis_from_pixels(
                before,
                hyp.pixel_index[sel],
                "part",
                self._new_id(),
                hyp.confirmations[sel],
            )
            part.pushes_moved = hyp.pushes_moved
            part.core = hyp.core[sel]
            part.core_chroma = hyp.core_chroma
            parts.append(part)
        parts.sort(key=len, reverse=True)
        return parts

    def _regions(
        self, after: OrganisedCloud, mask: np.ndarray
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Seed regions of the multi-start search: x-means clusters of changed after points."""
        cfg = self.config
        pix = np.flatnonzero(mask)
        if len(pix) < 10:
            return []
        out = [(after.points_world[pix], after.chroma[pix])]
        labels = xmeans(after.points_world[pix], cfg.xmeans_k[0], cfg.xmeans_k[1], seed=cfg.seed)
        for lab in np.unique(labels):
            sel = pix[labels == lab]
            out.append((after.points_world[sel], after.chroma[sel]))
        return out

    def _colour_regions(
        self, hyp: Hypothesis, after: OrganisedCloud, mask: np.ndarray
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Seed regions where the changed after points have the hypothesis' colours.

        The changed points whose (r, g) chromaticity bin holds at least
        ``colour_region_share`` of the hypothesis' points, split into 8-connected image parts;
        the parts of at least ``colour_region_min`` × its size, nearest its old centre first.
        """
        cfg = self.config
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

    def _relocalise_and_verify(
        self, hyp: Hypothesis, s: _Search, retry: bool = False, pushed: bool = False
    ) -> tuple[HypothesisOutcome, float]:
        """Relocalise ``hyp`` in the after view (changed regions and regions of its colours
        as starts, and where the push sent it when it is the ``pushed`` one), then verify
        it; returns the outcome (with its start, the hypothesis and the seconds of both)
        and the seconds the relocalisation took.

        With ``retry`` (the pushed or followed hypothesis), a relocalisation that matched
        well but landed largely on unchanged space away from the hypothesis' old place
        (:meth:`_on_static`: a static same-coloured neighbour, which stayed where it was) is
        tried once more without the after points it landed on (:meth:`_elsewhere`); the new
        outcome replaces it when accepted and matching within ``contest_max_score_m`` or
        ``contest_score_ratio`` × the first one's score (a larger object, of which the
        hypothesis held a part, lands on its own unchanged rest: a worse match elsewhere)."""
        cfg = self.config
        ts = time.perf_counter()
        reloc = relocalise(
            hyp.points_world,
            hyp.chroma,
            s.full_tree,
            s.search_tree,
            s.regions + self._colour_regions(hyp, s.after, s.pool),
            s.up,
            cfg.icp,
            cfg.seed,
            view=s.after,
            push_shift=s.push_shift if pushed else None,
        )
        reloc_s = time.perf_counter() - ts
        outcome = self._verify(
            hyp, reloc.result.T, s.after, s.full_tree, s.valid, s.change, s.pool,
            s.before_tree, s.before,
        )  # fmt: skip
        outcome.relocalisation_start = reloc.start
        outcome.before = hyp
        outcome.seconds = time.perf_counter() - ts
        if (
            retry
            and self._on_static(hyp, outcome.T_motion, s)
            and not (pushed and self._agrees_with_push(hyp, outcome.T_motion, s))
        ):
            landing = _near_pixels(
                s.after, s.valid, transform(outcome.T_motion, hyp.points_world),
                cfg.verify.extend_step_m,
            )  # fmt: skip
            new = self._elsewhere(outcome, landing, s, pushed=pushed)
            # the new place must match about as well as the first (as in a contest)
            limit = max(cfg.contest_max_score_m, cfg.contest_score_ratio * outcome.score_m)
            if new.accepted and new.score_m <= limit:
                new.seconds += outcome.seconds
                return new, reloc_s
            outcome.seconds += new.seconds
        return outcome, reloc_s

    def _agrees_with_push(self, hyp: Hypothesis, T: np.ndarray, s: _Search) -> bool:
        """Whether ``hyp`` moved by ``T`` went where the push sent it (``push_along``,
        ``push_across``); False when the push is unknown."""
        cfg = self.config
        if s.push_shift is None or cfg.push_across <= 0:
            return False
        along, across, length = along_push(hyp.points_world, T, s.push_shift, s.up)
        if length < 1e-6:
            return False
        lo, hi = cfg.push_along
        return lo * length <= along <= hi * length and across <= cfg.push_across * length

    def _on_static(self, hyp: Hypothesis, T: np.ndarray, s: _Search) -> bool:
        """Whether ``hyp`` moved by ``T`` moved and matches well but lands on more than
        ``verify.max_foreign_unchanged`` of unchanged space away from its old place."""
        vc = self.config.verify
        if vc.max_foreign_unchanged >= 1.0 or mean_displacement(T, hyp.points_world) <= (
            vc.min_motion_m
        ):
            return False
        ver = verify_points(
            hyp, T, s.after, s.full_tree, s.valid, s.change.changed_after, vc, self.config.icp
        )
        return ver.score_m <= vc.max_score_m and ver.foreign_unchanged > vc.max_foreign_unchanged

    def _verify(
        self,
        hyp: Hypothesis,
        T: np.ndarray,
        after: OrganisedCloud,
        full_tree: ColourTree,
        valid_a: np.ndarray,
        change: ChangeResult,
        pool: np.ndarray,
        before_tree: ColourTree | None = None,
        before: OrganisedCloud | None = None,
        min_motion_m: float | None = None,
    ) -> HypothesisOutcome:
        cfg = self.config
        if min_motion_m is None:
            min_motion_m = cfg.verify.min_motion_m
        motion = mean_displacement(T, hyp.points_world)
        ver = verify_points(
            hyp, T, after, full_tree, valid_a, change.changed_after, cfg.verify, cfg.icp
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
            seeds = ver.matched_index[ver.verified]
            conf_src = hyp.confirmations[ver.verified] + 1
            uniq, first = np.unique(seeds, return_index=True)
            conf = np.zeros(len(uniq), dtype=np.int32)
            np.maximum.at(conf, np.searchsorted(uniq, seeds), conf_src.astype(np.int32))
            pool_h = pool
            if cfg.verify.consistent_extension and before_tree is not None and before is not None:
                pix = np.flatnonzero(pool)
                ok = motion_consistent(
                    pix, T, after, before, before_tree, cfg.verify.point_distance_m
                )
                pool_h = np.zeros_like(pool)
                pool_h[pix[ok]] = True
            if cfg.verify.continuous_extension:
                if hyp.core is None or hyp.core_chroma is None:  # first accepted push
                    core_idx = uniq
                    core_chroma = self._core_colours(after, uniq)
                else:
                    core_idx = np.unique(seeds[hyp.core[ver.verified]])
                    core_chroma = hyp.core_chroma
                    if len(core_idx) < cfg.verify.min_core_points:
                        # the faces first verified turned away: every verified point is
                        # the object's core now, its colours the core's too
                        core_idx = uniq
                        core_chroma = np.unique(
                            np.vstack([core_chroma, self._core_colours(after, uniq)]), axis=0
                        )
                if self._normals is None:
                    self._normals = pixel_normals(after)
                kept, cand = connected_extension(
                    uniq, core_idx, core_chroma, after, pool_h, cfg.verify, self._normals
                )
                keep = np.isin(uniq, kept)
                uniq, conf = uniq[keep], conf[keep]
            else:
                core_idx = uniq
                core_chroma = _colour_set(after.chroma[uniq])
                cand = extend(uniq, after, pool_h, cfg.verify)
            pix = np.concatenate([uniq, cand])
            confirmations = np.concatenate([conf, np.zeros(len(cand), dtype=np.int32)])
            result = hypothesis_from_pixels(after, pix, hyp.source, hyp.id, confirmations)
            result.pushes_moved = hyp.pushes_moved + 1
            result.core = np.isin(pix, core_idx)
            result.core_chroma = core_chroma
            del first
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

    def _core_colours(self, after: OrganisedCloud, pixels: np.ndarray) -> np.ndarray:
        """The colours of a core made of these after pixels (:func:`_colour_set`)."""
        vc = self.config.verify
        return _colour_set(
            after.chroma[pixels], radius=vc.core_colour_distance, min_share=vc.core_colour_support
        )

    def _resolve_contest(
        self, outcomes: list[HypothesisOutcome], focus: int, search: _Search
    ) -> None:
        """One place after the push for one place before it: settle the focus' place; in place.

        When an accepted hypothesis from elsewhere before the push (sharing at most
        ``contest_shared`` of the points either way) that matched well (score at most
        ``contest_max_score_m``) lands where the focus landed (holding ``contest_overlap`` of
        its result) by a shorter motion, one of the two is wrong: an identical copy or a
        same-coloured neighbour that the push moved too fits as well as the pushed object
        does, and colour and shape cannot tell them apart, but the motions can. Each is
        relocalised and verified again without the other's result; the pair of places with
        the smaller total motion wins (a place the other cannot leave for an accepted one
        counts as infinitely far). The losing outcome is replaced by its new one. A focus
        that went where the push sent it (:meth:`_agrees_with_push`) is not contested.
        """
        cfg = self.config
        pi = next(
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
        if pi is None:
            return
        p = outcomes[pi]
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
            if _near_share(p_tree, o.before.points_world, step) > cfg.contest_shared:
                continue
            o_tree = cKDTree(o.before.points_world)
            if _near_share(o_tree, p.before.points_world, step) > cfg.contest_shared:
                continue
            if rival is None or o.motion_m < outcomes[rival].motion_m:
                rival = oi
        if rival is None or self._agrees_with_push(p.before, p.T_motion, search):
            return  # (the focus went where the push sent it: it keeps its place)
        o = outcomes[rival]
        assert o.result is not None
        p_new = self._elsewhere(p, o.result.pixel_index, search, pushed=True)
        o_new = self._elsewhere(o, p.result.pixel_index, search)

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

    def _moved_elsewhere(
        self, before: OrganisedCloud, change: ChangeResult, above_b: np.ndarray
    ) -> list[Hypothesis]:
        """While following an object: x-means clusters of the changed points before the push
        away from it (other objects the push moved), the ``tracking_rivals`` largest."""
        cfg = self.config
        t = self._tracked[0]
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
            if len(pix) >= cfg.verify.min_points and _width_m(before.points_world[pix]) >= (
                cfg.min_width_m
            ):
                out.append(hypothesis_from_pixels(before, pix, "rival", self._new_id()))
        out.sort(key=len, reverse=True)
        return out[: cfg.tracking_rivals]

    def _occupant(
        self,
        outcomes: list[HypothesisOutcome],
        focus: int,
        before: OrganisedCloud,
        above_b: np.ndarray,
    ) -> Hypothesis | None:
        """What the camera saw before the push where the followed hypothesis landed.

        The before-frame points (above the table) at the pixels of its accepted result that
        were not its own: when they are at least half of that result, something stood there
        (an identical copy the push nudged, or a static object behind); as a hypothesis of its
        own it competes for the place (:meth:`_resolve_contest`).
        """
        cfg = self.config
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
        return hypothesis_from_pixels(before, pix, "occupant", self._new_id())

    def _elsewhere(
        self, outcome: HypothesisOutcome, gone: np.ndarray, s: _Search, pushed: bool = False
    ) -> HypothesisOutcome:
        """The outcome's hypothesis relocalised and verified without the after pixels ``gone``
        (with the push's starts when it is the ``pushed`` one)."""
        cfg = self.config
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
        new, _ = self._relocalise_and_verify(hyp, without, pushed=pushed)
        new.relocalisation_start = "elsewhere/" + new.relocalisation_start
        new.seconds = time.perf_counter() - ts
        return new

    def _cut_claimed(self, obj: Hypothesis, outcomes: list[HypothesisOutcome]) -> Hypothesis:
        """The followed result without its candidates (unconfirmed points) that another
        accepted hypothesis verified: one from elsewhere before the push (sharing at most
        ``contest_shared`` of the points either way) that moved differently (by more than
        ``same_motion_m``), matched within ``claim_max_score_m`` and verified at most
        ``claim_overlap`` of its points on the result's confirmed ones. Growth through a
        touching same-coloured neighbour reaches the points that the neighbour's own
        hypothesis verified where it went."""
        cfg = self.config
        p = next((o for o in outcomes if o.result is obj and o.before is not None), None)
        if p is None or p.before is None or len(p.before) == 0:
            return obj
        step = cfg.verify.extend_step_m
        p_tree = cKDTree(p.before.points_world)
        drop = np.zeros(len(obj), dtype=bool)
        cand = obj.confirmations == 0
        own = obj.pixel_index[~cand]
        for o, claimed in self._claimants(p, own, outcomes):
            assert o.before is not None
            pts = o.before.points_world
            if _motion_gap(p.T_motion, o.T_motion, pts) <= cfg.same_motion_m:
                continue
            if _near_share(p_tree, pts, step) > cfg.contest_shared:
                continue
            if _near_share(cKDTree(pts), p.before.points_world, step) > cfg.contest_shared:
                continue
            drop |= cand & np.isin(obj.pixel_index, claimed)
        if not drop.any():
            return obj
        out = _subset(obj, ~drop)
        p.result = out
        return out

    def _claimants(
        self, p: HypothesisOutcome, own: np.ndarray, outcomes: list[HypothesisOutcome]
    ) -> Iterator[tuple[HypothesisOutcome, np.ndarray]]:
        """The accepted hypotheses other than ``p`` that may take points from its result,
        with the after pixels each verified: held points before the push, matched within
        ``claim_max_score_m``, verified something and at most ``claim_overlap`` of it on the
        result's confirmed pixels ``own`` (more: it landed on the object, not beside it)."""
        cfg = self.config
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

    def _moved_apart(
        self, objects: list[Hypothesis], outcomes: list[HypothesisOutcome]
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
                    _motion_gap(a.T_motion, b.T_motion, pts)
                    for pts in (a.before.points_world, b.before.points_world)
                    if len(pts)
                ]
                if diffs and min(diffs) > self.config.apart_motion_m:
                    log.info(
                        "hypotheses %d and %d moved apart by %.1f cm",
                        a.hypothesis_id,
                        b.hypothesis_id,
                        100 * min(diffs),
                    )
                    pairs.add(frozenset((a.hypothesis_id, b.hypothesis_id)))
        return pairs

    def _cut_apart(self, obj: Hypothesis, outcomes: list[HypothesisOutcome]) -> Hypothesis:
        """The followed result without its candidates (unconfirmed points) that lie on a
        neighbour an earlier push moved apart from it (:meth:`_moved_apart`): within
        ``verify.point_distance_m`` of the points the neighbour held before this push, moved
        by its motion, and less than ``apart_nearer`` times as far from them as from the
        object's (moved by its own). A touching neighbour that moves as one with the object
        from the second push on is grown into through the surface they share; the earlier
        push told the two apart. Only a neighbour that was accepted, matched within
        ``claim_max_score_m`` and verified at most ``claim_overlap`` of its points on the
        result's confirmed ones takes points (more: it landed on the object)."""
        cfg = self.config
        p = next((o for o in outcomes if o.result is obj and o.before is not None), None)
        cand = obj.confirmations == 0
        if p is None or p.before is None or len(p.before) == 0 or not cand.any():
            return obj
        if not any(p.hypothesis_id in pair for pair in self._apart):
            return obj
        d_own, _ = cKDTree(transform(p.T_motion, p.before.points_world)).query(
            obj.points_world[cand]
        )
        drop = np.zeros(int(cand.sum()), dtype=bool)
        for o, _claimed in self._claimants(p, obj.pixel_index[~cand], outcomes):
            if frozenset((p.hypothesis_id, o.hypothesis_id)) not in self._apart:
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
        out = _subset(obj, keep)
        p.result = out
        return out

    def _slid(
        self, t: Hypothesis, outcomes: list[HypothesisOutcome], s: _Search, still_m: float
    ) -> Hypothesis | None:
        """The followed hypothesis ``t`` where its own relocalisation put it, when that
        matched cleanly (score within ``poor_match_m``) and clearly better than in place
        (below ``moved_better`` × ``still_m``, its in-place score) by a motion too small to
        verify (at most ``verify.min_motion_m``): verified and extended there as after an
        accepted push, the motion test waived (it tells an object from noise; this one is
        known to be an object) and its points verified in unchanged space too. ``None``
        otherwise or when it fails the other tests."""
        cfg = self.config
        o = next((o for o in outcomes if o.before is t), None)
        if o is None or not _slide_only(o, cfg):
            return None
        if o.score_m >= cfg.moved_better * still_m:
            return None
        # a slide leaves much of the object on its old place, where nothing changed: its
        # matched points there are verified too (candidates still only in changed space)
        anywhere = replace(s.change, changed_after=np.ones_like(s.change.changed_after))
        res = self._verify(
            t, o.T_motion, s.after, s.full_tree, s.valid, anywhere, s.pool, s.before_tree,
            s.before, min_motion_m=-1.0,
        )  # fmt: skip
        return res.result if res.accepted else None

    @staticmethod
    def _pushed_moved(outcomes: list[HypothesisOutcome], pushed_id: int) -> bool:
        """Whether the pushed hypothesis was accepted as moved."""
        return any(o.accepted and o.hypothesis_id == pushed_id for o in outcomes)

    def _group(
        self,
        outcomes: list[HypothesisOutcome],
        pushed_id: int | None = None,
        search: _Search | None = None,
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
                if overlap > 0.5 or (diff < self.config.same_motion_m and overlap > 0.2):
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
            rep = self._representative(pushed, acc, search)  # or a part of it that matched better
            if rep is not pushed:
                pushed = rep
                pushed_group = next(gi for gi, m in enumerate(members) if rep in m)
            if self.config.carve:
                self._carve(pushed, acc)
            groups.pop(pushed_group)
            groups.insert(
                0,
                (
                    pushed,
                    pushed.result.points_world if pushed.result is not None else np.zeros((0, 3)),
                ),
            )
        return [g.result for g, _ in groups if g.result is not None]

    def _carve(self, rep: HypothesisOutcome, accepted: list[HypothesisOutcome]) -> None:
        """Cut out of a poorly matched followed hypothesis' result the results of clearly
        better matched hypotheses lying within it that moved differently (paper §IV-B: objects
        that moved differently are separated by their motions); in place."""
        cfg = self.config
        res = rep.result
        if res is None or rep.score_m <= cfg.poor_match_m:
            return
        drop = np.zeros(len(res), dtype=bool)
        for o in accepted:
            if o is rep or o.result is None or o.before is None or len(o.before) == 0:
                continue
            if o.score_m >= cfg.better_match * rep.score_m:
                continue
            pts = o.before.points_world
            if _motion_gap(o.T_motion, rep.T_motion, pts) < cfg.same_motion_m:
                continue
            inside = np.isin(o.result.pixel_index, res.pixel_index)
            if inside.mean() >= cfg.sub_share:
                drop |= np.isin(res.pixel_index, o.result.pixel_index)
        keep = ~drop
        if drop.any() and int(np.count_nonzero(res.confirmations[keep])) >= cfg.verify.min_points:
            rep.result = _subset(res, keep)

    def _representative(
        self,
        pushed: HypothesisOutcome,
        accepted: list[HypothesisOutcome],
        search: _Search | None = None,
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
        (:meth:`_agrees_with_push`) is not given up for one that did not (a larger
        hypothesis of the object matched onto a moved look-alike).
        """
        cfg = self.config
        if pushed.before is None or len(pushed.before) == 0 or pushed.score_m <= cfg.poor_match_m:
            return pushed
        step = cfg.verify.extend_step_m
        tree = cKDTree(pushed.before.points_world)
        best, best_held = pushed, 0.0
        went = search is not None and self._agrees_with_push(pushed.before, pushed.T_motion, search)
        for o in accepted:
            if o is pushed or o.before is None or len(o.before) == 0:
                continue
            if (
                went
                and search is not None
                and not self._agrees_with_push(o.before, o.T_motion, search)
            ):
                continue
            if o.score_m >= cfg.better_match * pushed.score_m:
                continue
            if _near_share(tree, o.before.points_world, step) < cfg.sub_share:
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
            held = _near_share(cKDTree(o.before.points_world), pushed.before.points_world, step)
            if held >= cfg.sub_share and held > best_held:
                best, best_held = o, held
        return best


def _slide_only(o: HypothesisOutcome, cfg: TrackerConfig) -> bool:
    """Whether a relocalisation matched cleanly (within ``poor_match_m``) by a motion too
    small to verify: the hypothesis moved as one, only a little (not a compromise between
    two objects that moved differently, which matches poorly)."""
    return o.score_m <= cfg.poor_match_m and o.motion_m <= cfg.verify.min_motion_m


def _motion_gap(T_a: np.ndarray, T_b: np.ndarray, points: np.ndarray) -> float:
    """Mean distance between ``points`` (N, 3) moved by ``T_a`` and moved by ``T_b``, metres:
    how differently two motions move one object."""
    return float(np.linalg.norm(transform(T_a, points) - transform(T_b, points), axis=1).mean())


def _near_share(tree: cKDTree, points: np.ndarray, distance_m: float) -> float:
    """Share of ``points`` (N, 3) within ``distance_m`` of the points in ``tree``."""
    d, _ = tree.query(points, distance_upper_bound=distance_m)
    return float(np.mean(np.isfinite(d)))


def _near_pixels(
    cloud: OrganisedCloud, index: np.ndarray, points: np.ndarray, distance_m: float
) -> np.ndarray:
    """The flat pixels of ``index`` whose points lie within ``distance_m`` of ``points``."""
    if len(points) == 0 or len(index) == 0:
        return np.zeros(0, dtype=np.int64)
    d, _ = cKDTree(points).query(cloud.points_world[index], distance_upper_bound=distance_m)
    return np.asarray(index[np.isfinite(d)], dtype=np.int64)


def _subset(hyp: Hypothesis, keep: np.ndarray) -> Hypothesis:
    """The hypothesis restricted to the points where ``keep`` (same id and history)."""
    return Hypothesis(
        id=hyp.id,
        points_world=hyp.points_world[keep],
        rgb=hyp.rgb[keep],
        chroma=hyp.chroma[keep],
        pixel_index=hyp.pixel_index[keep],
        confirmations=hyp.confirmations[keep],
        source=hyp.source,
        pushes_moved=hyp.pushes_moved,
        core=None if hyp.core is None else hyp.core[keep],
        core_chroma=hyp.core_chroma,
    )


def _sharing(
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
        held = _near_share(cKDTree(o.before.points_world), hyp.points_world, distance_m)
        if held < share:
            continue
        f = held * _near_share(hyp_tree, o.before.points_world, distance_m)
        if f > best_f:
            best, best_f = o.hypothesis_id, f
    return best


def _colour_set(
    chroma: np.ndarray, step: float = 0.01, radius: float = 0.0, min_share: float = 0.0
) -> np.ndarray:
    """(K, 3) float32 the distinct colours of (N, 3) normalised RGB, on a ``step`` grid; with
    ``min_share`` > 0 only those with at least that share of the N colours within ``radius``."""
    if len(chroma) == 0:
        return np.zeros((0, 3), dtype=np.float32)
    c = np.asarray(chroma, dtype=np.float64)
    q = np.unique(np.round(c / step).astype(np.int64), axis=0)
    out = q * step
    if min_share > 0:
        near = cKDTree(c).query_ball_point(out, radius, return_length=True)
        out = out[np.asarray(near) >= min_share * len(c)]
    return np.asarray(out, dtype=np.float32)


def _width_m(points: np.ndarray) -> float:
    """Second principal extent (5–95 % spread) of (N, 3) points, metres: slivers are thin."""
    if len(points) < 5:
        return 0.0
    c = points - points.mean(axis=0)
    _, _, Vt = np.linalg.svd(c[:: max(1, len(c) // 2000)], full_matrices=False)
    proj = c @ Vt[1]
    lo, hi = np.percentile(proj, [5, 95])
    return float(hi - lo)


def _dedupe(hyps: list[Hypothesis], max_overlap: float) -> list[Hypothesis]:
    """Drop hypotheses (sorted largest first) mostly contained in an earlier one."""
    kept: list[Hypothesis] = []
    for h in hyps:
        if all(np.isin(h.pixel_index, k.pixel_index).mean() <= max_overlap for k in kept):
            kept.append(h)
    return kept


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
    relocalised as neither. ``interseg eval push`` on seeds 420-434 (80 trials, lockstep
    twin), half against ``mostly`` 0.75: the four trials whose hypothesis was 53-64 % on its
    object (an apple, a Rubik's cube, twice each) went from push-3 ratio / false-positive
    rate 0.82/0.00, 0/1.00, 0/1.00, 0/1.00 to 0.98/0.00, 1.00/0.00, 0.96/0.00, 0.98/0.00,
    and their three similar-view misses to finds; no other trial got worse.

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
