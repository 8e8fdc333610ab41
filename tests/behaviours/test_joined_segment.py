"""A segment that took another segment by the pushed object's motion under one push direction
is a hypothesis (a neighbour pushed along moves so too): not trusted until the perception
service says a push in another direction confirmed it (``joined_sessions``)."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from bh_fakes import box_mask as _box
from bh_fakes import run_board, seg_msg

from behaviours import blackboard as bbk
from behaviours import steps
from behaviours.config import AppConfig
from behaviours.steps.decide import uncertain
from bus.perception_msgs import PushTrackPhase, PushTrackReply
from hw.fakes import synthetic_frame

pytestmark = pytest.mark.usefixtures("clean_blackboard")


#: The pushed mug's segment (1: its verified piece and the piece that moved with it), a box (2).
LABELS = (_box(10, 30, 5, 40).astype(np.int32) + 2 * _box(10, 30, 45, 60)).astype(np.int32)
MUG = _box(10, 30, 5, 28)  # the verified piece


def _reply(mask: np.ndarray) -> PushTrackReply:
    return PushTrackReply(
        "push-1", PushTrackPhase.AFTER, "moved", mask.astype(np.uint8), np.zeros((5, 3)),
        True, True, True, 0.1, 40, 1, 3, 1, 1,
    )  # fmt: skip


def _after_push(joined: list[str]) -> tuple[py_trees.blackboard.Client, str]:
    """The board after push-1 moved the mug and its re-segmentation, whose reply names
    ``joined`` as the sessions that took a segment by one push direction."""
    bb = run_board()
    frame = synthetic_frame(seed=3)
    bb.set(bbk.FRAME, frame, overwrite=True)
    steps.adopt(bb, steps.SceneState.of(frame, seg_msg(LABELS, "scene-1"), "push"))
    obj = steps.PushedObject("push-1", MUG, frame, np.zeros((0, 3)), True, 40)
    bb.set(bbk.VERIFIED, {"push-1": obj}, overwrite=True)
    bb.set(bbk.PUSH_SESSION, "push-1", overwrite=True)
    bb.set(bbk.CONFIDENT, {1: "pushed"}, overwrite=True)  # carried from an earlier push
    call = steps.segment_call(AppConfig(), "push")
    call.request(bb)
    reply = seg_msg(LABELS, "scene-2")
    reply.joined_sessions = joined
    note = call.on_reply(bb, reply)
    bb.set(bbk.PUSH_ANALYSIS, _reply(MUG), overwrite=True)
    return bb, note


def test_a_segment_joined_under_one_push_direction_is_kept_doubtful() -> None:
    bb, note = _after_push(["push-1"])
    assert "not trusted until a push in another direction" in note
    assert bb.get(bbk.JOINED) == {1: ["push-1"]}
    assert 1 not in bb.get(bbk.CONFIDENT)
    said = steps.verify_push(bb)
    assert "kept doubtful" in said
    assert 1 not in bb.get(bbk.CONFIDENT)
    assert bb.get(bbk.SPLIT) is None  # not split either: the next push decides
    bb.set(bbk.RANKING, [(1, 0.1), (2, 0.05)], overwrite=True)
    assert 1 in [i for i, _ in uncertain(bb)]  # it will be pushed again


def test_a_confirmed_join_is_trusted() -> None:
    bb, _ = _after_push([])
    assert bb.get(bbk.JOINED) == {}
    steps.verify_push(bb)
    assert bb.get(bbk.CONFIDENT).get(1) == "pushed"
