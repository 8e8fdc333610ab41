"""Objects an earlier push moved differently stay apart (``TrackerConfig.cut_apart``): a
touching same-coloured neighbour that moves as one with the followed object from the second
push on is not grown into."""

from __future__ import annotations

import numpy as np
import pytest

from perception.push.synthetic import SyntheticBox, render
from perception.push.tracker import PushTracker, TrackerConfig

from . import push_scenes as ps

Move = tuple[float, float, float]


def _two_pushes(
    config: TrackerConfig, a: SyntheticBox, b: SyntheticBox, first: tuple[Move, Move], second: Move
) -> tuple[tuple[float, float], tuple[float, float], PushTracker]:
    """Push box ``a`` (label 1) twice; ``b`` (label 2) moves by ``first[1]`` on the first
    push and as ``a`` does on the second. Segmentation ratio / false-positive rate of
    ``a`` after each push."""
    a1, b1 = a.moved(*first[0]), b.moved(*first[1])
    a2, b2 = a1.moved(*second), b1.moved(*second)
    frames = [render([*boxes, ps.GREEN], ps.W, ps.H) for boxes in ([a, b], [a1, b1], [a2, b2])]
    tracker = PushTracker(config)
    hyps = tracker.observe_before(frames[0])
    lab = ps.lab(frames[0]).reshape(-1)
    pushed = max(
        (int((lab[h.pixel_index] == 1).sum()), h.id)
        for h in hyps
        if (lab[h.pixel_index] == 1).mean() >= 0.5
    )[1]
    one = tracker.observe_after(frames[1], pushed)
    tracker.observe_before(frames[1])
    two = tracker.observe_after(frames[2])
    return (
        ps.ratio_fp(one.segment_mask, ps.lab(frames[1]), 1),
        ps.ratio_fp(two.segment_mask, ps.lab(frames[2]), 1),
        tracker,
    )


# two blue striped boxes of one height; the first push sends the small one 13 cm against
# the larger one, which it nudges 4 cm: from then on they touch, their tops flush
SMALL = SyntheticBox((0.0, -0.02), (0.05, 0.05, 0.06), 0.0, (40, 60, 200), striped=True)
LARGE = SyntheticBox((0.0, 0.125), (0.08, 0.06, 0.06), 0.0, (40, 60, 200), striped=True)
APART = ((0.0, 0.13, 0.0), (0.0, 0.04, 0.0))


@pytest.mark.slow
def test_a_neighbour_the_first_push_moved_differently_is_not_grown_into_on_the_second() -> None:
    first, second, tracker = _two_pushes(TrackerConfig(), SMALL, LARGE, APART, (0.10, 0.0, 0.0))
    assert first[0] > 0.8 and first[1] < 0.05
    assert tracker.apart  # the first push told them apart
    # without the rule the second push's segment grows over the flush top of the neighbour
    _, second0, _ = _two_pushes(
        TrackerConfig(cut_apart=False), SMALL, LARGE, APART, (0.10, 0.0, 0.0)
    )
    assert second0[1] > 0.4
    # with it the part of the neighbour that its own hypothesis held is cut off (the rest,
    # beyond ``verify.point_distance_m`` of those points, stays)
    assert second[0] > 0.9 and second[1] < 0.3


@pytest.mark.slow
def test_a_neighbour_that_always_moved_alike_is_not_told_apart() -> None:
    # the two move as one on both pushes: nothing separates them, the rule changes nothing
    together = ((0.06, 0.0, 0.0), (0.06, 0.0, 0.0))
    small = SyntheticBox((0.0, 0.035), (0.05, 0.05, 0.06), 0.0, (40, 60, 200), striped=True)
    on = _two_pushes(TrackerConfig(), small, LARGE, together, (0.0, 0.07, 0.0))
    off = _two_pushes(TrackerConfig(cut_apart=False), small, LARGE, together, (0.0, 0.07, 0.0))
    assert not on[2].apart
    np.testing.assert_allclose(on[1], off[1])
