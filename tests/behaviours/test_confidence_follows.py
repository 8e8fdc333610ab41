"""Trust earned by a push follows the verified object across re-segmentations, not its pixels."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from bh_fakes import run_board, seg_msg

from behaviours import blackboard as bbk
from behaviours import steps
from hw.fakes import synthetic_frame

pytestmark = pytest.mark.usefixtures("clean_blackboard")


def _labels(*regions: tuple[int, int]) -> np.ndarray:
    """(48, 64) labels: segment k+1 on columns regions[k] of rows 10…30."""
    out = np.zeros((48, 64), np.int32)
    for k, (c0, c1) in enumerate(regions, start=1):
        out[10:30, c0:c1] = k
    return out


def _verified(mask: np.ndarray, frame: object) -> steps.PushedObject:
    return steps.PushedObject("push-1", mask, frame, np.zeros((0, 3)), verified=True)  # type: ignore[arg-type]


def _scene() -> py_trees.blackboard.Client:
    """A board whose segment 1 (columns 5…20) holds the object verified by push-1 and is
    trusted; segment 2 (columns 30…45) is another object."""
    bb = run_board()
    frame0 = synthetic_frame(seed=0)
    before = _labels((5, 20), (30, 45))
    steps.adopt(bb, steps.SceneState.of(frame0, seg_msg(before, "scene-1"), "segment"))
    bb.set(bbk.VERIFIED, {"push-1": _verified(before == 1, frame0)}, overwrite=True)
    bb.set(bbk.CONFIDENT, {1: "pushed"}, overwrite=True)
    return bb


def test_a_pushed_objects_trust_does_not_stay_on_the_pixels_another_object_took() -> None:
    """The verified object was pushed away (columns 45…60) and the other one slid into its
    old place: the segment on the old pixels is not trusted, the object's new segment is."""
    bb = _scene()
    frame1 = synthetic_frame(seed=1)
    after = _labels((5, 20), (45, 60))  # 1: the other object, now where the verified one was
    verified = dict(bb.get(bbk.VERIFIED))
    verified["push-1"] = _verified(after == 2, frame1)  # the session followed it there
    bb.set(bbk.VERIFIED, verified, overwrite=True)
    steps.adopt(bb, steps.SceneState.of(frame1, seg_msg(after, "scene-2"), "push"))
    assert bb.get(bbk.CONFIDENT) == {2: "pushed"}


def test_trust_of_an_object_not_found_in_a_new_frame_goes_to_no_segment() -> None:
    """The session's object is still of the old frame (not found again yet): no segment of the
    new frame is trusted on its behalf, least of all the one on its old pixels."""
    bb = _scene()
    after = _labels((5, 20), (45, 60))
    steps.adopt(bb, steps.SceneState.of(synthetic_frame(seed=1), seg_msg(after, "s2"), "push"))
    assert bb.get(bbk.CONFIDENT) == {}


def test_a_resegmentation_of_the_same_frame_keeps_the_trust_on_the_same_pixels() -> None:
    """A split of the same frame renumbers the segments: the trust goes with the pixels (and
    the object's session agrees)."""
    bb = _scene()
    st = bb.get(bbk.SEGMENTATION)
    split = _labels((0, 3), (5, 20), (30, 37), (37, 45))  # a new segment left of the object
    steps.adopt(bb, steps.SceneState.of(st.frame, seg_msg(split, "scene-1"), "split"))
    assert bb.get(bbk.CONFIDENT) == {2: "pushed"}


def test_two_sessions_of_one_object_count_once_and_neither_is_followed_while_it_stays() -> None:
    """Two sessions verified the same object (masks of one frame, IoU ≥ 0.5): one of them —
    the more verified — is kept; a session whose object is still there is not lost even when
    another session's mask took all its pixels (it would be followed after every push)."""
    frame = synthetic_frame()
    mask = frame.labels == 1  # type: ignore[operator]
    a = steps.PushedObject("push-1", mask, frame, np.zeros((0, 3)), verified=True, n_verified=40)
    b = steps.PushedObject("push-2", mask, frame, np.zeros((0, 3)), verified=True, n_verified=90)
    other = steps.PushedObject(
        "push-3", frame.labels == 2, frame, np.zeros((0, 3)), verified=True, n_verified=10
    )
    both = {"push-1": a, "push-2": b, "push-3": other}
    assert list(steps.distinct_objects(both)) == ["push-2", "push-3"]
    later = synthetic_frame(seed=1)  # the same view, nothing moved
    known = {sid for sid, _ in steps.known_objects(later, both)}
    assert known == {"push-2", "push-3"}  # push-1's pixels all went to push-2
    assert steps.lost_objects(later, both, known) == []
    assert steps.still_there(later, a) is not None


def test_a_small_segment_s_pushes_follow_it_when_its_outline_jitters() -> None:
    """A 6 × 6 px segment whose outline moved by 3 px (intersection over union 0.33) keeps the
    pushes aimed at it; a large one moved as far keeps them by overlap; a small segment whose
    nearest new segment is another object's, or far off, does not take its count."""
    frame = synthetic_frame(seed=0)
    before = np.zeros((48, 64), np.int32)
    before[10:16, 10:16] = 1  # small
    before[20:44, 30:60] = 2  # large
    after = np.zeros_like(before)
    after[13:19, 13:19] = 1  # the small one, jittered
    after[23:47, 33:63] = 2
    old = steps.SceneState.of(frame, seg_msg(before, "s1"), "segment")
    new = steps.SceneState.of(frame, seg_msg(after, "s2"), "push")
    assert steps.carry_over(old, new, [1, 2]) == {1: 1, 2: 2}
    far = np.zeros_like(before)
    far[30:36, 2:8] = 1  # a small segment 20 px away: not the same one
    far[23:47, 33:63] = 2
    moved = steps.SceneState.of(frame, seg_msg(far, "s3"), "push")
    assert steps.carry_over(old, moved, [1, 2]) == {2: 2}
    # a small new segment nearer another old small segment than to this one: not taken
    two = np.zeros_like(before)
    two[10:16, 10:16] = 1
    two[10:16, 18:24] = 2
    between = np.zeros_like(before)
    between[10:16, 15:21] = 1  # 5 px from 1, 3 px from 2
    o2 = steps.SceneState.of(frame, seg_msg(two, "s4"), "segment")
    n2 = steps.SceneState.of(frame, seg_msg(between, "s5"), "push")
    assert 1 not in steps.carry_over(o2, n2, [1])
