"""The push tracker's parameters (:class:`TrackerConfig`).

The measurements behind the defaults are in ``docs/tuning.md`` (section "Push tracker").
"""

from __future__ import annotations

from dataclasses import dataclass, field

from perception.push.change import ChangeConfig
from perception.push.colour_icp import IcpConfig
from perception.push.hypotheses import HypothesisConfig
from perception.push.verify import VerifyConfig


@dataclass(frozen=True)
class TrackerConfig:
    """All parameters of the push pipeline.

    Attributes:
        change: change detection.
        icp: colour ICP and multi-start search.
        verify: acceptance, per-point verification and extension.
        hypotheses: initial hypothesis generation.
        min_changed_share: a hypothesis is analysed when more than this share (0–1) of its
            points lies in changed space. 0.5: the paper's half.
        same_motion_m: two accepted motions closer than this (mean point displacement between
            them) belong to one object, metres. 1.5 cm: well under the push lengths.
        xmeans_k: cluster-count range (min, max) of x-means on the changed points.
        search_dilate_px: the multi-start search target is the changed region grown by this
            many pixels, so a match at its border still finds its points.
        max_analysed: at most this many hypotheses are relocalised (largest first); bounds
            the time of a push.
        max_overlap: a hypothesis sharing more than this share (0–1) of its pixels with a
            larger one is not analysed separately.
        min_width_m: new hypotheses thinner than this (second principal extent, metres) are
            slivers of change along an object's edge, not objects.
        split_k: cluster-count range of x-means splitting a followed hypothesis that no longer
            moved as one.
        sub_share: a better matched hypothesis stands for a poorly matched pushed one when it
            holds at least this share (0–1) of its points before and after the push
            (:func:`~perception.push.tracking.grouping.representative`).
        better_match: … and matched below this multiple (0–1) of the pushed one's score.
        poor_match_m: a pushed hypothesis matched within this (metres) is followed itself;
            also the score under which a motion too small to verify counts as a clean slide.
        colour_regions: besides the x-means clusters, the multi-start search is seeded at up
            to this many connected parts of the changed points whose colours the hypothesis
            has (histogram back-projection, nearest to its old place first), so a moved
            object that x-means lumped with a larger neighbour is still found (0: none).
        colour_region_share: a chroma bin counts as the hypothesis' colour when it holds at
            least this share (0–1) of its points.
        colour_region_min: a back-projected part needs at least this share of the
            hypothesis' point count (and 10 points).
        exclusive: one place after the push for one place before it: when a well matched
            hypothesis from elsewhere lands where the followed one landed by a shorter
            motion, the pair of places with the smaller total motion is kept
            (:func:`~perception.push.tracking.contest.resolve_contest`).
        contest_overlap: the rival holds at least this share (0–1) of the followed result, …
        contest_shared: … shares at most this share of the points before the push either
            way (within ``verify.extend_step_m``), …
        contest_margin_m: … moved at least this much less, metres, …
        contest_max_score_m: … and matched within this, metres; a new place must match
            within this or ``contest_score_ratio`` × the contested place's score. 7 mm: a
            neighbour the push moved can match its contested place a little loosely.
        contest_score_ratio: see ``contest_max_score_m``.
        moved_better: a pushed hypothesis that was not accepted did not stay in place when,
            moved by its own relocalisation (more than ``verify.min_motion_m``) or by its
            proxy's motion, it matches better than this multiple (0–1) of its in-place score.
        occupant_share: while following an object, the before-frame points where its result
            lies that were not its own compete for the place when they are at least this
            share (0–1) of it (:func:`~perception.push.tracking.contest.occupant`).
        tracking_rivals: while following an object, up to this many x-means clusters of the
            changed points away from it are relocalised too, as rivals for its place
            (:func:`~perception.push.tracking.contest.moved_elsewhere`; 0: none).
        follow_slide: a followed object that neither verified as moved nor still matches
            where it was, but whose own relocalisation matches well by a motion too small to
            verify, is followed where it slid
            (:func:`~perception.push.tracking.relocalisation.slid`) instead of lost.
        rep_elsewhere: a better matched hypothesis at least as large as the pushed one may
            stand for it even when it does not lie within it after the push (the pushed one
            was placed on a moved look-alike).
        cut_apart: while following an object (push 2 on), the followed result gives up its
            candidates that lie on a neighbour an earlier push moved differently
            (:func:`~perception.push.tracking.claims.cut_apart`): a touching neighbour of its
            colour that moves as one with it later is otherwise grown into.
        apart_motion_m: two objects of one push whose motions differ by more than this (mean
            displacement of either one's points, metres) are apart. 3 cm: above the gap
            between two fits of one object, below the gaps of objects pushed apart.
        apart_nearer: a candidate lies on the neighbour when it is within
            ``verify.point_distance_m`` of the neighbour's points and less than this multiple
            (0–1) of its distance to the object's (both moved by their motions).
        claim_overlap: a neighbour takes points only when at most this share (0–1) of the
            points it verified lie on the followed result's confirmed points (more: it
            landed on the object, not beside it), …
        claim_max_score_m: … and when it matched within this, metres. 3 mm: neighbours
            matching their own points fit closer than rivals landed on the object.
        contest_fallback: when in a contest neither pair of places passes the
            ``contest_score_ratio`` limit, the pair passing the acceptance tests (each new
            place verifying at least half the points of the contested one) with the smaller
            total motion wins.
        push_along: when the push's intended displacement is known, a motion of the pushed
            (or followed) hypothesis agrees with it when its centre went along the push by
            this range (min, max) of fractions of the push's length …
        push_across: … and sideways by at most this fraction of it (0: never). A place that
            agrees is not given up for one elsewhere: neither for landing on unchanged space,
            nor to a rival in a contest, nor for a better-matched representative whose motion
            does not agree. The range covers how far twin pushes moved objects (0.75–1.08 of
            the plan, within 14°) with room to spare.
        seed: random seed of x-means.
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
    cut_apart: bool = True
    apart_motion_m: float = 0.03
    apart_nearer: float = 0.5
    claim_overlap: float = 0.1
    claim_max_score_m: float = 0.003
    contest_fallback: bool = True
    push_along: tuple[float, float] = (0.4, 1.15)
    push_across: float = 0.35
    seed: int = 0
