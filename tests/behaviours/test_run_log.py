"""What the exploration's log and metrics say happened (issue 31's report defects): pushes
that moved something counted apart from attempts, one rule for the ranking's line and the
round's pick, refusals said once, one colour name per object, neighbours a push disturbed."""

from __future__ import annotations

import numpy as np

from behaviours.commands._common import pushes_words
from behaviours.run_metrics import compute_metrics
from behaviours.steps.decide import in_question, set_aside
from behaviours.steps.push import moved_something, pushes_made, pushes_moved, pushes_tally
from behaviours.steps.state import PushedObject, SceneState, keep_names
from bus.perception_msgs import SegmentInfo
from hw.fakes import synthetic_frame

# ----------------------------------------------------------------------------- pushes


def _event(status: str, moved: bool | None, accepted: int = 0) -> dict[str, object]:
    e: dict[str, object] = {"status": status, "stage": ""}
    if moved is not None:  # analysed by the push's tracking session
        e |= {"moved": moved, "accepted": accepted, "motion_m": 0.05 if moved else 0.0}
    return e


EVENTS = [
    _event("pushed", True, 2),  # moved the object
    _event("pushed", False, 0),  # "moved: no, motion 0.0 m": moved nothing
    _event("pushed", False, 1),  # the object stayed, a neighbour moved: moved something
    _event("contact", None),  # met something on the way down: an attempt, not made
]


def test_a_push_that_moved_nothing_is_made_but_not_counted_in_pushes() -> None:
    assert [moved_something(e) for e in EVENTS] == [True, False, True, False]
    assert pushes_made(EVENTS) == 3
    assert pushes_moved(EVENTS) == 2
    assert pushes_tally(EVENTS, 4) == (
        "2 of 3 pushes so far moved something (1 moved nothing; 4 attempts)"
    )
    assert pushes_tally(EVENTS[:1], 1) == "1 of 1 push so far moved something"


def test_the_metrics_keep_pushes_made_and_attempts_apart() -> None:
    m = compute_metrics(None, None, 2, 0, 1.0, push_attempts=4, pushes_made=3)
    assert (m["pushes"], m["pushes_made"], m["push_attempts"]) == (2, 3, 4)
    old = compute_metrics(None, None, 2, 0, 1.0)  # callers that know one count
    assert (old["pushes"], old["pushes_made"], old["push_attempts"]) == (2, 2, 2)


def test_pushes_words_say_the_pushes_that_moved_nothing_and_the_attempts() -> None:
    assert pushes_words(2, 4, 3) == "2 pushes (1 more moved nothing; 4 attempts)"
    assert pushes_words(2, 3, 3) == "2 pushes (1 more moved nothing)"
    assert pushes_words(3, 3, 3) == "3 pushes"
    assert pushes_words(4, 6) == "4 pushes (6 attempts)"  # a record without pushes_made


# ----------------------------------------------------------------------------- ranking


def test_the_ranking_line_and_the_pick_follow_one_rule() -> None:
    """Segment 4 ranks most doubtful but was verified by a push; 1 was pushed twice already;
    2 was given up: the segment in question is 3, and each set-aside one says why."""
    ranking = [(4, 0.62), (1, 0.5), (2, 0.4), (3, 0.3), (5, 0.1)]
    confident = {4: "pushed", 5: "ranker"}
    left, aside = in_question(ranking, confident, [2], {1: 2, 3: 1}, 2)
    assert left == [(3, 0.3)]
    assert aside == [
        (4, 0.62, "verified by a push"),
        (1, 0.5, "aimed at by 2 pushes already"),
        (2, 0.4, "given up"),
        (5, 0.1, "trusted by the ranker"),
    ]
    # with a person in the loop (no bound on pushes at a segment) 1 is still in question
    left, _ = in_question(ranking, confident, [2], {1: 2, 3: 1}, 0)
    assert left == [(1, 0.5), (3, 0.3)]
    assert set_aside(7, {7: "answer"}, [], {}, 2) == "confident (answer)"


# ----------------------------------------------------------------------------- names


def _state(labels: np.ndarray, colours: dict[int, str], frame: object = None) -> SceneState:
    segs = [
        SegmentInfo(
            i,
            colours[i],
            np.zeros(3),
            np.zeros(3),
            np.eye(3),
            np.full(3, 0.05),
            1e-4,
            [],
            int(np.count_nonzero(labels == i)),
        )
        for i in sorted(colours)
    ]
    f = frame if frame is not None else synthetic_frame()
    return SceneState(f, labels.astype(np.int32), segs)  # type: ignore[arg-type]


def _boxes(*boxes: tuple[int, int, int, int]) -> np.ndarray:
    labels = np.zeros((48, 64), np.int32)
    for k, (r0, r1, c0, c1) in enumerate(boxes, start=1):
        labels[r0:r1, c0:c1] = k
    return labels


def test_a_segment_keeps_its_colour_name_while_it_is_the_same_segment() -> None:
    """After a push the colour read off the segments wavers (the pushed "red" one reads
    "orange", the still one "yellow" reads "green"): each keeps its name; the one that took
    a neighbour (twice the size) is named afresh."""
    old = _state(
        _boxes((5, 15, 5, 15), (5, 15, 30, 40), (30, 40, 30, 40)),
        {1: "red", 2: "yellow", 3: "blue"},
    )
    after = synthetic_frame()
    # the red box moved 25 px down; the yellow one stayed; the blue one merged with a neighbour
    labels = _boxes((30, 40, 5, 15), (5, 15, 30, 40), (30, 40, 30, 50))
    new = _state(labels, {1: "orange", 2: "green", 3: "purple"}, after)
    pushed = PushedObject(
        "push-1", labels == 1, after, np.zeros((0, 3)), verified=True, name="red", named_points=100
    )
    named = keep_names(old, new, [pushed])
    assert [s.color for s in named.segments] == ["red", "yellow", "purple"]
    # without the pushed object followed into the frame, its segment is named afresh
    assert [s.color for s in keep_names(old, new).segments] == ["orange", "yellow", "purple"]
    # the object that was pushed as a segment of two boxes is one box now: named afresh
    two = PushedObject("push-1", labels == 1, after, np.zeros((0, 3)), name="red", named_points=200)
    assert keep_names(old, new, [two]).segments[0].color == "orange"


def test_the_rank_line_names_the_segment_the_round_then_picks() -> None:
    """ "Rank again: most doubtful: segment 4 …" then "Pick …: segment 1": the rank line named
    the ranking's head, the pick skipped it as verified. Both say the same segment now, and why
    the one ranked above it was set aside."""
    import py_trees
    from bh_fakes import seg_msg

    from behaviours import blackboard as bbk
    from behaviours.config import AppConfig
    from behaviours.steps.decide import doubt_words, pick_target

    bb = py_trees.blackboard.Client(name="test-run-log")
    for k in bbk.ALL_KEYS:
        bb.register_key(k, access=py_trees.common.Access.WRITE)
    bb.set(bbk.CONFIG, AppConfig(), overwrite=True)
    frame = synthetic_frame()
    assert frame.labels is not None
    st = SceneState.of(frame, seg_msg(frame.labels, "scene-1"), "segment")
    for k, v in (
        (bbk.SEGMENTATION, st),
        (bbk.RANKING, [(2, 0.6), (1, 0.3)]),
        (bbk.CONFIDENT, {2: "pushed"}),
        (bbk.GIVEN_UP, []),
        (bbk.PUSH_ATTEMPTS, {}),
        (bbk.ROUND, 0),
    ):
        bb.set(k, v, overwrite=True)
    said = doubt_words(bb)
    picked = pick_target(bb)
    first = st.describe(1)
    assert said.startswith(f"most doubtful in question: {first}, p(wrong) = 0.30"), said
    assert f"set aside: {st.describe(2)} (0.60) verified by a push" in said
    assert picked.startswith(f"{first}, p(wrong) = 0.30") and bb.get(bbk.TARGET) == 1
    bb.set(bbk.CONFIDENT, {1: "pushed", 2: "pushed"}, overwrite=True)
    assert doubt_words(bb).startswith("nothing in question (ranked above it but set aside:")
