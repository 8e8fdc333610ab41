"""Segment numbers linked across segmentation steps (the report's table)."""

from __future__ import annotations

import numpy as np
import pytest

from behaviours.segment_links import Tracks, link, overlaps


def _scene(*boxes: tuple[int, int, int, int, int]) -> np.ndarray:
    lab = np.zeros((20, 30), np.int32)
    for sid, r0, r1, c0, c1 in boxes:
        lab[r0:r1, c0:c1] = sid
    return lab


def test_overlap_is_intersection_over_union() -> None:
    a = _scene((1, 0, 10, 0, 10))
    b = _scene((7, 0, 10, 5, 15))
    assert overlaps(a, b) == {(1, 7): pytest.approx(50 / 150)}
    with pytest.raises(ValueError, match="shape"):
        overlaps(a, b[:5])


def test_renumbered_segments_keep_their_tracks() -> None:
    t = Tracks()
    first = t.add(_scene((1, 0, 10, 0, 10), (2, 0, 10, 15, 25)), {1: "red", 2: "blue"})
    assert first == {1: (1, "new"), 2: (2, "new")}
    # the segmenter numbered them the other way round; one grew a little
    second = t.add(_scene((2, 0, 10, 0, 11), (1, 0, 10, 15, 25)), {2: "red", 1: "blue"})
    assert second == {2: (1, "overlap"), 1: (2, "overlap")}


def test_a_pushed_object_is_followed_by_its_colour_and_a_split_starts_a_track() -> None:
    t = Tracks()
    t.add(_scene((1, 0, 10, 0, 10), (2, 0, 6, 15, 25)), {1: "red", 2: "blue"})
    # red was pushed away (no overlap); blue split into two
    after = _scene((5, 12, 20, 0, 10), (3, 0, 6, 15, 21), (4, 0, 6, 21, 25))
    got = t.add(after, {5: "red", 3: "blue", 4: "blue"})
    assert got[5] == (1, "colour")
    assert got[3] == (2, "overlap")  # the larger part keeps the track
    assert got[4] == (3, "new")


def test_two_left_over_segments_of_one_colour_are_not_guessed() -> None:
    prev = _scene((1, 0, 5, 0, 5), (2, 0, 5, 10, 15))
    cur = _scene((3, 15, 20, 0, 5))
    assert link(prev, cur, {1: "red", 2: "red"}, {3: "red"}) == {}


def test_links_do_not_depend_on_segment_numbers() -> None:
    prev = _scene((1, 0, 10, 0, 10), (2, 0, 10, 15, 25))
    cur = _scene((1, 0, 10, 1, 10), (2, 0, 10, 14, 25))
    relabel = np.array([0, 2, 1], np.int32)
    a = link(prev, cur, {}, {})
    b = link(prev, relabel[cur], {}, {})
    assert {k: v[0] for k, v in a.items()} == {int(relabel[k]): v[0] for k, v in b.items()}


def test_a_track_never_switches_to_a_segment_of_another_colour() -> None:
    t = Tracks()
    t.add(_scene((3, 0, 10, 0, 10), (2, 0, 10, 20, 30)), {3: "red", 2: "purple"})
    # red was pushed away; purple moved onto where red was (overlapping it well)
    after = _scene((2, 0, 10, 1, 11), (4, 12, 20, 20, 30))
    got = t.add(after, {2: "purple", 4: "red"})
    assert got[2] == (1, "colour")  # purple stays on purple's row
    assert got[4] == (2, "colour")  # red stays on red's row
    # a segment of a new colour over red's old place starts its own row
    again = t.add(_scene((7, 0, 10, 1, 11)), {7: "green"})
    assert again[7] == (3, "new")
