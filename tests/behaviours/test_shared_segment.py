"""A segment holding two distinct objects verified by pushing is not one object: never trusted
for either, and split when the push that verified one of them lands it there."""

from __future__ import annotations

from typing import Any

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


#: One segment (1) over columns 5…40 of rows 10…30, another (2) over columns 45…60.
LABELS = (_box(10, 30, 5, 40).astype(np.int32) + 2 * _box(10, 30, 45, 60)).astype(np.int32)
BANANA = _box(10, 30, 5, 28)  # a verified object in segment 1 …
LEMON = _box(12, 24, 30, 38)  # … and another, pushed into it: disjoint from the first


def test_two_disjoint_verified_objects_in_one_segment_are_found() -> None:
    got = steps.shared_segments(LABELS, {"push-4": BANANA, "push-3": LEMON})
    assert got == {1: ["push-4", "push-3"]}


def test_objects_in_segments_of_their_own_or_one_inside_the_other_are_not() -> None:
    other = _box(10, 30, 46, 58)  # in segment 2
    assert steps.shared_segments(LABELS, {"a": BANANA, "b": other}) == {}
    fragment = _box(12, 20, 8, 16)  # a session that verified a fragment of the banana
    assert steps.shared_segments(LABELS, {"a": BANANA, "b": fragment}) == {}
    # an object mostly outside segment 1 is not held by it
    straddling = _box(10, 30, 36, 52)  # 4 of its 16 columns in segment 1, 7 in segment 2
    assert steps.shared_segments(LABELS, {"a": BANANA, "b": straddling}) == {}


def _reply(session: str, mask: np.ndarray) -> PushTrackReply:
    return PushTrackReply(
        session, PushTrackPhase.AFTER, "moved", mask.astype(np.uint8), np.zeros((5, 3)),
        True, True, True, 0.1, 40, 1, 3, 1, 1,
    )  # fmt: skip


def _after_push_4() -> tuple[py_trees.blackboard.Client, Any]:
    """The board after push-4 (the banana) with push-3 (the lemon) verified, and the
    re-segmentation's call with its request made."""
    bb = run_board()
    frame = synthetic_frame(seed=3)
    bb.set(bbk.FRAME, frame, overwrite=True)
    steps.adopt(bb, steps.SceneState.of(frame, seg_msg(LABELS, "scene-1"), "push"))
    verified = {
        "push-3": steps.PushedObject("push-3", LEMON, frame, np.zeros((0, 3)), True, 30),
        "push-4": steps.PushedObject("push-4", BANANA, frame, np.zeros((0, 3)), True, 40),
    }
    bb.set(bbk.VERIFIED, verified, overwrite=True)
    bb.set(bbk.PUSH_SESSION, "push-4", overwrite=True)
    call = steps.segment_call(AppConfig(), "push")
    call.request(bb)
    return bb, call


def _pushed_into_the_lemon() -> py_trees.blackboard.Client:
    """The board after push-4 moved the banana into the lemon push-3 verified, both seen in
    the new frame, and its re-segmentation made one segment of the two."""
    bb, call = _after_push_4()
    note = call.on_reply(bb, seg_msg(LABELS, "scene-2"))
    assert "segment 1 (red) holds 2 verified objects (push-4, push-3)" in note
    bb.set(bbk.PUSH_ANALYSIS, _reply("push-4", BANANA), overwrite=True)
    return bb


def test_the_segment_of_two_verified_objects_is_not_trusted_but_split() -> None:
    bb = _pushed_into_the_lemon()
    assert 1 not in bb.get(bbk.CONFIDENT)
    assert bb.get(bbk.SHARED) == {1: ["push-4", "push-3"]}
    note = steps.verify_push(bb)
    assert "also holds the object verified by push-3" in note
    assert bb.get(bbk.SPLIT) == 1
    assert 1 not in bb.get(bbk.CONFIDENT)
    req = steps.split_call(AppConfig()).request(bb)
    assert (req.segment_id, req.nobjects) == (1, 2)


def test_one_verified_object_in_its_segment_is_trusted_as_before() -> None:
    bb = run_board()
    frame = synthetic_frame(seed=3)
    bb.set(bbk.FRAME, frame, overwrite=True)
    steps.adopt(bb, steps.SceneState.of(frame, seg_msg(LABELS, "scene-1"), "push"))
    obj = steps.PushedObject("push-4", BANANA, frame, np.zeros((0, 3)), True, 40)
    bb.set(bbk.VERIFIED, {"push-4": obj}, overwrite=True)
    bb.set(bbk.PUSH_SESSION, "push-4", overwrite=True)
    call = steps.segment_call(AppConfig(), "push")
    call.request(bb)
    call.on_reply(bb, seg_msg(LABELS, "scene-2"))
    bb.set(bbk.PUSH_ANALYSIS, _reply("push-4", BANANA), overwrite=True)
    assert bb.get(bbk.SHARED) == {}
    steps.verify_push(bb)
    assert bb.get(bbk.CONFIDENT).get(1) == "pushed"
    assert bb.get(bbk.SPLIT) is None


def _merged_halves(confirmed: bool) -> py_trees.blackboard.Client:
    """The board after push-4's re-segmentation, in which the perception service merged the
    banana push-4 verified with the lemon push-3 verified (two halves of one object that moved
    as one): under one push direction (a hypothesis, joined) or confirmed by a second."""
    bb, call = _after_push_4()
    reply = seg_msg(LABELS, "scene-2")
    reply.merged_sessions = {"push-4": "push-4", "push-3": "push-4"}
    reply.joined_sessions = [] if confirmed else ["push-4", "push-3"]
    reply.extended_sessions = ["push-4"]
    note = call.on_reply(bb, reply)
    assert "holds 2 verified objects" not in note
    # named by the segment the step image shows, not by the sessions alone
    assert "; segment 1 (red) is one object: push-3's and push-4's, which moved as one" in note
    assert "; segment 1 (red), push-4's object, took what a push uncovered of it" in note
    bb.set(bbk.PUSH_ANALYSIS, _reply("push-4", BANANA), overwrite=True)
    return bb


def test_two_verified_objects_merged_as_one_are_doubtful_until_confirmed_never_split() -> None:
    bb = _merged_halves(confirmed=False)
    assert bb.get(bbk.SHARED) == {}
    assert 1 not in bb.get(bbk.CONFIDENT)
    note = steps.verify_push(bb)
    assert "kept doubtful" in note
    assert bb.get(bbk.SPLIT) is None and 1 not in bb.get(bbk.CONFIDENT)
    py_trees.blackboard.Blackboard.clear()
    bb = _merged_halves(confirmed=True)
    assert bb.get(bbk.SHARED) == {}
    assert bb.get(bbk.CONFIDENT).get(1) == "pushed"
    steps.verify_push(bb)
    assert bb.get(bbk.SPLIT) is None and bb.get(bbk.CONFIDENT).get(1) == "pushed"


def test_the_verify_step_names_the_segment_the_object_was_pushed_as() -> None:
    """Segments are numbered anew in every segmentation: the verify step names the segment
    holding the object now and the one it was pushed as, when they differ."""
    bb = _merged_halves(confirmed=True)
    bb.set(bbk.PUSH_EVENTS, [{"target_name": "segment 8 (pink)"}], overwrite=True)
    note = steps.verify_push(bb)
    assert note.startswith("segment 1 (red), pushed as segment 8 (pink), moved as one object")
    bb.set(bbk.PUSH_EVENTS, [{"target_name": "segment 1 (red)"}], overwrite=True)
    assert steps.verify_push(bb).startswith("segment 1 (red) moved as one object")
