"""What a push of the target pushes: the tracked object's points while they are where the object
is, the segment's own points once the camera sees through them (it fell over, or went where the
session did not follow it)."""

from __future__ import annotations

import numpy as np
from bh_fakes import run_board, seg_msg

from behaviours import blackboard as bbk
from behaviours import steps
from hw.fakes import synthetic_frame


def _board_with_session(points: np.ndarray):  # type: ignore[no-untyped-def]
    frame = synthetic_frame()
    assert frame.labels is not None
    bb = run_board()
    steps.adopt(bb, steps.SceneState.of(frame, seg_msg(frame.labels, "s"), "segment"))
    obj = steps.PushedObject("push-1", frame.labels == 1, frame, points, verified=True)
    bb.set(bbk.PUSH_TRACKED, {"push-1": obj}, overwrite=True)
    bb.set(bbk.PUSH_SESSION, "push-1", overwrite=True)
    return bb, frame


def test_points_the_camera_sees_through_are_counted() -> None:
    frame = synthetic_frame()
    assert frame.labels is not None
    box = steps.points_of(frame, frame.labels == 1)  # the box's top, 10 cm above the table
    assert steps.seen_through(frame, box) == (len(box), 0)
    # the same points 30 cm to the side: over the bare table, 10 cm in front of it (this
    # camera looks down world z)
    away = box + np.array([-0.3, 0.0, 0.0])
    in_view, through = steps.seen_through(frame, away)
    assert in_view > 0 and through == in_view
    # behind the seen surface (under the table): hidden, not seen through
    assert steps.seen_through(frame, box + np.array([0.0, 0.0, 0.5]))[1] == 0


def test_a_push_pushes_the_sessions_points_while_they_are_where_the_object_is() -> None:
    frame = synthetic_frame()
    assert frame.labels is not None
    box = steps.points_of(frame, frame.labels == 1)
    # the session's points: the box's top and a hidden side below it (behind the top, seen
    # from above)
    side = box[:20] + np.array([0.0, 0.0, 0.05])
    tracked = np.concatenate([box, side])
    bb, frame = _board_with_session(tracked)
    st = steps.SceneState.of(frame, seg_msg(frame.labels, "s"), "segment")
    np.testing.assert_array_equal(steps.push_points(bb, st, 1), tracked)


def test_a_push_after_the_object_fell_pushes_the_segments_points() -> None:
    """The session's points 30 cm from where the object now lies (it fell over under the push
    and the session still holds it where it stood): the push comes from the segment."""
    frame = synthetic_frame()
    assert frame.labels is not None
    box = steps.points_of(frame, frame.labels == 1)
    bb, frame = _board_with_session(box + np.array([-0.3, 0.0, 0.0]))
    st = steps.SceneState.of(frame, seg_msg(frame.labels, "s"), "segment")
    np.testing.assert_allclose(steps.push_points(bb, st, 1), box)
