"""The tracker's KD-tree over a push's before points is the last push's tree over the same
cloud (its after frame): reusing it gives the same analysis as building it again."""

from __future__ import annotations

import numpy as np

from bus.messages import RgbdFrame
from perception.push.colour_icp import ColourTree
from perception.push.synthetic import render
from perception.push.tracker import PushTracker, TrackerConfig
from perception.push.tracking.relocalisation import after_view

from . import push_scenes as ps


def _frames() -> list[RgbdFrame]:
    red1 = ps.RED.moved(0.05, 0.0, 0.0)
    red2 = red1.moved(0.05, 0.01, 0.1)
    return [render([*boxes, ps.GREEN], ps.W, ps.H) for boxes in ([ps.RED], [red1], [red2])]


def _pushed(tracker: PushTracker, frame: RgbdFrame) -> int:
    hyps = tracker.observe_before(frame)
    lab = ps.lab(frame).reshape(-1)
    return max((int((lab[h.pixel_index] == 1).sum()), h.id) for h in hyps)[1]


def test_the_before_tree_is_the_last_after_tree_and_changes_nothing() -> None:
    frames = _frames()
    cfg = TrackerConfig()
    reused, fresh = PushTracker(cfg), PushTracker(cfg)
    results = []
    for tracker, keep in ((reused, True), (fresh, False)):
        pushed = _pushed(tracker, frames[0])
        assert tracker.state.before_tree is None  # a new before frame: nothing to reuse
        tracker.observe_after(frames[1], pushed)
        last = tracker.last_context
        assert last is not None and tracker.state.before_tree is last.full_tree
        if not keep:
            tracker.state.before_tree = None
        results.append(tracker.observe_after(frames[2]))
    a, b = results
    assert a.segment_mask is not None and b.segment_mask is not None
    assert a.segment_mask.any()
    np.testing.assert_array_equal(a.segment_mask, b.segment_mask)
    assert [o.accepted for o in a.outcomes] == [o.accepted for o in b.outcomes]
    for oa, ob in zip(a.outcomes, b.outcomes, strict=True):
        np.testing.assert_allclose(oa.T_motion, ob.T_motion)


def test_a_reused_tree_answers_as_a_fresh_one() -> None:
    frames = _frames()
    tracker = PushTracker()
    tracker.observe_after(frames[1], _pushed(tracker, frames[0]))
    kept = tracker.state.before_tree
    cloud = tracker.state.before
    assert kept is not None and cloud is not None
    vb = np.flatnonzero(cloud.valid)
    built = ColourTree(cloud.points_world[vb], cloud.chroma[vb], tracker.config.icp.colour_weight_m)
    np.testing.assert_array_equal(kept.features, built.features)
    q = cloud.points_world[vb][::7] + 0.003
    qc = cloud.chroma[vb][::7]
    for x, y in zip(kept.query(q, qc, 0.04), built.query(q, qc, 0.04), strict=True):
        np.testing.assert_array_equal(x, y)


def test_a_new_before_frame_drops_the_kept_tree() -> None:
    frames = _frames()
    tracker = PushTracker()
    tracker.observe_after(frames[1], _pushed(tracker, frames[0]))
    assert tracker.state.before_tree is not None
    tracker.observe_before(frames[1])
    assert tracker.state.before_tree is None
    # nothing changed: the after frame is the next before frame, with no tree kept
    tracker.observe_after(frames[1], _pushed(tracker, frames[1]))
    tracker.observe_after(frames[1])
    assert tracker.state.before_tree is None


def test_a_shared_view_of_the_after_frame_gives_the_same_analysis() -> None:
    frames = _frames()
    cfg = TrackerConfig()
    view = after_view(frames[1], cfg.icp.colour_weight_m)
    odd = after_view(frames[1], 2 * cfg.icp.colour_weight_m)  # another colour weight: ignored
    out = []
    for v in (None, view, odd):
        tracker = PushTracker(cfg)
        out.append((tracker, tracker.observe_after(frames[1], _pushed(tracker, frames[0]), view=v)))
    (_, plain), (shared, with_view), (_, with_odd) = out
    assert shared.last_context is not None and shared.last_context.full_tree is view.full_tree
    assert shared.state.before is view.cloud
    assert plain.segment_mask is not None and plain.segment_mask.any()
    for other in (with_view, with_odd):
        assert other.segment_mask is not None
        np.testing.assert_array_equal(plain.segment_mask, other.segment_mask)
        for oa, ob in zip(plain.outcomes, other.outcomes, strict=True):
            assert oa.accepted == ob.accepted
            np.testing.assert_allclose(oa.T_motion, ob.T_motion)
