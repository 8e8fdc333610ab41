"""The push tracker end to end on synthetic pushes: verification, accumulation, bad input."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from bus.errors import InputError
from bus.messages import RgbdFrame
from perception.push.cloud import organise
from perception.push.colour_icp import IcpConfig, transform
from perception.push.synthetic import SyntheticBox
from perception.push.tracker import PushTracker, TrackerConfig, analyse_push, pushed_hypothesis
from perception.push.tracking.relocalisation import agrees_with_push
from perception.push.types import Hypothesis
from perception.push.verify import VerifyConfig

from . import push_scenes as ps


@pytest.mark.slow
def test_one_push_segments_the_moved_box_and_recovers_its_motion() -> None:
    before, after = ps.push_pair(0.07, 0.03, 0.4)
    a = analyse_push(before, after)
    assert a.changed and a.objects, a.message
    ratio, fp = ps.ratio_fp(a.segment_mask, after.labels, 1)
    assert ratio > 0.85 and fp < 0.05, (ratio, fp)
    tracked = next(o for o in a.outcomes if o.accepted and o.hypothesis_id == a.objects[0].id)
    T_gt = ps.gt_motion(ps.RED, 0.07, 0.03, 0.4)
    assert tracked.before is not None
    pts = tracked.before.points_world
    err = np.linalg.norm(transform(tracked.T_motion, pts) - transform(T_gt, pts), axis=1)
    assert err.mean() < 0.01
    # every accepted hypothesis moved > 3 cm, matched well and landed in changed space
    for o in a.accepted:
        assert o.motion_m > 0.03 and o.changed_fraction >= 0.5 and not o.reason
    # static boxes are never part of the segmentation
    assert a.segment_mask is not None
    lab = ps.lab(after).reshape(-1)[a.segment_mask.reshape(-1)]
    assert not np.isin(lab, [2, 3]).any()


@pytest.mark.slow
def test_three_pushes_accumulate_and_keep_one_object() -> None:
    moves = [(0.07, 0.03, 0.4), (-0.05, 0.06, -0.3), (0.04, -0.07, 0.5)]
    tracker = PushTracker()
    box = ps.RED
    frames = [ps.scene()]
    for m in moves:
        box = box.moved(*m)
        frames.append(ps.scene([box, ps.BLUE, ps.GREEN]))
    tracker.observe_before(frames[0])
    confirmed = []
    for k in range(3):
        a = tracker.observe_after(frames[k + 1])
        assert a.changed and len(a.objects) == 1, a.message
        confirmed.append(int((a.objects[0].confirmations > 0).sum()))
        ratio, fp = ps.ratio_fp(a.segment_mask, frames[k + 1].labels, 1)
        assert ratio > 0.85 and fp < 0.05, (k, ratio, fp)
    assert confirmed[-1] >= confirmed[0]
    # points confirmed by several pushes
    assert (tracker.tracked[0].confirmations >= 2).sum() > 100


@pytest.mark.slow
def test_nothing_moved_is_a_clear_outcome_and_keeps_the_object() -> None:
    before, after = ps.push_pair()
    tracker = PushTracker()
    tracker.observe_before(before)
    tracker.observe_after(after)
    a = tracker.observe_after(after)  # pushed again, missed
    assert not a.changed
    assert "nothing changed" in a.message
    assert a.segment_mask is not None and a.segment_mask.any()
    assert tracker.tracked


@pytest.mark.slow
def test_a_followed_object_that_slid_too_little_to_verify_is_followed_where_it_went() -> None:
    b1 = ps.RED.moved(0.07, 0.03, 0.4)
    b2 = b1.moved(0.02, 0.0, 0.1)  # about 2 cm: under the 3 cm an object must move
    frames = [ps.scene([b, ps.BLUE, ps.GREEN]) for b in (ps.RED, b1, b2)]
    got = {}
    for slide in (True, False):
        tracker = PushTracker(TrackerConfig(follow_slide=slide))
        tracker.observe_before(frames[0])
        tracker.observe_after(frames[1])
        a = tracker.observe_after(frames[2])
        got[slide] = ps.ratio_fp(a.segment_mask, frames[2].labels, 1)
        assert tracker.tracked, slide
    ratio, fp = got[True]
    assert ratio > 0.9 and fp < 0.05, got
    assert got[False][1] > 0.1, got  # kept where it was, it reaches onto the table


@pytest.mark.slow
def test_nothing_moved_on_the_first_push() -> None:
    f = ps.scene()
    a = analyse_push(f, ps.scene())
    assert not a.changed and not a.objects
    assert a.segment_mask is not None and not a.segment_mask.any()


@pytest.mark.slow
def test_bad_input_is_refused_clearly() -> None:
    tracker = PushTracker()
    with pytest.raises(InputError, match="before"):
        tracker.observe_after(ps.scene())
    f = ps.scene()
    blank = RgbdFrame(f.rgb, np.full_like(f.depth, np.nan), f.K, f.T_world_cam)
    with pytest.raises(InputError, match="no valid depth"):
        tracker.observe_before(blank)
    tracker.observe_before(f)
    with pytest.raises(InputError, match="no valid depth"):
        tracker.observe_after(blank)
    for bad in (np.array([0.1, 0.0]), np.array([np.nan, 0.0, 0.0])):
        with pytest.raises(InputError, match="push_vector must be 3 finite numbers"):
            tracker.observe_after(f, push_vector=bad)


@pytest.mark.slow
def test_the_push_vector_leads_the_pushed_hypothesis_where_the_push_sent_it() -> None:
    # the red box pushed 13 cm and turned 1 rad; without colour-region starts the search
    # has only the old pose, and finds it only from where the push sent it
    before, after = ps.push_pair(0.12, -0.05, 1.0)
    cfg = TrackerConfig(icp=IcpConfig(n_regions=0))
    found = []
    for push in (None, np.zeros(3), np.array([0.14, -0.06, 0.0])):
        tracker = PushTracker(cfg)
        hyps = tracker.observe_before(before)
        red = max(hyps, key=lambda h: (ps.lab(before).reshape(-1)[h.pixel_index] == 1).sum())
        a = tracker.observe_after(after, red.id, push_vector=push)
        found.append(ps.ratio_fp(a.segment_mask, after.labels, 1))
    assert found[0][0] < 0.5 and found[1] == found[0]  # zeros: no push known
    assert found[2][0] > 0.5 and found[2][1] < 0.05, found


@pytest.mark.slow
def test_objects_that_moved_differently_are_separated() -> None:
    red2 = SyntheticBox((0.0, 0.0), (0.08, 0.06, 0.10), 0.0, (200, 40, 40))
    blue2 = SyntheticBox((0.13, 0.0), (0.06, 0.06, 0.06), 0.3, (40, 60, 200), striped=True)
    before = ps.scene([red2, blue2, ps.GREEN])
    after = ps.scene([red2.moved(-0.06, 0.05, 0.3), blue2.moved(0.06, 0.04, -0.4), ps.GREEN])
    a = analyse_push(before, after)
    assert len(a.objects) == 2, a.message
    labels = ps.lab(after).reshape(-1)
    majority = sorted(int(np.bincount(labels[o.pixel_index]).argmax()) for o in a.objects)
    assert majority == [1, 2]


@pytest.mark.slow
def test_small_motion_is_not_accepted() -> None:
    before, after = ps.push_pair(0.015, 0.0, 0.0)
    a = analyse_push(before, after)
    assert a.changed  # the edges of the box did change …
    assert not a.accepted and not a.objects  # … but nothing moved as an object > 3 cm
    assert "none of" in a.message


def _pushed_red(before: RgbdFrame, tracker: PushTracker) -> int:
    """Id of the initial hypothesis lying most on the red box (label 1)."""
    hyps = tracker.observe_before(before)
    labels = ps.lab(before).reshape(-1)
    return max(hyps, key=lambda h: int((labels[h.pixel_index] == 1).sum())).id


@pytest.mark.slow
def test_a_touching_neighbour_that_moved_alike_is_not_merged() -> None:
    red = SyntheticBox((0.0, 0.0), (0.08, 0.06, 0.10), 0.0, (200, 40, 40))
    blue = SyntheticBox((0.07, -0.012), (0.06, 0.06, 0.06), 0.0, (40, 60, 200))
    before = ps.scene([red, blue, ps.GREEN])
    after = ps.scene([red.moved(-0.02, 0.06, 0.0), blue.moved(-0.02, 0.06, 0.0), ps.GREEN])
    fps = {}
    for gated in (True, False):
        cfg = TrackerConfig(verify=VerifyConfig(continuous_extension=gated))
        tracker = PushTracker(cfg)
        pushed = _pushed_red(before, tracker)
        a = tracker.observe_after(after, pushed)
        assert a.objects, a.message
        ratio, fps[gated] = ps.ratio_fp(a.segment_mask, after.labels, 1)
        if gated:
            assert ratio > 0.8, ratio
    assert fps[True] < 0.05, fps
    assert fps[False] > 0.2, fps  # the paper's growth takes the neighbour along


@pytest.mark.slow
def test_another_object_moving_while_the_pushed_one_stays_is_not_followed() -> None:
    before = ps.scene()
    after = ps.scene([ps.RED, ps.BLUE.moved(0.06, 0.05, 0.4), ps.GREEN])
    tracker = PushTracker()
    pushed = _pushed_red(before, tracker)
    a = tracker.observe_after(after, pushed)
    assert a.changed and not a.objects, a.message
    assert "stayed in place" in a.message
    assert a.segment_mask is not None and not a.segment_mask.any()
    assert not tracker.tracked
    # without knowing what was pushed, whatever moved is segmented (the paper)
    b = analyse_push(before, after)
    assert b.objects, b.message


def test_a_motion_agrees_with_the_push_when_it_went_along_it_about_as_far() -> None:
    pts = np.array([[0.5, 0.0, 0.7], [0.52, 0.0, 0.7], [0.5, 0.02, 0.7], [0.52, 0.02, 0.75]])
    grey = np.full((4, 3), 1 / 3, np.float32)
    hyp = Hypothesis(0, pts, grey, grey, np.arange(4), np.zeros(4, np.int32), "test")
    up = np.array([0.0, 0.0, 2.0])  # the table normal need not be a unit vector

    def moved(dx: float, dy: float, dz: float = 0.0) -> np.ndarray:
        T = np.eye(4)
        T[:3, 3] = [dx, dy, dz]
        return T

    s = SimpleNamespace(push_shift=np.array([0.15, 0.0, 0.02]), up=up)

    def agrees(hyp: Hypothesis, T: np.ndarray, s: object, cfg: TrackerConfig | None = None) -> bool:
        return agrees_with_push(hyp, T, s, cfg or TrackerConfig())  # type: ignore[arg-type]

    assert agrees(hyp, moved(0.13, 0.02, 0.01), s)  # type: ignore[arg-type]
    assert agrees(hyp, moved(0.07, 0.0), s)  # type: ignore[arg-type]
    assert not agrees(hyp, moved(0.23, 0.0), s)  # type: ignore[arg-type]  # far beyond
    assert not agrees(hyp, moved(0.10, 0.07), s)  # type: ignore[arg-type]  # sideways
    assert not agrees(hyp, moved(-0.10, 0.0), s)  # type: ignore[arg-type]  # backwards
    assert not agrees(hyp, np.eye(4), s)  # type: ignore[arg-type]  # stayed
    unknown = SimpleNamespace(push_shift=None, up=up)
    assert not agrees(hyp, moved(0.13, 0.0), unknown)  # type: ignore[arg-type]
    assert not agrees(hyp, moved(0.13, 0.0), s, TrackerConfig(push_across=0.0))


@pytest.mark.slow
def test_the_one_shot_analysis_follows_the_pushed_segment_when_told_it() -> None:
    before = ps.scene()
    after = ps.scene([ps.RED, ps.BLUE.moved(0.06, 0.05, 0.4), ps.GREEN])
    red = ps.lab(before) == 1
    # told that the red box was pushed, the blue box's motion is not taken for it
    a = analyse_push(before, after, target_mask=red, push_vector=np.array([0.1, 0.0, 0.0]))
    assert "stayed in place" in a.message and not a.objects
    # the blue box pushed: it is segmented
    blue = ps.lab(before) == 2
    b = analyse_push(before, after, target_mask=blue.astype(np.uint8))
    assert b.objects, b.message
    ratio, fp = ps.ratio_fp(b.segment_mask, after.labels, 2)
    assert ratio > 0.8 and fp < 0.05, (ratio, fp)
    with pytest.raises(InputError, match="target mask"):
        analyse_push(before, after, target_mask=red[:10])
    with pytest.raises(InputError, match="target mask"):  # the right size, turned
        analyse_push(before, after, target_mask=red.T)
    with pytest.raises(InputError, match="push_vector"):
        analyse_push(before, after, target_mask=red, push_vector=np.array([0.1, np.nan, 0.0]))


def test_the_pushed_hypothesis_of_a_segment_lies_mostly_on_it() -> None:
    grey = np.full((4, 3), 1 / 3, np.float32)

    def hyp(i: int, pixels: list[int]) -> Hypothesis:
        pts = np.zeros((len(pixels), 3))
        g = grey[: len(pixels)]
        return Hypothesis(i, pts, g, g, np.array(pixels), np.zeros(len(pixels), np.int32), "t")

    target = np.zeros(10, dtype=bool)
    target[:4] = True
    small = hyp(1, [0, 1])  # all on the segment
    large = hyp(2, [1, 2, 3, 8])  # 3 of 4 on it: the most
    spread = hyp(3, [0, 1, 2, 5, 6, 7, 9])  # 3 on it, but less than half
    assert pushed_hypothesis([small, large, spread], target) == 2
    assert pushed_hypothesis([spread], target) is None
    assert pushed_hypothesis([], target) is None
    # one barely half on it (a feature group across two touching objects) gives way to a
    # smaller one wholly on it, and stands for it only when there is no such one
    target[:8] = True
    straddle = hyp(4, [0, 1, 2, 3, 4, 10, 11, 12, 13])
    pure = hyp(5, [6, 7])
    target = np.concatenate([target, np.zeros(4, bool)])
    assert pushed_hypothesis([straddle, pure], target) == 5
    assert pushed_hypothesis([straddle], target) == 4
    assert pushed_hypothesis([straddle, pure], target, mostly=0.5) == 4


def _blue_sided(frame: RgbdFrame, label: int, top_z: float) -> RgbdFrame:
    """The frame with the sides of the box ``label`` (its points below ``top_z``) blue."""
    c = organise(frame)
    side = (ps.lab(frame).reshape(-1) == label) & c.valid
    side &= np.nan_to_num(c.points_world[:, 2], nan=1.0) < top_z - 0.004
    rgb = frame.rgb.copy().reshape(-1, 3)
    rgb[side] = (40, 60, 200)
    return dataclasses.replace(frame, rgb=rgb.reshape(frame.rgb.shape))


@pytest.mark.slow
def test_a_core_whose_faces_turned_away_gives_way_to_the_verified_points() -> None:
    # a red-topped box with blue sides, pushed twice; after the first push 20 points are
    # left of its core (the blue sides, by which it was first verified), as when the faces
    # it was first verified by turn away
    top = ps.RED.size_m[2]
    moves = [(0.07, 0.03, 0.4), (-0.05, 0.06, -0.3)]
    box, frames = ps.RED, [_blue_sided(ps.scene(), 1, top)]
    for m in moves:
        box = box.moved(*m)
        frames.append(_blue_sided(ps.scene([box, ps.BLUE, ps.GREEN]), 1, top))
    ratios = {}
    for min_core in (30, 0):
        cfg = TrackerConfig(verify=VerifyConfig(join_convex=False, min_core_points=min_core))
        tracker = PushTracker(cfg)
        tracker.observe_before(frames[0])
        first = tracker.observe_after(frames[1])
        assert first.objects, first.message
        t = tracker.tracked[0]
        assert t.core is not None and t.core_chroma is not None
        core = np.flatnonzero(t.core)
        assert np.all(t.points_world[core, 2] < top - 0.004)  # on the sides
        t.core[:] = False
        t.core[core[:: max(1, len(core) // 20)][:20]] = True
        tracker.observe_before(frames[1])
        second = tracker.observe_after(frames[2])
        ratios[min_core] = ps.ratio_fp(second.segment_mask, frames[2].labels, 1)
    # the red top meets the blue sides at a convex crease, not joined here: held by a core
    # of 20 side points the segment is the sides alone; the verified points hold the top too
    assert ratios[30][0] > 0.85 and ratios[30][1] < 0.05, ratios
    assert ratios[0][0] < 0.75, ratios
