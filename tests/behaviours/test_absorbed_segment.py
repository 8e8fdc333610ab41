"""A verified object's segment that took what lies on the object, or what a push uncovered of it
(the reply's ``extended_sessions``), is the object: trusted after its push even where the
object's verified pixels are under half of it, not split."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from bh_fakes import box_mask as _box
from bh_fakes import run_board, seg_msg

from behaviours import blackboard as bbk
from behaviours import steps
from behaviours.config import AppConfig
from bus.perception_msgs import PushTrackPhase, PushTrackReply
from hw.fakes import synthetic_frame

pytestmark = pytest.mark.usefixtures("clean_blackboard")


#: The pushed cube's segment (1: its verified face and its other colours), a box (2).
LABELS = (_box(10, 30, 5, 40).astype(np.int32) + 2 * _box(10, 30, 45, 60)).astype(np.int32)
FACE = _box(10, 30, 5, 15)  # the verified face: under half of segment 1


def _after_push(extended: list[str]) -> py_trees.blackboard.Client:
    bb = run_board()
    frame = synthetic_frame(seed=3)
    bb.set(bbk.FRAME, frame, overwrite=True)
    steps.adopt(bb, steps.SceneState.of(frame, seg_msg(LABELS, "scene-1"), "push"))
    obj = steps.PushedObject("push-1", FACE, frame, np.zeros((0, 3)), True, 40)
    bb.set(bbk.VERIFIED, {"push-1": obj}, overwrite=True)
    bb.set(bbk.PUSH_SESSION, "push-1", overwrite=True)
    call = steps.segment_call(AppConfig(), "push")
    call.request(bb)
    reply = seg_msg(LABELS, "scene-2")
    reply.extended_sessions = extended
    call.on_reply(bb, reply)
    analysis = PushTrackReply(
        "push-1", PushTrackPhase.AFTER, "moved", FACE.astype(np.uint8), np.zeros((5, 3)),
        True, True, True, 0.1, 40, 1, 3, 1, 1,
    )  # fmt: skip
    bb.set(bbk.PUSH_ANALYSIS, analysis, overwrite=True)
    return bb


def test_a_segment_that_took_what_lies_on_the_object_is_trusted_not_split() -> None:
    bb = _after_push(["push-1"])
    assert bb.get(bbk.EXTENDED) == {1: ["push-1"]}
    said = steps.verify_push(bb)
    assert "lies on it" in said
    assert bb.get(bbk.CONFIDENT).get(1) == "pushed"
    assert bb.get(bbk.SPLIT) is None


def test_without_it_a_segment_mostly_not_the_object_is_split() -> None:
    bb = _after_push([])
    assert bb.get(bbk.EXTENDED) == {}
    said = steps.verify_push(bb)
    assert "holds more than one object" in said
    assert bb.get(bbk.SPLIT) == 1
