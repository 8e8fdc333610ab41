"""The Table I replay (``eval_push.replay``): the model learned as the eval does, and its source."""

from __future__ import annotations

import numpy as np
import pytest

from behaviours.commands.eval_push.replay import learn_as_eval
from perception.push.cloud import organise
from perception.push.descriptor import DescriptorConfig, learn
from perception.push.types import Hypothesis, PushAnalysis

from . import push_scenes as ps


def _analysis(mask: np.ndarray, moved: bool) -> PushAnalysis:
    idx = np.flatnonzero(mask)
    z3 = np.zeros((len(idx), 3))
    hyp = Hypothesis(
        1, z3, z3.astype(np.float32), z3.astype(np.float32), idx, np.ones(len(idx), np.int32), "t"
    )
    return PushAnalysis(True, "", None, objects=[hyp] if moved else [], segment_mask=mask)


@pytest.mark.slow
def test_the_note_gives_each_push_mask_and_the_push_learned_from() -> None:
    frame = ps.scene()
    red = ps.lab(frame) == 1
    half = red & (np.cumsum(red.reshape(-1)).reshape(red.shape) <= red.sum() // 2)
    cfg = DescriptorConfig()
    # push 2 verified the object moving: its (half) segmentation
    model, note = learn_as_eval(
        [(frame, _analysis(red, True)), (frame, _analysis(half, True))], 1, cfg
    )
    assert model is not None
    np.testing.assert_allclose(model.points_world, learn(organise(frame), half).points_world)
    assert note == (
        "push-1 mask ratio 1.00 fp 0.00; push-2 mask ratio 0.50 fp 0.00; model from push 2 "
        "(its own surface 0.36 outside its box)"  # the other half of the box
    )
    # push 2 did not: push 1's model stays
    model, note = learn_as_eval(
        [(frame, _analysis(red, True)), (frame, _analysis(half, False))], 1, cfg
    )
    assert model is not None
    np.testing.assert_allclose(model.points_world, learn(organise(frame), red).points_world)
    assert note.endswith(
        "push-2 mask ratio 0.50 fp 0.00; model from push 1 (its own surface 0.00 outside its box)"
    )
    # nothing to learn from
    empty = np.zeros_like(red)
    model, note = learn_as_eval([(frame, _analysis(empty, True))], 1, cfg)
    assert model is None and note == "push-1 mask ratio 0.00 fp 0.00"
