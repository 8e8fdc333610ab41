"""One place after a push for one place before it (identical copies, what stood where the
followed object landed), and a large object pushed a little is not taken to have stayed."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from perception.push.change import detect_change
from perception.push.cloud import fit_support_plane, organise
from perception.push.hypotheses import hypothesis_from_pixels
from perception.push.synthetic import SyntheticBox, render
from perception.push.tracker import PushTracker, TrackerConfig
from perception.push.tracking.contest import moved_elsewhere, occupant, resolve_contest
from perception.push.tracking.state import TrackerState
from perception.push.types import Hypothesis, HypothesisOutcome, PushAnalysis

from . import push_scenes as ps


def _push(
    config: TrackerConfig, boxes: list[SyntheticBox], moved: list[SyntheticBox]
) -> tuple[PushAnalysis, tuple[float, float]]:
    """Push the first box (label 1): the hypothesis eval-push would push, then the analysis."""
    before, after = render(boxes, ps.W, ps.H), render(moved, ps.W, ps.H)
    tracker = PushTracker(config)
    hyps = tracker.observe_before(before)
    lab = ps.lab(before).reshape(-1)
    pushed = max(
        (int((lab[h.pixel_index] == 1).sum()), h.id)
        for h in hyps
        if (lab[h.pixel_index] == 1).mean() >= 0.5
    )[1]
    analysis = tracker.observe_after(after, pushed)
    return analysis, ps.ratio_fp(analysis.segment_mask, ps.lab(after), 1)


@pytest.mark.slow
def test_the_pushed_copy_is_not_placed_where_its_nudged_twin_went() -> None:
    # two identical boxes; the push moves the first 16 cm and nudges its twin 6 cm to a place
    # only 10 cm from the first one's old place: colour and shape fit there as well, and the
    # smaller motion used to win
    a = SyntheticBox((0.0, 0.0), (0.05, 0.05, 0.06), 0.0, (200, 40, 40), striped=True)
    twin = dataclasses.replace(a, center_xy=(-0.03, 0.12))
    boxes = [a, twin, ps.GREEN]
    moved = [a.moved(0.16, 0.0, 0.0), twin.moved(0.05, -0.03, 0.0), ps.GREEN]
    analysis, (ratio, fp) = _push(TrackerConfig(), boxes, moved)
    assert ratio > 0.8 and fp < 0.05, analysis.message
    assert any(o.relocalisation_start.startswith("elsewhere/") for o in analysis.outcomes)
    # without the one-to-one rule the segment is the twin
    _, (ratio0, fp0) = _push(TrackerConfig(exclusive=False), boxes, moved)
    assert ratio0 < 0.1 and fp0 > 0.9


@pytest.mark.slow
def test_a_twin_that_stayed_apart_keeps_the_pushed_copy_where_it_went() -> None:
    # the twin's new place is farther from the first box's old place than its own: nothing
    # to settle, the pushed copy is found where it went
    a = SyntheticBox((0.0, 0.0), (0.05, 0.05, 0.06), 0.0, (200, 40, 40), striped=True)
    twin = dataclasses.replace(a, center_xy=(0.0, 0.12))
    boxes = [a, twin, ps.GREEN]
    moved = [a.moved(0.16, 0.0, 0.0), twin.moved(0.04, -0.04, 0.0), ps.GREEN]
    analysis, (ratio, fp) = _push(TrackerConfig(), boxes, moved)
    assert ratio > 0.8 and fp < 0.05, analysis.message


@pytest.mark.slow
def test_a_large_object_pushed_a_little_did_not_stay() -> None:
    # a 20 cm box moved 3.5 cm keeps two thirds of its points in unchanged space: its own
    # relocalisation finds the motion but fails the changed-space test, while in place it
    # matches within the acceptance distance too; it moved clearly better than it stayed
    big = SyntheticBox((0.0, 0.0), (0.2, 0.12, 0.08), 0.0, (200, 40, 40), striped=True)
    boxes = [big, ps.GREEN]
    moved = [big.moved(0.0, 0.035, 0.0), ps.GREEN]
    analysis, (ratio, fp) = _push(TrackerConfig(), boxes, moved)
    assert analysis.objects, analysis.message
    assert ratio > 0.3 and fp < 0.05
    stayed, (ratio0, _) = _push(TrackerConfig(moved_better=0.0), boxes, moved)
    assert not stayed.objects and ratio0 == 0.0


def _landed(before_hyp: Hypothesis, result: Hypothesis) -> HypothesisOutcome:
    return HypothesisOutcome(
        hypothesis_id=before_hyp.id,
        source="test",
        T_motion=np.eye(4),
        motion_m=0.15,
        score_m=0.003,
        changed_fraction=1.0,
        accepted=True,
        reason="",
        verified=np.ones(len(before_hyp), dtype=bool),
        result=result,
        before=before_hyp,
    )


def test_what_stood_where_the_followed_object_landed_is_its_occupant() -> None:
    # the followed box (label 1) is said to have landed on the pixels of the twin (label 2)
    a = SyntheticBox((0.0, 0.0), (0.05, 0.05, 0.06), 0.0, (200, 40, 40), striped=True)
    twin = dataclasses.replace(a, center_xy=(0.08, 0.10))
    frame = render([a, twin, ps.GREEN], ps.W, ps.H)
    cloud = organise(frame)
    plane = fit_support_plane(cloud)
    above = cloud.valid & (np.nan_to_num(cloud.points_world @ plane[:3] + plane[3]) > 0.008)
    lab = ps.lab(frame).reshape(-1)
    own = hypothesis_from_pixels(cloud, np.flatnonzero((lab == 1) & cloud.valid), "test", 1)
    on_twin = hypothesis_from_pixels(cloud, np.flatnonzero((lab == 2) & cloud.valid), "test", 1)
    cfg, ids = TrackerConfig(), TrackerState().new_id
    occ = occupant([_landed(own, on_twin)], 1, cloud, above, cfg, ids)
    assert occ is not None and occ.source == "occupant"
    assert (lab[occ.pixel_index] == 2).mean() > 0.95
    assert len(occ) >= 0.9 * len(on_twin)
    # landed on its own old place and on bare table: nothing else stood there
    table = np.flatnonzero(cloud.valid & ~above)[: len(own)]
    back = hypothesis_from_pixels(cloud, np.concatenate([own.pixel_index, table]), "test", 1)
    assert occupant([_landed(own, back)], 1, cloud, above, cfg, ids) is None


@pytest.mark.slow
def test_while_following_an_object_what_else_moved_becomes_a_rival() -> None:
    a = SyntheticBox((0.0, 0.0), (0.05, 0.05, 0.06), 0.0, (200, 40, 40), striped=True)
    other = SyntheticBox((0.1, 0.08), (0.05, 0.05, 0.06), 0.0, (40, 60, 200))
    before = render([a, other, ps.GREEN], ps.W, ps.H)
    after = render([a.moved(0.1, 0.0, 0.0), other.moved(0.04, 0.03, 0.0), ps.GREEN], ps.W, ps.H)
    cb, ca = organise(before), organise(after)
    plane = fit_support_plane(cb)
    above = cb.valid & (np.nan_to_num(cb.points_world @ plane[:3] + plane[3]) > 0.008)
    lab = ps.lab(before).reshape(-1)
    followed = hypothesis_from_pixels(cb, np.flatnonzero((lab == 1) & cb.valid), "test", 1)
    cfg = TrackerConfig()
    rivals = moved_elsewhere(followed, cb, detect_change(cb, ca), above, cfg, TrackerState().new_id)
    assert 1 <= len(rivals) <= cfg.tracking_rivals
    for r in rivals:  # on the other box that moved, none on the followed one
        assert (lab[r.pixel_index] == 2).mean() > 0.9


def hyp(hyp_id: int, x0: float, pixels: np.ndarray) -> Hypothesis:
    """A flat grey 8 x 8 patch of points (5 mm apart) starting at x = ``x0``."""
    xs, ys = np.meshgrid(x0 + 0.005 * np.arange(8), 0.005 * np.arange(8))
    pts = np.stack([xs.ravel(), ys.ravel(), np.full(64, 0.05)], axis=1)
    return Hypothesis(
        id=hyp_id,
        points_world=pts,
        rgb=np.full((64, 3), 0.5, np.float32),
        chroma=np.full((64, 3), 1 / 3, np.float32),
        pixel_index=pixels,
        confirmations=np.ones(64, dtype=np.int32),
        source="test",
    )


def outcome(
    h: Hypothesis, motion: float, score: float, result: Hypothesis | None
) -> HypothesisOutcome:
    """``h`` moved ``motion`` and matched at ``score``; accepted when it has a ``result``."""
    return HypothesisOutcome(
        hypothesis_id=h.id, source="test", T_motion=np.eye(4), motion_m=motion,
        score_m=score, changed_fraction=1.0, accepted=result is not None, reason="",
        verified=np.ones(len(h), dtype=bool), result=result, before=h,
    )  # fmt: skip


def test_when_no_pair_of_places_matches_closely_the_acceptable_pair_with_less_motion_wins() -> None:
    place = np.arange(64, dtype=np.int64)  # where both landed
    pushed = hyp(1, 0.0, np.arange(100, 164, dtype=np.int64))
    twin = hyp(2, 0.2, np.arange(200, 264, dtype=np.int64))
    # the pushed copy went 23 cm onto the twin, which moved 3 cm
    p = outcome(pushed, 0.23, 0.003, hyp(1, 0.0, place))
    o = outcome(twin, 0.03, 0.002, hyp(2, 0.0, place))
    # elsewhere the pushed copy matches only loosely (7.7 mm: its turned side) 11 cm away,
    # and the twin cannot leave the place for an accepted one
    p_new = outcome(pushed, 0.11, 0.0077, hyp(1, 0.0, np.arange(300, 364, dtype=np.int64)))
    o_new = outcome(twin, 0.03, 0.01, None)
    for fallback, follows in ((True, p_new), (False, p)):
        cfg = TrackerConfig(contest_fallback=fallback)
        outcomes = [p, o]
        unknown_push = SimpleNamespace(push_shift=None)  # the rest is not consulted
        resolve_contest(
            outcomes, 1, unknown_push, cfg,  # type: ignore[arg-type]
            relocate=lambda x, gone, pushed: p_new if x is p else o_new,
        )  # fmt: skip
        assert outcomes[0] is follows, fallback


def test_a_neighbour_the_push_moved_contests_the_place_even_when_it_matches_a_little_loosely() -> (
    None
):
    # seed 710: the pushed banana (5.2 mm) was placed 22 cm away on the yellow box it pushed,
    # which moved 7.5 cm and matched there at 6.4 mm, over the old 5 mm limit for a rival
    place = np.arange(64, dtype=np.int64)
    banana = hyp(1, 0.0, np.arange(100, 164, dtype=np.int64))
    box = hyp(2, 0.2, np.arange(200, 264, dtype=np.int64))
    p = outcome(banana, 0.223, 0.0052, hyp(1, 0.0, place))
    o = outcome(box, 0.075, 0.0064, hyp(2, 0.0, place))
    # without each other's place: the banana where it went, the box a little farther on
    p_new = outcome(banana, 0.105, 0.0061, hyp(1, 0.0, np.arange(300, 364, dtype=np.int64)))
    o_new = outcome(box, 0.077, 0.0065, hyp(2, 0.0, np.arange(400, 464, dtype=np.int64)))
    for limit, follows in ((0.007, p_new), (0.005, p)):
        cfg = TrackerConfig(contest_max_score_m=limit)
        outcomes = [p, o]
        resolve_contest(
            outcomes, 1, SimpleNamespace(push_shift=None), cfg,  # type: ignore[arg-type]
            relocate=lambda x, gone, pushed: p_new if x is p else o_new,
        )  # fmt: skip
        assert outcomes[0] is follows, limit
    assert TrackerConfig().contest_max_score_m == 0.007


def _cloud(hid: int, centre: tuple[float, float], n: int = 60) -> Hypothesis:
    """A 4 cm square patch of ``n`` points around ``centre`` (x, y), 3 cm above the table."""
    rng = np.random.default_rng(hid)
    xy = np.asarray(centre) + rng.uniform(-0.02, 0.02, (n, 2))
    pts = np.column_stack([xy, np.full(n, 0.03)])
    grey = np.full((n, 3), 0.5, np.float32)
    zeros = np.zeros(n, np.int32)
    return Hypothesis(hid, pts, grey, grey, np.arange(n, dtype=np.int64), zeros, "rival")


def _outcome(before: Hypothesis, shift: tuple[float, float], accepted: bool) -> HypothesisOutcome:
    T = np.eye(4)
    T[:2, 3] = shift
    result = dataclasses.replace(before, points_world=before.points_world + np.array([*shift, 0.0]))
    return HypothesisOutcome(
        before.id, before.source, T, float(np.hypot(*shift)), 0.003, 0.9, accepted, "",
        np.ones(len(before), bool), result if accepted else None, before=before,
    )  # fmt: skip


def test_only_rivals_within_reach_of_the_focus_are_relocalised() -> None:
    """A focus pushed 5 cm along x: a cluster beside its new place and one beside its old
    place can bear on it; one 40 cm away (moved by another push since the last look) cannot,
    and none can when the focus was not accepted."""
    from perception.push.tracking.contest import within_reach

    cfg = TrackerConfig()
    focus = _cloud(1, (0.0, 0.0))
    near_new = _cloud(2, (0.12, 0.0))  # 5 cm beyond the focus' new place (x 0.05)
    near_old = _cloud(3, (0.0, -0.09))
    far = _cloud(4, (0.0, 0.40))
    outcomes = [_outcome(focus, (0.05, 0.0), accepted=True)]
    kept = within_reach([near_new, near_old, far], outcomes, 1, cfg)
    assert [r.id for r in kept] == [2, 3]
    rejected = [_outcome(focus, (0.05, 0.0), accepted=False)]
    assert within_reach([near_new, near_old, far], rejected, 1, cfg) == []
    assert within_reach([], outcomes, 1, cfg) == []
