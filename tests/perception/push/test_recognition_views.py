"""Learning from two pushes' views: the earlier model's points the later frame agrees with."""

from __future__ import annotations

import numpy as np
import pytest

from perception.push.cloud import organise
from perception.push.descriptor import DescriptorConfig, learn, learn_after_push
from perception.push.types import Hypothesis, HypothesisOutcome, PushAnalysis

from . import push_scenes as ps

SINGLE = DescriptorConfig(merge_views=False)


def _analysis(mask: np.ndarray, T: np.ndarray) -> PushAnalysis:
    """A push that verified hypothesis 1 moving by ``T``, segmented as ``mask``."""
    idx = np.flatnonzero(mask)
    z3 = np.zeros((len(idx), 3))
    hyp = Hypothesis(
        1,
        z3,
        z3.astype(np.float32),
        z3.astype(np.float32),
        idx,
        np.ones(len(idx), np.int32),
        "test",
    )
    out = HypothesisOutcome(1, "test", T, 0.08, 0.001, 1.0, True, "", np.ones(len(idx), bool))
    return PushAnalysis(True, "", None, outcomes=[out], objects=[hyp], segment_mask=mask)


@pytest.mark.slow
def test_the_part_a_later_mask_missed_comes_from_the_earlier_view() -> None:
    move = (0.07, 0.03, 0.4)
    before, after = ps.push_pair(*move)
    T = ps.gt_motion(ps.RED, *move)
    cb, ca = organise(before), organise(after)
    red_b, green_b = ps.lab(before) == 1, ps.lab(before) == 3
    red_a = ps.lab(after) == 1
    # push 1's mask: the red box and a strip of the green one next to it
    strip = green_b & (np.cumsum(green_b.reshape(-1)).reshape(green_b.shape) < 60)
    first = learn(cb, red_b | strip)
    # push 2's: the red box but for its lowest quarter of pixel rows
    rows = np.nonzero(red_a)[0]
    part = red_a & (np.arange(red_a.shape[0])[:, None] < np.quantile(rows, 0.75))
    plain = learn_after_push(first, ca, _analysis(part, T), SINGLE)
    merged = learn_after_push(first, ca, _analysis(part, T))
    assert plain is not None and merged is not None
    assert len(merged.points_world) > 1.15 * len(plain.points_world)
    # the added points lie on the red box where push 2 sees it, none on the green strip
    idx, inside = ca.project(merged.points_world[len(plain.points_world) :])
    on = ps.lab(after).reshape(-1)[idx[inside]]
    assert inside.mean() > 0.9 and np.mean(on == 1) > 0.95
    green = np.array([40, 180, 60]) / 280.0
    assert np.linalg.norm(merged.chroma - green, axis=1).min() > 0.1
    # off: the new mask's points alone
    np.testing.assert_allclose(plain.points_world, learn(ca, part).points_world)
    # a complete later mask gains (almost) nothing: learned from it alone
    whole = learn_after_push(first, ca, _analysis(red_a, T))
    assert whole is not None
    np.testing.assert_allclose(whole.points_world, learn(ca, red_a).points_world)


@pytest.mark.slow
def test_an_earlier_mask_that_held_a_neighbour_adds_nothing() -> None:
    move = (0.07, 0.03, 0.4)
    before, after = ps.push_pair(*move)
    T = ps.gt_motion(ps.RED, *move)
    cb, ca = organise(before), organise(after)
    red_b, blue_b, red_a = ps.lab(before) == 1, ps.lab(before) == 2, ps.lab(after) == 1
    first = learn(cb, red_b | blue_b)  # the blue box did not move with the red one
    rows = np.nonzero(red_a)[0]
    part = red_a & (np.arange(red_a.shape[0])[:, None] < np.quantile(rows, 0.75))
    merged = learn_after_push(first, ca, _analysis(part, T))
    assert merged is not None
    np.testing.assert_allclose(merged.points_world, learn(ca, part).points_world)
    # without the gate the red box's missing part would have been added
    ungated = learn_after_push(
        first, ca, _analysis(part, T), DescriptorConfig(merge_max_conflict=1.0)
    )
    assert ungated is not None and len(ungated.points_world) > len(merged.points_world)
