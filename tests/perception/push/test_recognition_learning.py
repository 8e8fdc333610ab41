"""Which push's segmentation the object is learned from (Table I of ``eval push``)."""

from __future__ import annotations

import numpy as np
import pytest

from perception.push.cloud import organise
from perception.push.descriptor import learn, learn_after_push
from perception.push.types import Hypothesis, PushAnalysis

from . import push_scenes as ps


def _analysis(mask: np.ndarray, moved: bool) -> PushAnalysis:
    """A push's analysis with a segmentation; ``moved``: the object verified moving."""
    idx = np.flatnonzero(mask)
    hyp = Hypothesis(
        1,
        np.zeros((len(idx), 3)),
        np.zeros((len(idx), 3), np.float32),
        np.zeros((len(idx), 3), np.float32),
        idx,
        np.ones(len(idx), np.int32),
        "test",
    )
    return PushAnalysis(True, "", None, objects=[hyp] if moved else [], segment_mask=mask)


@pytest.mark.slow
def test_a_push_that_did_not_verify_the_object_moving_keeps_the_earlier_model() -> None:
    frame = ps.scene()
    cloud = organise(frame)
    red, blue = ps.lab(frame) == 1, ps.lab(frame) == 2
    first = learn_after_push(None, cloud, _analysis(red, moved=True))
    assert first is not None
    np.testing.assert_allclose(first.points_world, learn(cloud, red).points_world)
    # push 2 lost the object (no segmentation) or kept its old place projected: push 1's
    assert learn_after_push(first, cloud, _analysis(np.zeros_like(red), moved=False)) is first
    assert learn_after_push(first, cloud, _analysis(blue, moved=False)) is first
    # push 2 verified it moving: its segmentation
    second = learn_after_push(first, cloud, _analysis(blue, moved=True))
    assert second is not None and second is not first
    np.testing.assert_allclose(second.points_world, learn(cloud, blue).points_world)
    # without an earlier model the only segmentation there is
    assert learn_after_push(None, cloud, _analysis(blue, moved=False)) is not None
    # too few pixels to learn from: the earlier model stays
    tiny = np.zeros_like(red)
    tiny.reshape(-1)[np.flatnonzero(blue)[:5]] = True
    assert learn_after_push(first, cloud, _analysis(tiny, moved=True)) is first
    assert learn_after_push(None, cloud, _analysis(tiny, moved=True)) is None
